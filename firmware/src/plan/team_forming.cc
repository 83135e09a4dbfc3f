#include "aclm/firmware/plan/team_forming.h"

#include <unistd.h>

#include <aclmlcm/lcmt_team_forming.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {
namespace {

enum Kind : std::int8_t { kCall = 0, kJoin = 1, kFormed = 2, kRefused = 3 };

std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
std::int64_t Us(std::int64_t ns) { return ns / 1000; }

bool Valid(const TeamFormingConfig& c, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (c.robots < 1 || c.robots > kMaxRobots) return fail("robots = " + std::to_string(c.robots) + " is not in [1, 8]");
  if (!(c.call_period > 0.0) || c.call_period > 10.0) return fail("call period must be in (0, 10] s");
  if (c.channel_prefix.empty() || c.channel_prefix.size() + 6 >= static_cast<std::size_t>(LcmUdpSocket::kChannelBytes)) {
    return fail("channel prefix '" + c.channel_prefix + "' must be 1 to 57 characters");
  }
  return true;
}

// A message of `kind` from robot `robot` (−1: the coordinator) of the team `c` describes.
aclmlcm::lcmt_team_forming Message(Kind kind, int robot, const TeamFormingConfig& c) {
  aclmlcm::lcmt_team_forming m{};
  m.kind = kind;
  m.robot = static_cast<std::int8_t>(robot);
  m.robots = static_cast<std::int8_t>(c.robots);
  m.team_hash = static_cast<std::int64_t>(c.team_hash);
  return m;
}

bool Publish(LcmUdpSocket* s, const std::string& channel, const aclmlcm::lcmt_team_forming& m) {
  const int n = m.encode(s->payload(), 0, m.getEncodedSize());
  return n > 0 && s->Send(channel.c_str(), n);
}

// The next message on `channel`, if one waits.
bool Next(LcmUdpSocket* s, const std::string& channel, aclmlcm::lcmt_team_forming* m) {
  const char* name = nullptr;
  const std::uint8_t* payload = nullptr;
  int bytes = 0;
  while (s->Read(&name, &payload, &bytes)) {
    if (channel == name && m->decode(payload, 0, bytes) == bytes) return true;
  }
  return false;
}

std::string Hex(std::uint64_t h) {
  char b[17];
  std::snprintf(b, sizeof(b), "%016llx", static_cast<unsigned long long>(h));
  return b;
}

}  // namespace

std::uint64_t TeamFileHash(std::string_view text) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return h;
}

const char* ToString(TeamRefusal r) {
  switch (r) {
    case TeamRefusal::kNone: return "not refused";
    case TeamRefusal::kOtherTeamFile: return "it loaded another team file";
    case TeamRefusal::kAlreadyFormed: return "the team is already formed without it";
    case TeamRefusal::kIndexTaken: return "another process is that robot";
    case TeamRefusal::kNoSuchRobot: return "the team has no robot of that index";
  }
  return "?";
}

// ---- coordinator ----

std::unique_ptr<TeamCaller> TeamCaller::Open(const TeamFormingConfig& config, std::string* error) {
  if (!Valid(config, error)) return nullptr;
  auto socket = LcmUdpSocket::Open(config.net, aclmlcm::lcmt_team_forming{}.getEncodedSize(), error);
  if (!socket) return nullptr;
  return std::unique_ptr<TeamCaller>(new TeamCaller(config, std::move(socket)));
}

TeamCaller::TeamCaller(const TeamFormingConfig& config, std::unique_ptr<LcmUdpSocket> socket)
    : config_(config), socket_(std::move(socket)), channel_(config.channel_prefix + "_TEAM") {}
TeamCaller::~TeamCaller() = default;

bool TeamCaller::AllJoined() const {
  for (int i = 0; i < config_.robots; ++i) {
    if (!clocks_[Uz(i)].joined) return false;
  }
  return true;
}

void TeamCaller::Call() {
  aclmlcm::lcmt_team_forming m = Message(kCall, -1, config_);
  m.t1_us = Us(base::MonotonicNowNs());
  (void)Publish(socket_.get(), channel_, m);
}

void TeamCaller::Announce() {
  aclmlcm::lcmt_team_forming m = Message(kFormed, -1, config_);
  for (int i = 0; i < config_.robots; ++i) {
    // The followed offsets (the forming's until the first probe after it: Form sets them).
    const ClockTrack& t = tracks_[Uz(i)];
    m.nonces[i] = clocks_[Uz(i)].nonce;
    m.offset_us[i] = std::llround(t.offset_s * 1e6);
    m.round_trip_us[i] = std::llround(t.round_trip_s * 1e6);
  }
  (void)Publish(socket_.get(), channel_, m);
}

void TeamCaller::Refuse(int robot, std::int64_t nonce, TeamRefusal why) {
  aclmlcm::lcmt_team_forming m = Message(kRefused, robot, config_);
  m.nonce = nonce;
  m.reason = static_cast<std::int8_t>(why);
  (void)Publish(socket_.get(), channel_, m);
  ++refusals_;
  log_ += "; refused a process as robot " + std::to_string(robot) + ": " + ToString(why);
}

void ClockTrack::Add(double offset, double round_trip) {
  last[static_cast<std::size_t>(count % kTrackProbes)] = Probe{offset, round_trip};
  ++count;
  const int n = std::min(count, kTrackProbes);
  double smallest = last[0].round_trip_s;
  for (int k = 1; k < n; ++k) smallest = std::min(smallest, last[static_cast<std::size_t>(k)].round_trip_s);
  for (int age = 0; age < n; ++age) {  // newest first
    const Probe& p = last[static_cast<std::size_t>((count - 1 - age) % kTrackProbes)];
    if (p.round_trip_s <= smallest + kRoundTripSlack) {
      offset_s = p.offset_s;
      round_trip_s = p.round_trip_s;
      return;
    }
  }
}

void TeamCaller::ProbeOf(std::int64_t t1_us, std::int64_t t2_us, std::int64_t t3_us, std::int64_t t4_us,
                         double* offset, double* round_trip) {
  const double t1 = static_cast<double>(t1_us) * 1e-6, t2 = static_cast<double>(t2_us) * 1e-6;
  const double t3 = static_cast<double>(t3_us) * 1e-6, t4 = static_cast<double>(t4_us) * 1e-6;
  *round_trip = (t4 - t1) - (t3 - t2);
  *offset = ((t2 - t1) + (t3 - t4)) / 2.0;
}

void TeamCaller::Handle() {
  aclmlcm::lcmt_team_forming m{};
  while (Next(socket_.get(), channel_, &m)) {
    if (m.kind != kJoin) continue;  // our own calls and announcements, looped back
    const int i = m.robot;
    if (i < 0 || i >= config_.robots) {
      Refuse(i, m.nonce, TeamRefusal::kNoSuchRobot);
      continue;
    }
    RobotClock& c = clocks_[Uz(i)];
    if (formed_) {
      if (m.nonce == c.nonce && m.t1_us > 0) {  // a member's answer to a probe
        double offset = 0.0, round_trip = 0.0;
        ProbeOf(m.t1_us, m.t2_us, m.t3_us, Us(socket_->arrival_ns()), &offset, &round_trip);
        tracks_[Uz(i)].Add(offset, round_trip);
      } else if (m.nonce == c.nonce) {
        Announce();  // a member that missed the announcement
      } else {
        Refuse(i, m.nonce, TeamRefusal::kAlreadyFormed);
      }
      continue;
    }
    if (static_cast<std::uint64_t>(m.team_hash) != config_.team_hash) {
      Refuse(i, m.nonce, TeamRefusal::kOtherTeamFile);
      log_ += " (hash " + Hex(static_cast<std::uint64_t>(m.team_hash)) + ", the coordinator's " + Hex(config_.team_hash) + ")";
      continue;
    }
    if (c.joined && m.nonce != c.nonce) {
      Refuse(i, m.nonce, TeamRefusal::kIndexTaken);
      continue;
    }
    if (m.t1_us <= 0) continue;  // a hello, not an answer to a call: no probe
    double offset = 0.0, round_trip = 0.0;
    ProbeOf(m.t1_us, m.t2_us, m.t3_us, Us(socket_->arrival_ns()), &offset, &round_trip);
    if (!c.joined || round_trip < c.round_trip_s) {
      c.offset_s = offset;
      c.round_trip_s = round_trip;
    }
    c.joined = true;
    c.nonce = m.nonce;
    ++c.probes;
  }
}

bool TeamCaller::Form(double timeout_s, std::string* why) {
  const std::int64_t start = base::MonotonicNowNs();
  const std::int64_t until = start + static_cast<std::int64_t>(timeout_s * 1e9);
  const auto period = static_cast<std::int64_t>(config_.call_period * 1e9);
  std::int64_t next_call = start;
  while (!formed_) {
    const std::int64_t now = base::MonotonicNowNs();
    if (now >= until) break;
    if (now >= next_call) {
      Call();
      next_call = now + period;
    }
    if (socket_->Wait(std::min(next_call, until))) Handle();
    if (AllJoined()) {
      for (int i = 0; i < config_.robots; ++i) {  // followed from the forming's offsets on
        tracks_[Uz(i)].offset_s = clocks_[Uz(i)].offset_s;
        tracks_[Uz(i)].round_trip_s = clocks_[Uz(i)].round_trip_s;
      }
      formed_ = true;
      Announce();
    }
  }
  if (!formed_ && why != nullptr) {
    std::string missing;
    for (int i = 0; i < config_.robots; ++i) {
      if (!clocks_[Uz(i)].joined) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
    }
    *why = "team not formed after " + std::to_string(timeout_s) + " s: robot(s) " + missing + " have not joined" + log_;
  }
  return formed_;
}

int TeamCaller::Serve(double wait_s) {
  const int before = refusals_;
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(wait_s * 1e9);
  for (;;) {
    Handle();  // what waits now (Wait returns false at once on a zero wait: the monitor polls so)
    const std::int64_t now = base::MonotonicNowNs();
    if (formed_ && config_.track_period > 0.0 && now >= next_probe_ns_) {
      // The offsets filtered from the answers to the probes so far, then the next probe.
      if (next_probe_ns_ != 0) Announce();
      Call();
      next_probe_ns_ = now + static_cast<std::int64_t>(config_.track_period * 1e9);
    }
    if (!socket_->Wait(until)) break;
  }
  return refusals_ - before;
}

// ---- robot ----

std::unique_ptr<TeamJoiner> TeamJoiner::Open(const TeamFormingConfig& config, int robot, std::string* error) {
  if (!Valid(config, error)) return nullptr;
  auto socket = LcmUdpSocket::Open(config.net, aclmlcm::lcmt_team_forming{}.getEncodedSize(), error);
  if (!socket) return nullptr;
  return std::unique_ptr<TeamJoiner>(new TeamJoiner(config, robot, std::move(socket)));
}

TeamJoiner::TeamJoiner(const TeamFormingConfig& config, int robot, std::unique_ptr<LcmUdpSocket> socket)
    : config_(config), robot_(robot), socket_(std::move(socket)), channel_(config.channel_prefix + "_TEAM") {
  std::random_device rd;
  nonce_ = static_cast<std::int64_t>((static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
                                     static_cast<std::uint64_t>(::getpid()) ^
                                     static_cast<std::uint64_t>(base::MonotonicNowNs()));
  if (nonce_ == 0) nonce_ = 1;  // 0 is "nobody"
}
TeamJoiner::~TeamJoiner() = default;

std::int64_t TeamJoiner::Now() const { return At(base::MonotonicNowNs()); }

std::int64_t TeamJoiner::At(std::int64_t raw) const {
  const std::int64_t drifted =
      drift_from_ns > 0 && raw > drift_from_ns ? std::llround(static_cast<double>(raw - drift_from_ns) * drift_ppm * 1e-6) : 0;
  return raw + clock_offset_ns + drifted;
}

// A join: this process as robot `robot_`, answering the call sent at t1 (0: a hello) that
// arrived at t2, sent now (t3), on this end's clock.
void TeamJoiner::Answer(std::int64_t t1_us, std::int64_t t2_us) {
  aclmlcm::lcmt_team_forming a = Message(kJoin, robot_, config_);
  a.nonce = nonce_;
  a.t1_us = t1_us;
  a.t2_us = t2_us;
  a.t3_us = Us(Now());
  (void)Publish(socket_.get(), channel_, a);
}

bool TeamJoiner::Follow() {
  aclmlcm::lcmt_team_forming m{};
  bool changed = false;
  while (Next(socket_.get(), channel_, &m)) {
    const std::int64_t arrived = At(socket_->arrival_ns());
    if (m.kind == kCall) {
      Answer(m.t1_us, Us(arrived));
    } else if (m.kind == kFormed && robot_ >= 0 && robot_ < m.robots && robot_ < kMaxRobots &&
               m.nonces[robot_] == nonce_) {
      const double offset = static_cast<double>(m.offset_us[robot_]) * 1e-6;
      if (offset != offset_s_) {
        offset_s_ = offset;
        ++updates_;
        changed = true;
      }
    }
  }
  return changed;
}

bool TeamJoiner::Join(double timeout_s, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(timeout_s * 1e9);
  const auto period = static_cast<std::int64_t>(config_.call_period * 1e9);
  // A hello (t1 = 0) now and every call period: a coordinator that has stopped calling (the
  // team is formed) still hears this process, and refuses it.
  std::int64_t next_hello = base::MonotonicNowNs();
  aclmlcm::lcmt_team_forming m{};
  for (;;) {
    const std::int64_t now = base::MonotonicNowNs();
    if (now >= until) break;
    if (now >= next_hello) {
      Answer(0, 0);
      next_hello = now + period;
    }
    if (!socket_->Wait(std::min(next_hello, until))) continue;
    while (Next(socket_.get(), channel_, &m)) {
      const std::int64_t arrived = At(socket_->arrival_ns());
      if (m.kind == kCall) {
        Answer(m.t1_us, Us(arrived));
        next_hello = base::MonotonicNowNs() + period;
      } else if (m.kind == kFormed && robot_ >= 0 && robot_ < m.robots && robot_ < kMaxRobots) {
        if (m.nonces[robot_] != nonce_) {
          return fail(std::string("refused by the coordinator: ") + ToString(TeamRefusal::kAlreadyFormed) +
                      " (another process is robot " + std::to_string(robot_) + ")");
        }
        offset_s_ = static_cast<double>(m.offset_us[robot_]) * 1e-6;
        return true;
      } else if (m.kind == kRefused && m.nonce == nonce_) {
        return fail(std::string("refused by the coordinator: ") + ToString(static_cast<TeamRefusal>(m.reason)));
      }
    }
  }
  return fail("no team formed within " + std::to_string(timeout_s) + " s (is the coordinator running on this group?)");
}

}  // namespace aclm::firmware

#include "aclm/firmware/plan/udp_link.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "aclm/base/periodic_timer.h"

namespace aclm::firmware {

using planning::IterateStamp;
using planning::LinkDirection;

namespace {

constexpr const char* kDirectionName[2] = {"COUPLING", "ITERATE"};

std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
int Index(LinkDirection d, int robot) { return static_cast<int>(d) * kMaxRobots + robot; }
static_assert(1 + kMaxRobots <= LcmUdpSocket::kGroupSpan, "a group per robot and the coordinator's");
// Lexicographic (solve, iteration): is a later than b?
bool Later(const IterateStamp& a, const IterateStamp& b) {
  return a.solve != b.solve ? a.solve > b.solve : a.iteration > b.iteration;
}
bool Same(const IterateStamp& a, const IterateStamp& b) { return a.solve == b.solve && a.iteration == b.iteration; }

}  // namespace

struct UdpLink::Mailbox {
  bool full = false;       // holds a message
  bool delivered = false;  // … already returned once
  bool lost = false;       // … a loss marker: the stamp only
  IterateStamp stamp{};
  std::unique_ptr<double[]> values;
};

std::unique_ptr<UdpLink> UdpLink::Open(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots,
                                       int nodes, std::string* error) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<UdpLink> {
    if (error != nullptr) *error = why;
    return nullptr;
  };
  if (robots < 1 || robots > kMaxRobots) return fail("robots = " + std::to_string(robots) + " is not in [1, 8]");
  if (nodes < 1 || nodes > kAdmmWireMaxNodes) return fail("nodes = " + std::to_string(nodes) + " is not in [1, 100]");
  if (role == UdpLinkRole::kRobot && (robot < 0 || robot >= robots)) {
    return fail("robot " + std::to_string(robot) + " is not in [0, " + std::to_string(robots - 1) + "]");
  }
  if (!(config.deadline > 0.0) || config.deadline > 10.0) return fail("deadline must be in (0, 10] s");
  const std::size_t longest = config.channel_prefix.size() + std::strlen("_COUPLING_") + 1;
  if (config.channel_prefix.empty() || longest >= static_cast<std::size_t>(kNameBytes)) {
    return fail("channel prefix '" + config.channel_prefix + "' must be 1 to 52 characters");
  }
  const int payload = std::max(AdmmWire::EncodedBytes(LinkDirection::kToRobot),
                               AdmmWire::EncodedBytes(LinkDirection::kToCoordinator));
  // The coordinator's end joins the base group (the iterates), robot i's end group + 1 + i
  // (its couplings): a host receives only its own traffic.
  auto socket = LcmUdpSocket::Open(config.net, payload, error, role == UdpLinkRole::kRobot ? 1 + robot : 0);
  if (!socket) return nullptr;
  std::unique_ptr<UdpLink> link(new UdpLink(config, role, robot, robots, nodes));
  link->socket_ = std::move(socket);
  return link;
}

UdpLink::UdpLink(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots, int nodes)
    : config_(config), role_(role), robot_(robot), robots_(robots), nodes_(nodes) {
  const int most = std::max(AdmmWire::Values(LinkDirection::kToRobot, nodes), AdmmWire::Values(LinkDirection::kToCoordinator, nodes));
  scratch_ = std::make_unique<double[]>(Uz(most));
  mail_ = std::make_unique<Mailbox[]>(Uz(2 * kMaxRobots));
  for (int d = 0; d < 2; ++d) {
    for (int i = 0; i < robots; ++i) {
      const auto dir = static_cast<LinkDirection>(d);
      mail_[Uz(Index(dir, i))].values = std::make_unique<double[]>(Uz(AdmmWire::Values(dir, nodes)));
      std::snprintf(names_[Uz(Index(dir, i))].data(), kNameBytes, "%s_%s_%d", config.channel_prefix.c_str(),
                    kDirectionName[d], i);
      std::snprintf(lost_names_[Uz(Index(dir, i))].data(), kNameBytes, "%s_%s_%d_LOST", config.channel_prefix.c_str(),
                    kDirectionName[d], i);
    }
  }
  loss_state_ = config.loss_seed * 0x9e3779b97f4a7c15ull + static_cast<std::uint64_t>(role == UdpLinkRole::kRobot ? 1 + robot : 0);
}

UdpLink::~UdpLink() = default;

bool UdpLink::DrawLoss() noexcept {
  if (!(config_.loss > 0.0)) return false;
  std::uint64_t z = (loss_state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53 < config_.loss;
}

std::string UdpLink::Channel(LinkDirection d, int robot) const { return names_[Uz(Index(d, robot))].data(); }

const LinkCounts& UdpLink::counts(LinkDirection d) const noexcept { return counts_[Uz(static_cast<int>(d))]; }

bool UdpLink::Listens(LinkDirection d, int robot) const noexcept {
  return role_ == UdpLinkRole::kCoordinator ? d == LinkDirection::kToCoordinator
                                            : d == LinkDirection::kToRobot && robot == robot_;
}

UdpLink::Mailbox& UdpLink::Mail(LinkDirection d, int robot) noexcept { return mail_[Uz(Index(d, robot))]; }

void UdpLink::Send(LinkDirection d, const IterateStamp& s, const double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_ || count != AdmmWire::Values(d, nodes_)) return;
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  ++c.sent;
  AdmmWireHeader h;
  h.seq = ++seq_[Uz(Index(d, s.robot))];
  h.sender_ns = base::MonotonicNowNs();
  h.stamp = s;
  h.nodes = nodes_;
  if (DrawLoss()) {
    // The marker: the stamp alone, on the channel's _LOST twin.
    ++c.lost;
    std::uint8_t* b = socket_->payload();
    std::memcpy(b, &s.solve, sizeof(s.solve));
    std::memcpy(b + 8, &s.iteration, sizeof(s.iteration));
    std::memcpy(b + 12, &s.robot, sizeof(s.robot));
    (void)Exchange(s);
    (void)socket_->Send(lost_names_[Uz(Index(d, s.robot))].data(), 16, d == LinkDirection::kToRobot ? 1 + s.robot : 0);
    return;
  }
  const int n = tx_wire_.Encode(d, h, values, count, socket_->payload(), AdmmWire::EncodedBytes(d));
  if (n < 0) {
    ++c.refused_malformed;
    return;
  }
  (void)Exchange(s);
  if (socket_->Send(names_[Uz(Index(d, s.robot))].data(), n, d == LinkDirection::kToRobot ? 1 + s.robot : 0)) {
    c.bytes += n;
  } else {
    ++c.lost;  // the local stack refused it (buffer full, no route): the receiver will miss it
  }
}

void UdpLink::Take(const char* name, const std::uint8_t* payload, int bytes) noexcept {
  // Which of this team's channels: the names are few, compare them all.
  int which = -1;
  bool marker = false;
  for (int d = 0; d < 2 && which < 0; ++d) {
    for (int i = 0; i < robots_; ++i) {
      const int k = Index(static_cast<LinkDirection>(d), i);
      if (std::strcmp(name, names_[Uz(k)].data()) == 0 || std::strcmp(name, lost_names_[Uz(k)].data()) == 0) {
        which = k;
        marker = std::strcmp(name, lost_names_[Uz(k)].data()) == 0;
        break;
      }
    }
  }
  if (which < 0) return;  // another channel on the group
  const auto d = static_cast<LinkDirection>(which / kMaxRobots);
  const int robot = which % kMaxRobots;
  if (!Listens(d, robot)) return;  // our own sends (multicast loopback), another robot's couplings
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  const int count = AdmmWire::Values(d, nodes_);
  AdmmWireHeader h;
  if (marker) {
    if (bytes != 16) {
      ++c.refused_malformed;
      return;
    }
    std::memcpy(&h.stamp.solve, payload, sizeof(h.stamp.solve));
    std::memcpy(&h.stamp.iteration, payload + 8, sizeof(h.stamp.iteration));
    std::memcpy(&h.stamp.robot, payload + 12, sizeof(h.stamp.robot));
    if (h.stamp.robot != robot) {
      ++c.refused_malformed;
      return;
    }
  } else if (!rx_wire_.Decode(d, payload, bytes, &h, scratch_.get(), count) || h.stamp.robot != robot) {
    ++c.refused_malformed;
    return;
  }
  Mailbox& mb = Mail(d, robot);
  if (mb.full && Same(h.stamp, mb.stamp)) {
    ++c.refused_duplicate;
    return;
  }
  if (mb.full && !Later(h.stamp, mb.stamp)) {
    ++c.refused_stale;  // older than what is held (reordered)
    return;
  }
  if (!marker) std::memcpy(mb.values.get(), scratch_.get(), sizeof(double) * Uz(count));
  mb.stamp = h.stamp;
  mb.full = true;
  mb.delivered = false;
  mb.lost = marker;
}

void UdpLink::Drain() noexcept {
  const char* name = nullptr;
  const std::uint8_t* payload = nullptr;
  int bytes = 0;
  while (socket_->Read(&name, &payload, &bytes)) Take(name, payload, bytes);
}

std::int64_t UdpLink::Exchange(const IterateStamp& s) noexcept {
  if (!Same(s, exchange_)) {
    exchange_ = s;
    exchange_start_ns_ = base::MonotonicNowNs();
  }
  return exchange_start_ns_;
}

bool UdpLink::Pump(std::int64_t until_ns, LinkDirection d, int robot, const IterateStamp& s, bool exact) noexcept {
  Mailbox& mb = Mail(d, robot);
  auto ready = [&] { return mb.full && !mb.delivered && (exact ? Same(mb.stamp, s) : Later(mb.stamp, s)); };
  for (;;) {
    Drain();
    if (ready()) return true;
    if (!socket_->Wait(until_ns)) {
      Drain();  // what came at the very end
      return ready();
    }
  }
}

bool UdpLink::Receive(LinkDirection d, const IterateStamp& s, double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_ || count != AdmmWire::Values(d, nodes_) || !Listens(d, s.robot)) return false;
  const auto deadline_ns = static_cast<std::int64_t>(config_.deadline * 1e9);
  LinkCounts& c = counts_[Uz(static_cast<int>(d))];
  const std::int64_t until = Exchange(s) + deadline_ns;
  bool got = false;
  // Without a give-up hook one wait to the deadline; with one, slices of 20 ms, the hook
  // asked before each (given up: only what has arrived already).
  for (;;) {
    std::int64_t slice_end = until;
    const bool give_up = give_up_ != nullptr && give_up_(give_up_context_, s.robot);
    if (give_up) {
      slice_end = 0;
    } else if (give_up_ != nullptr) {
      slice_end = std::min(until, base::MonotonicNowNs() + 20'000'000);
    }
    got = Pump(slice_end, d, s.robot, s, true);
    if (got || give_up || slice_end >= until) break;
  }
  Mailbox& mb = Mail(d, s.robot);
  if (got && mb.lost) {  // lost on the way (fault injection): missed, at once
    mb.delivered = true;
    got = false;
  }
  if (d == LinkDirection::kToCoordinator) MissGuard::Record(&miss_share_[Uz(s.robot)], got);
  if (!got) {
    ++c.missed;
    return false;
  }
  std::memcpy(values, mb.values.get(), sizeof(double) * Uz(count));
  mb.delivered = true;
  ++c.accepted;
  return true;
}

bool UdpLink::WaitCoupling(double timeout_s, IterateStamp* s, double* values, int count, bool* lost) noexcept {
  if (role_ != UdpLinkRole::kRobot || count != AdmmWire::Values(LinkDirection::kToRobot, nodes_)) return false;
  Mailbox& mb = Mail(LinkDirection::kToRobot, robot_);
  const std::int64_t until = base::MonotonicNowNs() + static_cast<std::int64_t>(timeout_s * 1e9);
  LinkCounts& c = counts_[Uz(static_cast<int>(LinkDirection::kToRobot))];
  if (!Pump(until, LinkDirection::kToRobot, robot_, last_coupling_, false)) return false;
  *s = mb.stamp;
  last_coupling_ = mb.stamp;
  mb.delivered = true;
  if (lost != nullptr) *lost = mb.lost;
  if (mb.lost) {
    ++c.missed;
    return true;
  }
  std::memcpy(values, mb.values.get(), sizeof(double) * Uz(count));
  ++c.accepted;
  return true;
}

}  // namespace aclm::firmware

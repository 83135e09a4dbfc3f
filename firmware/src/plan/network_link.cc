// The ADMM iterates over a simulated network (plan/network_link.h).
#include "aclm/firmware/plan/network_link.h"

#include <aclmlcm/lcmt_admm_coupling.hpp>
#include <aclmlcm/lcmt_admm_iterate.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace aclm::firmware {

using planning::IterateStamp;
using planning::LinkDirection;

namespace {

constexpr int kDirections = 2;
constexpr int kQueue = 4;  // messages in flight per channel (the current one, a late one, a duplicate)

constexpr std::size_t Uz(int v) { return static_cast<std::size_t>(v); }

static_assert(AdmmWire::Values(LinkDirection::kToRobot, kAdmmWireMaxNodes) == planning::kCouplingValues<kAdmmWireMaxNodes> &&
              AdmmWire::Values(LinkDirection::kToCoordinator, kAdmmWireMaxNodes) ==
                  planning::kIterateValues<kAdmmWireMaxNodes>);

// Nodes of a flat layout of `count` values (AdmmWire::Values inverted); −1 if no horizon fits.
int NodesOf(LinkDirection d, int count) {
  const int n = (count - AdmmWire::Values(d, 0)) / 12;
  return n >= 1 && AdmmWire::Values(d, n) == count ? n : -1;
}

// Both messages are two blocks of 6-wide rows: N + 1 poses, then N wrenches (the flat
// layout's order); the fixed arrays' unused rows are zero.
template <std::size_t P, std::size_t W>
void ToRows(const double* v, int n, double (&poses)[P][6], double (&wrenches)[W][6]) {
  for (int k = 0; k < static_cast<int>(P); ++k) {
    for (int j = 0; j < 6; ++j) poses[k][j] = k <= n ? v[6 * k + j] : 0.0;
  }
  const double* w = v + 6 * (n + 1);
  for (int k = 0; k < static_cast<int>(W); ++k) {
    for (int j = 0; j < 6; ++j) wrenches[k][j] = k < n ? w[6 * k + j] : 0.0;
  }
}
// The used rows back into the flat layout; false (v untouched) if one is not finite.
template <std::size_t P, std::size_t W>
bool FromRows(const double (&poses)[P][6], const double (&wrenches)[W][6], int n, double* v) {
  for (int k = 0; k <= n; ++k) {
    for (int j = 0; j < 6; ++j) {
      if (!std::isfinite(poses[k][j]) || (k < n && !std::isfinite(wrenches[k][j]))) return false;
    }
  }
  for (int k = 0; k <= n; ++k) std::memcpy(v + 6 * k, poses[k], sizeof(poses[k]));
  for (int k = 0; k < n; ++k) std::memcpy(v + 6 * (n + 1) + 6 * k, wrenches[k], sizeof(wrenches[k]));
  return true;
}

// splitmix64: a small, well-mixed stream per channel.
std::uint64_t Next(std::uint64_t* s) {
  std::uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double Uniform(std::uint64_t* s) { return static_cast<double>(Next(s) >> 11) * 0x1.0p-53; }

template <class Msg>
void FillHeader(const AdmmWireHeader& h, Msg* m) {
  m->seq = h.seq;
  m->sender_utime = h.sender_ns / 1000;
  m->solve = h.stamp.solve;
  m->iteration = h.stamp.iteration;
  m->robot = static_cast<std::int8_t>(h.stamp.robot);
  m->nodes = static_cast<std::int16_t>(h.nodes);
}
template <class Msg>
void ReadHeader(const Msg& m, AdmmWireHeader* h) {
  h->seq = m.seq;
  h->sender_ns = m.sender_utime * 1000;
  h->stamp.solve = m.solve;
  h->stamp.iteration = m.iteration;
  h->stamp.robot = m.robot;
  h->nodes = m.nodes;
}

}  // namespace

struct AdmmWire::Messages {
  aclmlcm::lcmt_admm_coupling coupling{};
  aclmlcm::lcmt_admm_iterate iterate{};
};

AdmmWire::AdmmWire() : m_(std::make_unique<Messages>()) {}
AdmmWire::~AdmmWire() = default;

int AdmmWire::EncodedBytes(LinkDirection d) noexcept {
  static const int coupling = aclmlcm::lcmt_admm_coupling{}.getEncodedSize();
  static const int iterate = aclmlcm::lcmt_admm_iterate{}.getEncodedSize();
  return d == LinkDirection::kToRobot ? coupling : iterate;
}

int AdmmWire::Encode(LinkDirection d, const AdmmWireHeader& h, const double* v, int count, std::uint8_t* out,
                     int capacity) noexcept {
  const int n = h.nodes;
  if (n < 1 || n > kAdmmWireMaxNodes || NodesOf(d, count) != n) return -1;
  if (d == LinkDirection::kToRobot) {
    aclmlcm::lcmt_admm_coupling& m = m_->coupling;
    FillHeader(h, &m);
    ToRows(v, n, m.payload_pose, m.target);
    m.window_start = v[count - 2];
    m.window_mode = static_cast<std::int8_t>(v[count - 1]);
    return m.encode(out, 0, capacity);
  }
  aclmlcm::lcmt_admm_iterate& m = m_->iterate;
  FillHeader(h, &m);
  ToRows(v, n, m.pose, m.wrench);
  m.sqp_status = static_cast<std::int8_t>(v[count - 1]);
  return m.encode(out, 0, capacity);
}

bool AdmmWire::Decode(LinkDirection d, const std::uint8_t* in, int length, AdmmWireHeader* h, double* v,
                      int count) noexcept {
  const int n = NodesOf(d, count);
  if (n < 1 || n > kAdmmWireMaxNodes) return false;
  if (d == LinkDirection::kToRobot) {
    aclmlcm::lcmt_admm_coupling& m = m_->coupling;
    if (m.decode(in, 0, length) != length || m.nodes != n || !std::isfinite(m.window_start) || m.window_mode < 0 ||
        m.window_mode > static_cast<std::int8_t>(planning::WindowMode::kRestart) ||
        !FromRows(m.payload_pose, m.target, n, v)) {
      return false;
    }
    ReadHeader(m, h);
    v[count - 2] = m.window_start;
    v[count - 1] = static_cast<double>(m.window_mode);
    return true;
  }
  aclmlcm::lcmt_admm_iterate& m = m_->iterate;
  if (m.decode(in, 0, length) != length || m.nodes != n || !FromRows(m.pose, m.wrench, n, v)) return false;
  ReadHeader(m, h);
  v[count - 1] = static_cast<double>(m.sqp_status);
  return true;
}

void LinkCounts::Add(const LinkCounts& o) noexcept {
  sent += o.sent;
  bytes += o.bytes;
  lost += o.lost;
  partitioned += o.partitioned;
  late += o.late;
  duplicated += o.duplicated;
  accepted += o.accepted;
  refused_stale += o.refused_stale;
  refused_duplicate += o.refused_duplicate;
  refused_malformed += o.refused_malformed;
  overflow += o.overflow;
  missed += o.missed;
}

struct NetworkLink::Channel {
  struct Slot {
    bool used = false;
    std::int64_t ready_at = 0;  // the channel's Receive count from which it has arrived
    std::int64_t order = 0;     // enqueue order (oldest first)
    int bytes = 0;
    std::unique_ptr<std::uint8_t[]> data;
  };
  LinkDirection direction = LinkDirection::kToRobot;
  int robot = 0;
  AdmmWire sender_wire, receiver_wire;
  std::array<Slot, kQueue> queue;
  std::unique_ptr<double[]> scratch;  // a decoded message before its stamp is checked
  std::uint64_t rng = 0;
  std::int64_t seq = 0, receives = 0, enqueued = 0;
  std::int64_t last_delay_ns = 0;   // the last message's one-way time, capped at the deadline
  std::int64_t last_accept_ns = 0;  // run time of the last accepted message
  double miss_share = 0.0;          // exponential average of misses per Receive
  IterateStamp last_accepted{-1, 0, 0};
  LinkCounts counts;
};

NetworkLink::NetworkLink(const LinkConfig& config, int robots, int nodes)
    : config_(config), robots_(robots), nodes_(nodes) {
  if (robots < 1 || robots > kMaxRobots) throw std::invalid_argument("network link: robots out of range");
  if (nodes < 1 || nodes > kAdmmWireMaxNodes) {
    throw std::invalid_argument("network link: the LCM messages hold at most " + std::to_string(kAdmmWireMaxNodes) +
                                " nodes, not " + std::to_string(nodes));
  }
  channels_ = std::make_unique<Channel[]>(Uz(kDirections * robots));
  for (int d = 0; d < kDirections; ++d) {
    for (int i = 0; i < robots; ++i) {
      Channel& c = channels_[Uz(d * robots + i)];
      c.direction = static_cast<LinkDirection>(d);
      c.robot = i;
      c.rng = config.seed * 0x2545F4914F6CDD1Dull + static_cast<std::uint64_t>(d * kMaxRobots + i + 1);
      const int bytes = AdmmWire::EncodedBytes(c.direction);
      for (Channel::Slot& s : c.queue) s.data = std::make_unique<std::uint8_t[]>(Uz(bytes));
      c.scratch = std::make_unique<double[]>(Uz(std::max(planning::kCouplingValues<kAdmmWireMaxNodes>,
                                                          planning::kIterateValues<kAdmmWireMaxNodes>)));
    }
  }
}

NetworkLink::~NetworkLink() = default;

NetworkLink::Channel& NetworkLink::At(LinkDirection d, int robot) noexcept {
  return channels_[Uz(static_cast<int>(d) * robots_ + robot)];
}

const NetworkLink::Channel& NetworkLink::At(LinkDirection d, int robot) const noexcept {
  return channels_[Uz(static_cast<int>(d) * robots_ + robot)];
}

const LinkCounts& NetworkLink::counts(LinkDirection d, int robot) const noexcept { return At(d, robot).counts; }

LinkCounts NetworkLink::Total() const noexcept {
  LinkCounts t;
  for (int k = 0; k < kDirections * robots_; ++k) t.Add(channels_[Uz(k)].counts);
  return t;
}

void NetworkLink::SetNow(std::int64_t now_ns) noexcept {
  now_ns_ = now_ns;
  if (!started_) {
    for (int k = 0; k < kDirections * robots_; ++k) channels_[Uz(k)].last_accept_ns = now_ns;
    started_ = true;
  }
}

void NetworkLink::Send(LinkDirection d, const IterateStamp& s, const double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_) return;
  Channel& c = At(d, s.robot);
  const std::int64_t deadline_ns = static_cast<std::int64_t>(config_.deadline * 1e9);
  // Three draws per message whatever happens to it: the stream stays aligned.
  const double u_loss = Uniform(&c.rng), u_delay = Uniform(&c.rng), u_dup = Uniform(&c.rng);
  ++c.counts.sent;
  AdmmWireHeader h;
  h.seq = ++c.seq;
  h.sender_ns = now_ns_;
  h.stamp = s;
  h.nodes = nodes_;
  const bool cut = s.robot == config_.partition_robot && now_ns_ >= static_cast<std::int64_t>(config_.partition_from * 1e9) &&
                   now_ns_ < static_cast<std::int64_t>(config_.partition_to * 1e9);
  if (cut || u_loss < config_.loss) {
    ++(cut ? c.counts.partitioned : c.counts.lost);
    c.last_delay_ns = deadline_ns;  // the receiver waits the whole deadline
    c.counts.bytes += AdmmWire::EncodedBytes(d);
    return;
  }
  const double delay = config_.delay_min + (config_.delay_max - config_.delay_min) * u_delay;
  const auto delay_ns = static_cast<std::int64_t>(delay * 1e9);
  const bool late = delay_ns > deadline_ns;
  c.last_delay_ns = std::min(delay_ns, deadline_ns);
  const bool twice = u_dup < config_.duplicate;
  for (int copy = 0; copy < (twice ? 2 : 1); ++copy) {
    // A free slot, else the oldest one (overflow).
    Channel::Slot* slot = nullptr;
    for (Channel::Slot& q : c.queue) {
      if (!q.used) {
        slot = &q;
        break;
      }
    }
    if (slot == nullptr) {
      slot = &c.queue[0];
      for (Channel::Slot& q : c.queue) {
        if (q.order < slot->order) slot = &q;
      }
      ++c.counts.overflow;
    }
    const int n = c.sender_wire.Encode(d, h, values, count, slot->data.get(), AdmmWire::EncodedBytes(d));
    if (n < 0) {  // a layout that does not fit the wire: never delivered
      slot->used = false;
      ++c.counts.refused_malformed;
      return;
    }
    c.counts.bytes += n;
    slot->used = true;
    slot->bytes = n;
    slot->order = ++c.enqueued;
    // In time: it has arrived by the Receive of this iteration; late (and a duplicate's
    // second copy): by the one after.
    slot->ready_at = c.receives + ((late || copy > 0) ? 2 : 1);
  }
  if (late) ++c.counts.late;
  if (twice) ++c.counts.duplicated;
}

bool NetworkLink::Receive(LinkDirection d, const IterateStamp& s, double* values, int count) noexcept {
  if (s.robot < 0 || s.robot >= robots_) return false;
  Channel& c = At(d, s.robot);
  ++c.receives;
  bool got = false;
  // Everything that has arrived, oldest first.
  for (;;) {
    Channel::Slot* next = nullptr;
    for (Channel::Slot& q : c.queue) {
      if (q.used && q.ready_at <= c.receives && (next == nullptr || q.order < next->order)) next = &q;
    }
    if (next == nullptr) break;
    next->used = false;
    AdmmWireHeader h;
    // Decoded into the channel's scratch; copied out only when the stamp is the one expected.
    if (!c.receiver_wire.Decode(d, next->data.get(), next->bytes, &h, c.scratch.get(), count)) {
      ++c.counts.refused_malformed;
      continue;
    }
    // A copy of what was already accepted is a duplicate; any other stamp than the one
    // expected is stale (late, reordered).
    if (h.stamp.solve == c.last_accepted.solve && h.stamp.iteration == c.last_accepted.iteration) {
      ++c.counts.refused_duplicate;
      continue;
    }
    if (h.stamp.solve != s.solve || h.stamp.iteration != s.iteration || h.stamp.robot != s.robot) {
      ++c.counts.refused_stale;
      continue;
    }
    std::memcpy(values, c.scratch.get(), sizeof(double) * Uz(count));
    got = true;
    c.last_accepted = s;
    c.last_accept_ns = now_ns_;
    ++c.counts.accepted;
  }
  if (!got) ++c.counts.missed;
  MissGuard::Record(&c.miss_share, got);
  if (d == LinkDirection::kToCoordinator) {
    if (s.solve != solve_) {
      exchange_ns_.fill(0);
      solve_ = s.solve;
    }
    const int e = s.iteration + 1;
    if (e >= 0 && e < kMaxExchanges) {
      const std::int64_t round = (s.iteration >= 0 ? At(LinkDirection::kToRobot, s.robot).last_delay_ns : 0) + c.last_delay_ns;
      exchange_ns_[Uz(e)] = std::max(exchange_ns_[Uz(e)], round);
    }
  }
  return got;
}

std::int64_t NetworkLink::TakeSolveDelayNs() noexcept {
  std::int64_t sum = 0;
  for (const std::int64_t e : exchange_ns_) sum += e;
  exchange_ns_.fill(0);
  return sum;
}

int NetworkLink::DegradedRobot(double* share) noexcept {
  std::array<double, kMaxRobots> worse{};  // each robot's worse direction
  for (int i = 0; i < robots_; ++i) {
    worse[Uz(i)] = std::max(At(LinkDirection::kToRobot, i).miss_share, At(LinkDirection::kToCoordinator, i).miss_share);
  }
  return miss_guard_.Degraded(worse.data(), robots_, config_.miss_limit, share);
}

int NetworkLink::SilentRobot(double* silent_s) const noexcept {
  int worst = -1;
  double worst_s = 0.0;
  for (int i = 0; i < robots_; ++i) {
    const std::int64_t heard = std::min(At(LinkDirection::kToRobot, i).last_accept_ns,
                                        At(LinkDirection::kToCoordinator, i).last_accept_ns);
    const double silent = static_cast<double>(now_ns_ - heard) * 1e-9;
    if (silent > config_.silence_after && silent > worst_s) {
      worst = i;
      worst_s = silent;
    }
  }
  if (silent_s != nullptr) *silent_s = worst_s;
  return worst;
}

}  // namespace aclm::firmware

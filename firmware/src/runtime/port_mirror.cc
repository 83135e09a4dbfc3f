// Port mirrors: the team bus's crossing ports over UDP multicast (runtime/port_mirror.h).
#include "aclm/firmware/runtime/port_mirror.h"

#include <pthread.h>

#include <aclmlcm/lcmt_port_value.hpp>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <system_error>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/runtime/team_bus.h"

namespace aclm::firmware {
namespace {

constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }

// FNV-1a 64 over the 8 bytes of each value, least significant first.
constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ull, kFnvPrime = 0x100000001b3ull;
constexpr std::uint64_t Fnv(std::uint64_t h, std::uint64_t v) {
  for (int b = 0; b < 8; ++b) {
    h ^= (v >> (8 * b)) & 0xffu;
    h *= kFnvPrime;
  }
  return h;
}
constexpr std::uint64_t Fnv(std::uint64_t h, const char* s) {
  for (; *s != '\0'; ++s) {
    h ^= static_cast<unsigned char>(*s);
    h *= kFnvPrime;
  }
  return h;
}

// Version of this protocol (the header's meaning); part of the layout hash.
// 2: the RUN and START ports; 3: INITIAL; 4: START's stop flag; 5: the start-up words, TEAM_INITIAL.
constexpr std::uint64_t kMirrorProtocol = 5;

constexpr std::uint64_t ComputeLayoutHash() {
  const std::uint64_t values[] = {
      kMirrorProtocol, static_cast<std::uint64_t>(__BYTE_ORDER__), static_cast<std::uint64_t>(kMaxRobots),
      static_cast<std::uint64_t>(control::kPlanMaxNodes), kTeamBusMagic, sizeof(TeamBus), alignof(TeamBus),
      sizeof(RobotWindow), alignof(RobotWindow), offsetof(RobotWindow, mode), offsetof(RobotWindow, x_now),
      offsetof(RobotWindow, reference), offsetof(RobotWindow, payload_mass), offsetof(RobotWindow, R0_start),
      sizeof(planning::WaypointReference),
      sizeof(RobotSliceReceipt), offsetof(RobotSliceReceipt, finite), offsetof(RobotSliceReceipt, cbf_min),
      sizeof(RobotPlanMsg), alignof(RobotPlanMsg), offsetof(RobotPlanMsg, t), offsetof(RobotPlanMsg, payload),
      offsetof(RobotPlanMsg, own_slice), offsetof(RobotPlanMsg, slice_solve), offsetof(RobotPlanMsg, slice_iteration),
      offsetof(RobotPlanMsg, robot), offsetof(RobotPlanMsg, payload_share), sizeof(control::RobotPlan),
      sizeof(PayloadPlan),
      sizeof(ObservedRobot), offsetof(ObservedRobot, hand_wrench), offsetof(ObservedRobot, wrench_valid),
      sizeof(RobotSafetyInputs), offsetof(RobotSafetyInputs, limit_joint), offsetof(RobotSafetyInputs, nonfinite_what),
      offsetof(RobotSafetyInputs, hal_detail),
      sizeof(BlackBoxTrigger), offsetof(BlackBoxTrigger, cause),
      sizeof(Mode), static_cast<std::uint64_t>(Mode::kFault), offsetof(TeamBus, stop_at_ns),
      offsetof(TeamBus, run_origin_ns), sizeof(hal::RobotState), offsetof(TeamBus, can)};
  std::uint64_t h = kFnvOffset;
  for (std::uint64_t v : values) h = Fnv(h, v);
  return Fnv(h, __VERSION__);  // the compiler: the same build, not only the same sizes
}
constexpr std::uint64_t kLayoutHash = ComputeLayoutHash();

// The plan's header on the wire: everything before the slice, then payload_share.
constexpr int kPlanHeadBytes = static_cast<int>(offsetof(RobotPlanMsg, robot));
constexpr int kPlanHeaderBytes = kPlanHeadBytes + static_cast<int>(sizeof(double));
constexpr int kPlanFullBytes = static_cast<int>(sizeof(RobotPlanMsg));
static_assert(sizeof(RobotPlanMsg::payload_share) == sizeof(double));
static_assert(sizeof(RobotPlanMsg::own_slice) == 1);
// Every ported type is plain data: the mirror copies its bytes (team_bus.h says why the two
// with Eigen members are, though the compiler does not call them trivially copyable).
static_assert(std::is_standard_layout_v<RobotWindow> && std::is_standard_layout_v<RobotPlanMsg>);
static_assert(std::is_trivially_copyable_v<RobotSliceReceipt>);
static_assert(sizeof(std::atomic<std::uint8_t>) == 1);

constexpr int kMaxValueBytes = kPlanFullBytes;
constexpr int kMaxDatagramBytes = kPortHeaderBytes + kMaxValueBytes;
static_assert(kMaxDatagramBytes + 8 + LcmUdpSocket::kChannelBytes < 65000, "a whole plan no longer fits one datagram");

constexpr std::array<const char*, kMirrorPorts + 1> kNames = {
    "",         "WINDOW", "PLAN", "MODE", "HAL_RESET", "BLACK_BOX", "RECEIPT", "OBSERVED", "SAFETY", "PROGRESS",
    "RUN",      "START",  "INITIAL", "TEAM_INITIAL"};

// The RUN word's flags, and START's.
constexpr std::uint64_t kRunStopRequested = 1, kRunCoordinatorDone = 2, kRunGo = 4;
constexpr std::uint64_t kStartStopAsked = 1, kStartSetUp = 2;
using TeamStarts = std::array<hal::RobotState, kMaxRobots>;

// The value's size on the wire (the plan: header or whole, decided by the value itself).
int PortValueBytes(MirrorPort p) noexcept {
  switch (p) {
    case MirrorPort::kWindow: return static_cast<int>(sizeof(RobotWindow));
    case MirrorPort::kPlan: return kPlanHeaderBytes;
    case MirrorPort::kMode: return 1;
    case MirrorPort::kHalReset: return static_cast<int>(sizeof(std::uint64_t));
    case MirrorPort::kBlackBox: return static_cast<int>(sizeof(BlackBoxTrigger));
    case MirrorPort::kReceipt: return static_cast<int>(sizeof(RobotSliceReceipt));
    case MirrorPort::kObserved: return static_cast<int>(sizeof(ObservedRobot));
    case MirrorPort::kSafety: return static_cast<int>(sizeof(RobotSafetyInputs));
    case MirrorPort::kProgress: return static_cast<int>(2 * sizeof(double));
    case MirrorPort::kRun: return static_cast<int>(3 * sizeof(std::int64_t));
    case MirrorPort::kStart: return static_cast<int>(2 * sizeof(std::int64_t));
    case MirrorPort::kInitial: return static_cast<int>(sizeof(hal::RobotState));
    case MirrorPort::kTeamInitial: return static_cast<int>(sizeof(TeamStarts));
  }
  return -1;
}

// Is `bytes` the right size for a value of port p? A plan's header only with own_slice set (a
// plan that carries its slice must carry all of it, or the reader would follow a stale one).
bool SizeFits(MirrorPort p, const std::uint8_t* v, int bytes) noexcept {
  if (p != MirrorPort::kPlan) return bytes == PortValueBytes(p);
  if (bytes == kPlanFullBytes) return true;
  return bytes == kPlanHeaderBytes && v[offsetof(RobotPlanMsg, own_slice)] != 0;
}

void PutBe(std::uint8_t* out, std::uint64_t v, int bytes) noexcept {
  for (int b = 0; b < bytes; ++b) out[b] = static_cast<std::uint8_t>(v >> (8 * (bytes - 1 - b)));
}
std::uint64_t GetBe(const std::uint8_t* in, int bytes) noexcept {
  std::uint64_t v = 0;
  for (int b = 0; b < bytes; ++b) v = (v << 8) | in[b];
  return v;
}

std::uint64_t Fingerprint() noexcept { return static_cast<std::uint64_t>(aclmlcm::lcmt_port_value::getHash()); }

std::uint64_t SplitMix(std::uint64_t* s) noexcept {
  std::uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

std::uint64_t Bits(double d) noexcept {
  std::uint64_t b = 0;
  std::memcpy(&b, &d, sizeof(b));
  return b;
}

void Bump(std::atomic<std::int64_t>* c, std::int64_t by = 1) noexcept { c->fetch_add(by, std::memory_order_relaxed); }

}  // namespace

const char* ToString(MirrorPort p) noexcept {
  const int k = static_cast<int>(p);
  return k >= kMirrorPortFirst && k <= kMirrorPorts ? kNames[Uz(k)] : "?";
}

bool MirrorPortToRobot(MirrorPort p) noexcept {
  return p == MirrorPort::kWindow || p == MirrorPort::kPlan || p == MirrorPort::kMode || p == MirrorPort::kHalReset ||
         p == MirrorPort::kBlackBox || p == MirrorPort::kRun || p == MirrorPort::kTeamInitial;
}

int EncodePortDatagram(const PortDatagramHeader& h, const void* value, std::uint8_t* out, int capacity) noexcept {
  if (h.bytes < 0 || capacity < kPortHeaderBytes || h.bytes > capacity - kPortHeaderBytes) return -1;
  PutBe(out, Fingerprint(), 8);
  PutBe(out + 8, static_cast<std::uint64_t>(h.utime_us), 8);
  PutBe(out + 16, h.layout_hash, 8);
  PutBe(out + 24, h.sender, 8);
  PutBe(out + 32, h.sequence, 8);
  PutBe(out + 40, h.generation, 8);
  out[48] = static_cast<std::uint8_t>(static_cast<std::int8_t>(h.port));
  out[49] = static_cast<std::uint8_t>(static_cast<std::int8_t>(h.robot));
  PutBe(out + 50, static_cast<std::uint32_t>(h.bytes), 4);
  if (value != nullptr && h.bytes > 0) std::memcpy(out + kPortHeaderBytes, value, Uz(h.bytes));
  return kPortHeaderBytes + h.bytes;
}

bool DecodePortDatagram(const std::uint8_t* in, int bytes, PortDatagramHeader* h, const std::uint8_t** value) noexcept {
  if (bytes < kPortHeaderBytes || GetBe(in, 8) != Fingerprint()) return false;
  h->utime_us = static_cast<std::int64_t>(GetBe(in + 8, 8));
  h->layout_hash = GetBe(in + 16, 8);
  h->sender = GetBe(in + 24, 8);
  h->sequence = GetBe(in + 32, 8);
  h->generation = GetBe(in + 40, 8);
  h->port = static_cast<std::int8_t>(in[48]);
  h->robot = static_cast<std::int8_t>(in[49]);
  h->bytes = static_cast<std::int32_t>(static_cast<std::uint32_t>(GetBe(in + 50, 4)));
  if (h->bytes < 0 || h->bytes != bytes - kPortHeaderBytes) return false;
  *value = in + kPortHeaderBytes;
  return true;
}

// One (port, robot): the sender's and the receiver's state, and its counts. A channel is only
// ever sent on by mirror-tx or received on by mirror-rx, never both (an end writes or reads a
// port, not both), so the plain fields have one thread each; the counts are read by others.
struct PortMirror::ChannelState {
  std::array<char, LcmUdpSocket::kChannelBytes> name{};
  // Sender (mirror-tx).
  bool has_value = false;
  std::uint64_t sequence = 0;
  std::uint64_t generation = 0;
  std::int64_t last_send_ns = std::numeric_limits<std::int64_t>::min() / 2;
  int repeats_left = 0;
  std::array<std::uint64_t, 3> last_bits{};  // the state value last sent (mode, progress, run, start)
  // Receiver (mirror-rx).
  std::uint64_t locked_sender = 0;
  std::uint64_t last_sequence = 0;
  std::uint64_t applied_generation = 0;
  struct {
    std::atomic<std::int64_t> sent{0}, resent{0}, send_failed{0}, dropped{0}, bytes_sent{0}, accepted{0},
        repeats{0}, duplicates{0}, stale{0}, wrong_size{0}, other_sender{0};
  } n;
};

std::uint64_t PortMirror::LayoutHash() noexcept { return kLayoutHash; }
int PortMirror::PlanHeaderBytes() noexcept { return kPlanHeaderBytes; }
int PortMirror::ValueBytes(MirrorPort p) noexcept { return PortValueBytes(p); }

PortMirror::PortMirror(const PortMirrorConfig& config, TeamBus* bus, MirrorEnd end, int robot)
    : config_(config),
      bus_(bus),
      end_(end),
      robot_(end == MirrorEnd::kRobot ? robot : -1),
      layout_(kLayoutHash),
      plan_header_bytes_(kPlanHeaderBytes),
      resend_ns_(static_cast<std::int64_t>(config.resend_period * 1e9)),
      poll_ns_(static_cast<std::int64_t>(config.poll_period * 1e9)),
      channels_(std::make_unique<ChannelState[]>(Uz(kMirrorPorts * kMaxRobots))),
      held_(std::make_unique<std::uint8_t[]>(Uz(kMaxDatagramBytes))) {}

std::unique_ptr<PortMirror> PortMirror::Open(const PortMirrorConfig& config, TeamBus* bus, MirrorEnd end, int robot,
                                             std::string* error) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<PortMirror> {
    if (error != nullptr) *error = "port mirror: " + why;
    return nullptr;
  };
  if (bus == nullptr) return fail("no team bus");
  if (config.robots < 1 || config.robots > kMaxRobots) {
    return fail("robots " + std::to_string(config.robots) + " is not in [1, " + std::to_string(kMaxRobots) + "]");
  }
  if (end == MirrorEnd::kRobot && (robot < 0 || robot >= config.robots)) {
    return fail("robot " + std::to_string(robot) + " is not in [0, " + std::to_string(config.robots - 1) + "]");
  }
  if (!(config.resend_period > 0.0 && config.resend_period <= 10.0)) {
    return fail("resend_period " + std::to_string(config.resend_period) + " s is not in (0, 10]");
  }
  if (config.fifo && (config.priority < 1 || config.priority > 99)) {
    return fail("priority " + std::to_string(config.priority) + " is not in [1, 99] (fifo)");
  }
  if (!(config.poll_period > 0.0 && config.poll_period <= 1.0)) {
    return fail("poll_period " + std::to_string(config.poll_period) + " s is not in (0, 1]");
  }
  if (config.copies < 1 || config.copies > 4) return fail("copies " + std::to_string(config.copies) + " is not in [1, 4]");
  if (config.black_box_repeats < 1 || config.black_box_repeats > 1000) {
    return fail("black_box_repeats " + std::to_string(config.black_box_repeats) + " is not in [1, 1000]");
  }
  const MirrorFaults& f = config.faults;
  if (!(f.drop_share >= 0.0 && f.drop_share <= 1.0)) return fail("faults.drop_share " + std::to_string(f.drop_share) + " is not in [0, 1]");
  if (f.drop_every < 0 || f.duplicate_every < 0 || f.reorder_every < 0) {
    return fail("faults.drop_every, duplicate_every and reorder_every must be ≥ 0");
  }
  const std::size_t longest = std::strlen("_HAL_RESET_") + 1;  // the longest port name and one digit
  if (config.channel_prefix.empty() || config.channel_prefix.size() + longest >= Uz(LcmUdpSocket::kChannelBytes)) {
    return fail("channel_prefix '" + config.channel_prefix + "' must have 1 to " +
                std::to_string(Uz(LcmUdpSocket::kChannelBytes) - longest - 1) + " characters");
  }
  std::unique_ptr<PortMirror> m(new PortMirror(config, bus, end, robot));
  // The group this end reads: robot i's own (group + 1 + i), or the coordinator's (the group).
  std::string why;
  m->socket_ = LcmUdpSocket::Open(config.net, kMaxDatagramBytes, &why, end == MirrorEnd::kRobot ? 1 + robot : 0);
  if (!m->socket_) return fail(why);
  for (int p = kMirrorPortFirst; p <= kMirrorPorts; ++p) {
    for (int r = 0; r < config.robots; ++r) {
      const std::string name = config.channel_prefix + "_" + kNames[Uz(p)] + "_" + std::to_string(r);
      std::memcpy(m->At(static_cast<MirrorPort>(p), r).name.data(), name.c_str(), name.size() + 1);
    }
  }
  std::random_device rd;
  do {
    m->sender_ = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ static_cast<std::uint64_t>(base::MonotonicNowNs());
  } while (m->sender_ == 0);
  m->draw_state_ = f.seed;
  return m;
}

PortMirror::~PortMirror() { Stop(); }

void PortMirror::Prologue(const char* name) noexcept {
  base::ThreadRequest req;
  req.name = name;
  req.fifo = config_.fifo;
  req.priority = config_.priority;
  if (base::ApplyToCurrentThread(req).all_granted()) granted_.fetch_add(1, std::memory_order_acq_rel);
}

bool PortMirror::Start(std::string* error) {
  if (tx_.joinable() || rx_.joinable()) return true;
  stop_.store(false, std::memory_order_release);
  try {
    tx_ = std::thread([this] {
      Prologue("mirror-tx");
      while (!stop_.load(std::memory_order_acquire)) {
        const std::uint32_t seen = outbox_.generation();
        const std::int64_t now = base::MonotonicNowNs();
        (void)PumpSend(now);
        const timespec until = base::FromNanos(now + poll_ns_);
        (void)outbox_.WaitForChange(seen, &until);
      }
    });
    rx_ = std::thread([this] {
      Prologue("mirror-rx");
      while (!stop_.load(std::memory_order_acquire)) (void)PumpReceive(base::MonotonicNowNs() + 50'000'000, 1);
    });
  } catch (const std::system_error& e) {
    Stop();
    if (error != nullptr) *error = std::string("port mirror: a thread did not start: ") + e.what();
    return false;
  }
  return true;
}

void PortMirror::Stop() {
  stop_.store(true, std::memory_order_release);
  outbox_.Signal();
  if (tx_.joinable()) tx_.join();
  if (rx_.joinable()) rx_.join();
}

PortMirror::ChannelState& PortMirror::At(MirrorPort p, int robot) noexcept {
  return channels_[Uz((static_cast<int>(p) - kMirrorPortFirst) * kMaxRobots + robot)];
}
const PortMirror::ChannelState& PortMirror::At(MirrorPort p, int robot) const noexcept {
  return channels_[Uz((static_cast<int>(p) - kMirrorPortFirst) * kMaxRobots + robot)];
}

bool PortMirror::Writes(MirrorPort p, int robot) const noexcept {
  if (robot < 0 || robot >= config_.robots) return false;
  return end_ == MirrorEnd::kCoordinator ? MirrorPortToRobot(p) : (!MirrorPortToRobot(p) && robot == robot_);
}
bool PortMirror::Reads(MirrorPort p, int robot) const noexcept {
  if (robot < 0 || robot >= config_.robots) return false;
  return end_ == MirrorEnd::kCoordinator ? !MirrorPortToRobot(p) : (MirrorPortToRobot(p) && robot == robot_);
}

std::string PortMirror::Channel(MirrorPort p, int robot) const { return At(p, robot).name.data(); }

int PortMirror::DatagramBytes(MirrorPort p, int robot, int value_bytes) const noexcept {
  return 8 + static_cast<int>(std::strlen(At(p, robot).name.data())) + 1 + kPortHeaderBytes + value_bytes;
}

bool PortMirror::Draw(double share) noexcept {
  if (share <= 0.0) return false;
  return static_cast<double>(SplitMix(&draw_state_) >> 11) * 0x1.0p-53 < share;
}

void PortMirror::Transmit(ChannelState& c, const char* name, int bytes, int group) noexcept {
  const MirrorFaults& f = config_.faults;
  ++datagrams_;
  const auto every = [this](int k) { return k > 0 && datagrams_ % static_cast<std::uint64_t>(k) == 0; };
  if (every(f.drop_every) || Draw(f.drop_share)) {
    Bump(&c.n.dropped);
    return;
  }
  const auto send = [this](ChannelState& on, const char* ch, int n, int g) {
    if (socket_->Send(ch, n, g)) {
      Bump(&on.n.sent);
      Bump(&on.n.bytes_sent, 8 + static_cast<std::int64_t>(std::strlen(ch)) + 1 + n);  // DatagramBytes
    } else {
      Bump(&on.n.send_failed);
    }
  };
  const bool hold = every(f.reorder_every) && held_channel_ == nullptr;
  if (hold) {  // sent after the next datagram
    std::memcpy(held_.get(), socket_->payload(), Uz(bytes));
    held_channel_ = &c;
    held_bytes_ = bytes;
    held_group_ = group;
    return;
  }
  send(c, name, bytes, group);
  if (every(f.duplicate_every)) send(c, name, bytes, group);
  if (held_channel_ != nullptr) {
    std::memcpy(socket_->payload(), held_.get(), Uz(held_bytes_));
    send(*held_channel_, held_channel_->name.data(), held_bytes_, held_group_);
    held_channel_ = nullptr;
  }
}

void PortMirror::SendValue(ChannelState& c, MirrorPort p, int robot, const void* value, int bytes, bool fresh,
                           std::int64_t now_ns) noexcept {
  if (fresh) ++c.generation;
  PortDatagramHeader h;
  h.utime_us = now_ns / 1000;
  h.layout_hash = layout_;
  h.sender = sender_;
  h.generation = c.generation;
  h.port = static_cast<int>(p);
  h.robot = robot;
  h.bytes = bytes;
  std::uint8_t* out = socket_->payload();
  // The window and the receipt go out `copies` times; every copy is encoded again (a datagram
  // held back by the reorder fault may have taken the buffer meanwhile).
  const int sends = fresh && (p == MirrorPort::kWindow || p == MirrorPort::kReceipt) ? config_.copies : 1;
  const int group = MirrorPortToRobot(p) ? 1 + robot : 0;
  c.has_value = true;
  c.last_send_ns = now_ns;
  for (int k = 0; k < sends; ++k) {
    h.sequence = ++c.sequence;
    const int n = EncodePortDatagram(h, nullptr, out, kMaxDatagramBytes);
    if (n < 0) {
      Bump(&c.n.send_failed);
      return;
    }
    if (p == MirrorPort::kPlan && bytes == kPlanHeaderBytes) {  // the header: head, then payload_share
      const auto* m = static_cast<const RobotPlanMsg*>(value);
      std::memcpy(out + kPortHeaderBytes, static_cast<const void*>(m), Uz(kPlanHeadBytes));
      std::memcpy(out + kPortHeaderBytes + kPlanHeadBytes, &m->payload_share, sizeof(double));
    } else {
      std::memcpy(out + kPortHeaderBytes, value, Uz(bytes));
    }
    if (!fresh || k > 0) Bump(&c.n.resent);
    Transmit(c, c.name.data(), n, group);
  }
}

int PortMirror::PumpSend(std::int64_t now_ns) noexcept {
  const std::uint64_t before = datagrams_;
  for (int r = 0; r < config_.robots; ++r) {
    if (end_ == MirrorEnd::kRobot && r != robot_) continue;
    auto due = [&](const ChannelState& c) { return now_ns - c.last_send_ns >= resend_ns_; };
    // A state-like port (mode, run, start): sent when it changes (once `known`), and re-sent
    // every resend_period; `bits` is the value as it is compared.
    auto state = [&](MirrorPort p, const void* value, int bytes, const std::array<std::uint64_t, 3>& bits,
                     bool known = true) {
      ChannelState& c = At(p, r);
      const bool changed = known && (!c.has_value || bits != c.last_bits);
      if (changed || (c.has_value && due(c))) {
        c.last_bits = bits;
        SendValue(c, p, r, value, bytes, changed, now_ns);
      }
    };
    // A one-off value (a black-box trigger, the start readings): sent when `fresh`, then
    // black_box_repeats − 1 times more at the re-send period.
    auto repeated = [&](MirrorPort p, const void* value, bool fresh) {
      ChannelState& c = At(p, r);
      if (fresh) {
        c.repeats_left = config_.black_box_repeats - 1;
        SendValue(c, p, r, value, PortValueBytes(p), true, now_ns);
      } else if (c.repeats_left > 0 && due(c)) {
        --c.repeats_left;
        SendValue(c, p, r, value, PortValueBytes(p), false, now_ns);
      }
    };
    if (end_ == MirrorEnd::kCoordinator) {
      RobotPorts& rp = bus_->robot[Uz(r)];
      SubproblemPorts& sp = bus_->subproblem[Uz(r)];
      if (sp.window.Update()) {
        SendValue(At(MirrorPort::kWindow, r), MirrorPort::kWindow, r, static_cast<const void*>(&sp.window.Read()),
                  PortValueBytes(MirrorPort::kWindow), true, now_ns);
      }
      if (rp.plan_in.Update()) {
        const RobotPlanMsg& m = rp.plan_in.Read();
        SendValue(At(MirrorPort::kPlan, r), MirrorPort::kPlan, r, static_cast<const void*>(&m),
                  m.own_slice ? kPlanHeaderBytes : kPlanFullBytes, true, now_ns);
      }
      {
        const std::uint8_t mode = rp.mode.load(std::memory_order_acquire);
        state(MirrorPort::kMode, &mode, 1, {mode, 0, 0});
      }
      {
        // A request is consumed here (this bus's robot loop does not run) and counted: the
        // count is the state, re-sent, and robot i's end resets once per new count.
        ChannelState& c = At(MirrorPort::kHalReset, r);
        const bool requested = rp.hal_reset.exchange(false, std::memory_order_acq_rel);
        if (requested || (c.has_value && due(c))) {
          const std::uint64_t count = c.generation + (requested ? 1 : 0);
          SendValue(c, MirrorPort::kHalReset, r, &count, 8, requested, now_ns);
        }
      }
      {
        base::TripleBuffer<BlackBoxTrigger>& bb = bus_->black_box[Uz(r)];
        const bool fresh = bb.Update();
        repeated(MirrorPort::kBlackBox, &bb.Read(), fresh);
      }
      {
        // The run's state, the same for every robot: sent on a change, and re-sent.
        const std::int64_t run[3] = {
            bus_->stop_at_ns.load(std::memory_order_acquire),
            static_cast<std::int64_t>((bus_->stop_requested.load(std::memory_order_acquire) ? kRunStopRequested : 0) |
                                      (bus_->coordinator_done.load(std::memory_order_acquire) ? kRunCoordinatorDone : 0) |
                                      (bus_->team_go.load(std::memory_order_acquire) ? kRunGo : 0)),
            bus_->team_origin_ns.load(std::memory_order_acquire)};
        state(MirrorPort::kRun, run, static_cast<int>(sizeof(run)),
              {static_cast<std::uint64_t>(run[0]), static_cast<std::uint64_t>(run[1]), static_cast<std::uint64_t>(run[2])});
      }
      {
        // Every robot's start reading, once all have come (--hal can): a few times, then no more.
        bool all = true;
        for (int j = 0; j < config_.robots; ++j) all = all && bus_->can.start_ready[Uz(j)].load(std::memory_order_acquire);
        repeated(MirrorPort::kTeamInitial, bus_->can.start.data(), !At(MirrorPort::kTeamInitial, r).has_value && all);
      }
    } else {
      RobotPorts& rp = bus_->robot[Uz(r)];
      SubproblemPorts& sp = bus_->subproblem[Uz(r)];
      if (sp.receipt.Update()) {
        SendValue(At(MirrorPort::kReceipt, r), MirrorPort::kReceipt, r, &sp.receipt.Read(),
                  PortValueBytes(MirrorPort::kReceipt), true, now_ns);
      }
      if (rp.observed_out.Update()) {
        SendValue(At(MirrorPort::kObserved, r), MirrorPort::kObserved, r, &rp.observed_out.Read(),
                  PortValueBytes(MirrorPort::kObserved), true, now_ns);
      }
      if (rp.safety_out.Update()) {
        SendValue(At(MirrorPort::kSafety, r), MirrorPort::kSafety, r, &rp.safety_out.Read(),
                  PortValueBytes(MirrorPort::kSafety), true, now_ns);
      }
      {
        // The progress line's numbers change every period: sent at the re-send period only.
        ChannelState& c = At(MirrorPort::kProgress, r);
        if (due(c)) {
          const double xz[2] = {rp.progress_x.load(std::memory_order_relaxed), rp.progress_z.load(std::memory_order_relaxed)};
          const bool changed = !c.has_value || Bits(xz[0]) != c.last_bits[0] || Bits(xz[1]) != c.last_bits[1];
          c.last_bits = {Bits(xz[0]), Bits(xz[1])};
          SendValue(c, MirrorPort::kProgress, r, xz, static_cast<int>(sizeof(xz)), changed, now_ns);
        }
      }
      {
        // The run-time origin, once the simulator (or this robot's start) has set it, and the
        // stop this part was asked for.
        const std::int64_t start[2] = {
            bus_->run_origin_ns.load(std::memory_order_acquire),
            static_cast<std::int64_t>((bus_->robot_stop_asked[Uz(r)].load(std::memory_order_acquire) ? kStartStopAsked : 0) |
                                      (bus_->robot_set_up[Uz(r)].load(std::memory_order_acquire) ? kStartSetUp : 0))};
        state(MirrorPort::kStart, start, static_cast<int>(sizeof(start)),
              {static_cast<std::uint64_t>(start[0]), static_cast<std::uint64_t>(start[1]), 0},
              start[0] != 0 || start[1] != 0);
      }
      {
        // The start reading (--hal can), once it is on the bus: a few times, then no more.
        repeated(MirrorPort::kInitial, &bus_->can.start[Uz(r)],
                 !At(MirrorPort::kInitial, r).has_value && bus_->can.start_ready[Uz(r)].load(std::memory_order_acquire));
      }
    }
  }
  return static_cast<int>(datagrams_ - before);
}

void PortMirror::Refuse(std::atomic<std::int64_t>* counter, const char* what, const char* channel) noexcept {
  Bump(counter);
  std::snprintf(last_refusal_.data(), last_refusal_.size(), "%s on '%.48s'", what, channel);
}

void PortMirror::Handle(const char* channel, const std::uint8_t* payload, int bytes) noexcept {
  const std::size_t prefix = config_.channel_prefix.size();
  if (std::strncmp(channel, config_.channel_prefix.c_str(), prefix) != 0 || channel[prefix] != '_') {
    Bump(&ignored_);  // another team's, or another kind of message on the group
    return;
  }
  PortDatagramHeader h;
  const std::uint8_t* value = nullptr;
  if (!DecodePortDatagram(payload, bytes, &h, &value)) return Refuse(&malformed_, "not an lcmt_port_value", channel);
  if (h.layout_hash != layout_) return Refuse(&other_layout_, "another build's layout", channel);
  if (h.port < kMirrorPortFirst || h.port > kMirrorPorts || h.robot < 0 || h.robot >= config_.robots) {
    return Refuse(&unknown_port_, "unknown port or robot", channel);
  }
  const auto p = static_cast<MirrorPort>(h.port);
  ChannelState& c = At(p, h.robot);
  if (std::strncmp(channel, c.name.data(), c.name.size()) != 0) {
    return Refuse(&unknown_port_, "a channel name that is not its port's", channel);
  }
  if (!Reads(p, h.robot)) {
    Bump(&ignored_);  // its own, looped back, or another robot's (a host hears every group joined on it)
    return;
  }
  if (!SizeFits(p, value, h.bytes)) {
    Bump(&c.n.wrong_size);
    std::snprintf(last_refusal_.data(), last_refusal_.size(), "%d bytes on '%.48s'", h.bytes, channel);
    return;
  }
  if (c.locked_sender == 0) c.locked_sender = h.sender;
  if (h.sender != c.locked_sender) {
    Bump(&c.n.other_sender);
    return;
  }
  if (h.sequence == c.last_sequence) {
    Bump(&c.n.duplicates);
    return;
  }
  if (h.sequence < c.last_sequence) {
    Bump(&c.n.stale);
    return;
  }
  c.last_sequence = h.sequence;
  if (end_ == MirrorEnd::kCoordinator) heard_ns_[Uz(h.robot)].store(base::MonotonicNowNs(), std::memory_order_relaxed);
  if (h.generation <= c.applied_generation) {
    Bump(&c.n.repeats);
    return;
  }
  c.applied_generation = h.generation;
  Apply(p, h.robot, value, h.bytes);
  Bump(&c.n.accepted);
}

void PortMirror::Apply(MirrorPort p, int robot, const std::uint8_t* v, int bytes) noexcept {
  RobotPorts& rp = bus_->robot[Uz(robot)];
  SubproblemPorts& sp = bus_->subproblem[Uz(robot)];
  switch (p) {
    case MirrorPort::kWindow:
      std::memcpy(static_cast<void*>(&sp.window.WriteSlot()), v, sizeof(RobotWindow));
      sp.window.Publish();
      sp.window_event.Signal();
      return;
    case MirrorPort::kPlan: {
      RobotPlanMsg& m = rp.plan_in.WriteSlot();
      if (bytes == kPlanFullBytes) {
        std::memcpy(static_cast<void*>(&m), v, sizeof(RobotPlanMsg));
      } else {  // the header: the slot's slice is not read (own_slice)
        std::memcpy(static_cast<void*>(&m), v, Uz(kPlanHeadBytes));
        std::memcpy(&m.payload_share, v + kPlanHeadBytes, sizeof(double));
      }
      rp.plan_in.Publish();
      return;
    }
    case MirrorPort::kMode: rp.mode.store(v[0], std::memory_order_release); return;
    case MirrorPort::kHalReset: rp.hal_reset.store(true, std::memory_order_release); return;
    case MirrorPort::kBlackBox: {
      std::memcpy(static_cast<void*>(&bus_->black_box[Uz(robot)].WriteSlot()), v, sizeof(BlackBoxTrigger));
      bus_->black_box[Uz(robot)].Publish();
      return;
    }
    case MirrorPort::kReceipt:
      std::memcpy(static_cast<void*>(&sp.receipt.WriteSlot()), v, sizeof(RobotSliceReceipt));
      sp.receipt.Publish();
      sp.receipt_event.Signal();
      return;
    case MirrorPort::kObserved:
      std::memcpy(static_cast<void*>(&rp.observed_out.WriteSlot()), v, sizeof(ObservedRobot));
      rp.observed_out.Publish();
      return;
    case MirrorPort::kSafety:
      std::memcpy(static_cast<void*>(&rp.safety_out.WriteSlot()), v, sizeof(RobotSafetyInputs));
      rp.safety_out.Publish();
      return;
    case MirrorPort::kProgress: {
      double xz[2];
      std::memcpy(xz, v, sizeof(xz));
      rp.progress_x.store(xz[0], std::memory_order_relaxed);
      rp.progress_z.store(xz[1], std::memory_order_relaxed);
      return;
    }
    case MirrorPort::kRun: {
      std::int64_t run[3];
      std::memcpy(run, v, sizeof(run));
      const auto flags = static_cast<std::uint64_t>(run[1]);
      // Latches: a run that ends does not start again, so a value that arrives out of order
      // (a re-send overtaken) never clears them.
      if (run[0] >= 0) bus_->stop_at_ns.store(run[0], std::memory_order_release);
      if ((flags & kRunStopRequested) != 0) bus_->stop_requested.store(true, std::memory_order_release);
      if ((flags & kRunCoordinatorDone) != 0) bus_->coordinator_done.store(true, std::memory_order_release);
      if ((flags & kRunGo) != 0) bus_->team_go.store(true, std::memory_order_release);
      if (run[2] != 0) bus_->team_origin_ns.store(run[2], std::memory_order_release);
      return;
    }
    case MirrorPort::kInitial:
      std::memcpy(static_cast<void*>(&bus_->can.start[Uz(robot)]), v, sizeof(hal::RobotState));
      bus_->can.start_ready[Uz(robot)].store(true, std::memory_order_release);
      bus_->can.started.Arrive();  // once: a repeat is not applied again
      return;
    case MirrorPort::kStart: {
      std::int64_t start[2];
      std::memcpy(start, v, sizeof(start));
      if (start[0] != 0) bus_->robot_origin_ns[Uz(robot)].store(start[0], std::memory_order_release);
      const auto flags = static_cast<std::uint64_t>(start[1]);
      if ((flags & kStartStopAsked) != 0) bus_->robot_stop_asked[Uz(robot)].store(true, std::memory_order_release);
      if ((flags & kStartSetUp) != 0) bus_->robot_set_up[Uz(robot)].store(true, std::memory_order_release);
      return;
    }
    case MirrorPort::kTeamInitial: {
      // The others' readings (its own is its own): each arrives once on this bus's `started`.
      for (int j = 0; j < config_.robots; ++j) {
        if (j == robot_ || bus_->can.start_ready[Uz(j)].load(std::memory_order_acquire)) continue;
        std::memcpy(static_cast<void*>(&bus_->can.start[Uz(j)]), v + Uz(j) * sizeof(hal::RobotState),
                    sizeof(hal::RobotState));
        bus_->can.start_ready[Uz(j)].store(true, std::memory_order_release);
        bus_->can.started.Arrive();
      }
      return;
    }
  }
}

int PortMirror::PumpReceive(std::int64_t until_ns, int want) noexcept {
  int handled = 0;
  for (;;) {
    const char* channel = nullptr;
    const std::uint8_t* payload = nullptr;
    int bytes = 0;
    while (socket_->Read(&channel, &payload, &bytes)) {
      Handle(channel, payload, bytes);
      ++handled;
    }
    if (handled >= want || !socket_->Wait(until_ns)) return handled;
  }
}

MirrorChannelCounts PortMirror::counts(MirrorPort p, int robot) const noexcept {
  MirrorChannelCounts out;
  if (static_cast<int>(p) < kMirrorPortFirst || static_cast<int>(p) > kMirrorPorts || robot < 0 || robot >= kMaxRobots) {
    return out;
  }
  const auto& n = At(p, robot).n;
  const auto get = [](const std::atomic<std::int64_t>& a) { return a.load(std::memory_order_relaxed); };
  out.sent = get(n.sent);
  out.resent = get(n.resent);
  out.send_failed = get(n.send_failed);
  out.dropped = get(n.dropped);
  out.bytes_sent = get(n.bytes_sent);
  out.accepted = get(n.accepted);
  out.repeats = get(n.repeats);
  out.duplicates = get(n.duplicates);
  out.stale = get(n.stale);
  out.wrong_size = get(n.wrong_size);
  out.other_sender = get(n.other_sender);
  return out;
}

MirrorChannelCounts PortMirror::total() const noexcept {
  MirrorChannelCounts t;
  for (int p = kMirrorPortFirst; p <= kMirrorPorts; ++p) {
    for (int r = 0; r < config_.robots; ++r) {
      const MirrorChannelCounts c = counts(static_cast<MirrorPort>(p), r);
      t.sent += c.sent;
      t.resent += c.resent;
      t.send_failed += c.send_failed;
      t.dropped += c.dropped;
      t.bytes_sent += c.bytes_sent;
      t.accepted += c.accepted;
      t.repeats += c.repeats;
      t.duplicates += c.duplicates;
      t.stale += c.stale;
      t.wrong_size += c.wrong_size;
      t.other_sender += c.other_sender;
    }
  }
  return t;
}

MirrorRefusals PortMirror::refusals() const noexcept {
  MirrorRefusals r;
  r.malformed = malformed_.load(std::memory_order_relaxed);
  r.other_layout = other_layout_.load(std::memory_order_relaxed);
  r.unknown_port = unknown_port_.load(std::memory_order_relaxed);
  r.ignored = ignored_.load(std::memory_order_relaxed);
  r.last = last_refusal_;
  return r;
}

}  // namespace aclm::firmware

#pragma once
// Port mirrors (docs/deployment.md "Port mirrors"): the team bus's latest-value ports that cross
// between the coordinator and robot i, carried over UDP multicast so that each part can keep
// its own TeamBus in its own heap, on its own computer.
//
// On the writer's side the mirror is the port's one reader: it takes each fresh value (a
// triple buffer's Update, an atomic that changed) and sends it as one LCM-framed datagram
// (lcmt_port_value: layout hash, port, robot, sequence number, value generation, the sender's
// clock, then the value's raw bytes) on channel <prefix>_<PORT>_<robot>. On the reader's side
// the mirror is the port's one writer: it writes the value into its own bus's copy of the port
// and signals the port's wake event where the reader waits on one (the window, the receipt).
//
// Latest-value semantics, as the ports have in one process: a lost value is replaced by the
// next one. A datagram with a sequence number at or below the last accepted one on its channel
// (a duplicate, or one overtaken on the way) is dropped and counted. State-like ports (the mode,
// the HAL-reset requests, the progress, the latest black-box trigger) are re-sent every
// `resend_period`, so that a lost change is repeated; a re-sent value keeps its generation,
// so a receiver applies it once (a repeated HAL-reset request resets the HAL once). A datagram
// of another build (layout hash), of the wrong size for its port, of an unknown port or robot,
// or from a second writer of the same channel is refused and counted, never applied.
//
// Roles: the coordinator's end sends robot i's window, plan header, mode, HAL-reset requests,
// black-box trigger and the run's state (to group + 1 + i, as UdpLink's couplings) and reads
// every robot's receipt, observation, safety inputs, progress and run-time origin (sent to the
// group itself); robot i's end the other way round. Each end joins only the group it reads.
//
// Threads: writers on RT threads only publish into their bus as before, and may call Notify()
// (a futex wake: no allocation, lock or throw) so that the value leaves at once instead of at
// the sender's next look (every `poll_period`). The socket I/O runs on the mirror's own two
// threads (Start): `mirror-tx` (PumpSend) and `mirror-rx` (PumpReceive). PumpSend and
// PumpReceive allocate, lock and throw nothing (sendto, ppoll, recv into the buffers Open made);
// tests call them directly, without the threads.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "aclm/base/team_size.h"
#include "aclm/base/thread_setup.h"
#include "aclm/base/wake_event.h"
#include "aclm/firmware/plan/lcm_udp_socket.h"

namespace aclm::firmware {

struct TeamBus;

// The mirrored ports (stable values: they are the datagram's port id).
enum class MirrorPort : std::uint8_t {
  kWindow = 1,    // SubproblemPorts::window (+ window_event)      coordinator → robot i, per solve
  kPlan = 2,      // RobotPorts::plan_in: the header (own_slice) or the whole plan   coordinator → robot i
  kMode = 3,      // RobotPorts::mode                              coordinator → robot i, state (re-sent)
  kHalReset = 4,  // RobotPorts::hal_reset, as a request count     coordinator → robot i, state (re-sent)
  kBlackBox = 5,  // TeamBus::black_box[i]                         coordinator → robot i, re-sent a few times
  kReceipt = 6,   // SubproblemPorts::receipt (+ receipt_event)    robot i → coordinator, per ADMM answer
  kObserved = 7,  // RobotPorts::observed_out                      robot i → coordinator, per control period
  kSafety = 8,    // RobotPorts::safety_out                        robot i → coordinator, per control period
  kProgress = 9,  // RobotPorts::progress_x, progress_z            robot i → coordinator, state (re-sent)
  // The run's state from the coordinator: TeamBus::stop_at_ns, stop_requested and
  // coordinator_done, as {stop_at_ns, flags} (bit 0 stop requested, bit 1 coordinator done);
  // coordinator → robot i, state (re-sent). Robot i's end stores them on its bus, where the
  // simulator's stepper and robot i's subproblem read them.
  kRun = 10,
  // Robot i's run-time origin on its own clock (TeamBus::run_origin_ns of its bus, once not 0)
  // and whether its part was asked to stop (TeamBus::robot_stop_asked[i]), as {origin, flags};
  // robot i → coordinator, state (re-sent once either is set), kept in robot_origin_ns[i] and
  // robot_stop_asked[i] (a latch).
  kStart = 11,
  // --hal can: robot i's zero-gain reading before its motors are activated
  // (CanLockstepPorts::start[i], once start_ready[i]), from which the coordinator's part
  // computes the robots' nominal poses; robot i → coordinator, sent black_box_repeats times,
  // applied once (it arrives on the coordinator's CanLockstepPorts::started).
  kInitial = 12,
  // --hal can, robots off the bus: every robot's start reading (CanLockstepPorts::start, the
  // coordinator's, once all have come), so that robot i's part computes every robot's nominal
  // pose as one process does; coordinator → robot i, sent black_box_repeats times, applied once.
  kTeamInitial = 13,
};
inline constexpr int kMirrorPorts = 13;
inline constexpr int kMirrorPortFirst = 1;
const char* ToString(MirrorPort p) noexcept;  // "WINDOW", "PLAN", … (the channel's middle)
bool MirrorPortToRobot(MirrorPort p) noexcept;  // written by the coordinator, read by robot i

enum class MirrorEnd : std::uint8_t { kCoordinator = 0, kRobot = 1 };

// Fault injection on the sending side (tests, benches): applied to every datagram this end
// sends, counted over all its channels in send order (the k-th datagram is the k-th sent).
struct MirrorFaults {
  int drop_every = 0;        // drop every k-th datagram (0: none)
  double drop_share = 0.0;   // and each datagram with this probability (seeded draw)
  int duplicate_every = 0;   // send every k-th datagram twice
  int reorder_every = 0;     // hold every k-th datagram back and send it after the next one
  std::uint64_t seed = 1;
};

struct PortMirrorConfig {
  LcmUdpConfig net;                         // group, port, ttl: a port of its own (not the ADMM link's)
  std::string channel_prefix = "ACLM_PORT";
  int robots = 0;                           // team size
  double resend_period = 0.02;              // s: state-like ports re-sent at this period (50 Hz)
  double poll_period = 0.001;               // s: the sender looks for fresh values it was not told of
  int black_box_repeats = 10;               // a black-box trigger is sent this many times
  // The window and the receipt, which a part waits for (a lost one costs the solve): each fresh
  // value is sent this many times back to back (1–4; a copy is a repeat on arrival). Against
  // independent losses only: a burst takes every copy.
  int copies = 1;
  // The mirror's threads: SCHED_FIFO at this priority (1–99) when `fifo`, else SCHED_OTHER.
  // Behind SCHED_FIFO loops a SCHED_OTHER mirror sends late, and a value is replaced before it
  // leaves more often.
  bool fifo = false;
  int priority = 0;
  MirrorFaults faults;
};

// What one end did on one channel (port, robot). Counted by the mirror's threads.
struct MirrorChannelCounts {
  std::int64_t sent = 0;          // datagrams handed to the socket (re-sends included)
  std::int64_t resent = 0;        // of those, re-sends of a value already sent
  std::int64_t send_failed = 0;   // refused by the stack
  std::int64_t dropped = 0;       // dropped by fault injection
  std::int64_t bytes_sent = 0;    // UDP payload bytes (LCM framing + header + value)
  std::int64_t accepted = 0;      // applied to this end's bus
  std::int64_t repeats = 0;       // a value already applied, sent again (not applied again)
  std::int64_t duplicates = 0;    // the same sequence number again
  std::int64_t stale = 0;         // an older sequence number than one accepted
  std::int64_t wrong_size = 0;    // a value of another size than the port's
  std::int64_t other_sender = 0;  // a second writer of the channel
};

// Datagrams refused before they could be given a channel of this end.
struct MirrorRefusals {
  std::int64_t malformed = 0;     // too short, not lcmt_port_value, a length that does not add up
  std::int64_t other_layout = 0;  // another build's layout hash
  std::int64_t unknown_port = 0;  // a port id or robot that does not exist, or a channel name that does not match them
  std::int64_t ignored = 0;       // not for this end (another channel, its own looped back, another robot's)
  // The last refusal (malformed / other_layout / unknown_port), for the summary.
  std::array<char, 96> last{};
};

// The wire layout (lcmt_port_value, LCM's encoding: big-endian, after the type's fingerprint).
struct PortDatagramHeader {
  std::int64_t utime_us = 0;
  std::uint64_t layout_hash = 0;
  std::uint64_t sender = 0;
  std::uint64_t sequence = 0;
  std::uint64_t generation = 0;
  int port = 0;
  int robot = 0;
  int bytes = 0;
};
inline constexpr int kPortHeaderBytes = 8 + 5 * 8 + 1 + 1 + 4;  // fingerprint + fields
// Writes header + value into out (capacity bytes): the encoded size, or −1 if it does not fit.
int EncodePortDatagram(const PortDatagramHeader& h, const void* value, std::uint8_t* out, int capacity) noexcept;
// Reads the header (false: too short, another type's fingerprint, or a length that does not
// match `bytes`); *value points at the value's bytes inside `in`.
bool DecodePortDatagram(const std::uint8_t* in, int bytes, PortDatagramHeader* h, const std::uint8_t** value) noexcept;

class PortMirror {
 public:
  // The layout of everything the mirrors carry in this build (sizes, alignments and offsets
  // of the port types, the plan's capacity, the team size, the byte order): two parts exchange
  // raw bytes only if theirs are equal.
  static std::uint64_t LayoutHash() noexcept;
  // The bytes of a plan's header on the wire (everything but the robot's slice).
  static int PlanHeaderBytes() noexcept;
  // A port's value on the wire (the plan: its header; a plan with its slice is sizeof(RobotPlanMsg)).
  static int ValueBytes(MirrorPort p) noexcept;

  // Start-up: checks the config, opens and joins the socket, names the channels. `robot`:
  // which robot this end is (kRobot); ignored for the coordinator. Null and *error naming the
  // setting that was wrong. The bus must outlive the mirror.
  static std::unique_ptr<PortMirror> Open(const PortMirrorConfig& config, TeamBus* bus, MirrorEnd end, int robot,
                                          std::string* error);
  ~PortMirror();  // stops the threads
  PortMirror(const PortMirror&) = delete;
  PortMirror& operator=(const PortMirror&) = delete;

  // Starts `mirror-tx` and `mirror-rx` (set-up). False and *error if a thread did not start.
  bool Start(std::string* error);
  // Ends both threads (within about 50 ms) and joins them. Idempotent.
  void Stop();
  // Whether both threads got what `fifo`/`priority` asked for (after Start).
  bool threads_granted() const noexcept { return granted_.load(std::memory_order_acquire) == 2; }

  // RT, any thread: a port this end writes has a fresh value; the sender looks at once.
  void Notify() noexcept { outbox_.Signal(); }

  // One look at every port this end writes (the mirror-tx thread, or a test): sends each fresh
  // value, and the state-like ports whose re-send is due at `now_ns` (CLOCK_MONOTONIC; the
  // datagram's utime). The number of datagrams sent. No allocation, lock or throw.
  int PumpSend(std::int64_t now_ns) noexcept;
  // Reads and applies the datagrams that wait (the mirror-rx thread, or a test), waiting until
  // `until_ns` (monotonic) for as long as fewer than `want` were handled (0: only those that
  // already wait). The number handled (applied or refused). No allocation, lock or throw.
  int PumpReceive(std::int64_t until_ns, int want) noexcept;

  // Set-up or tests: the faults from now on.
  void set_faults(const MirrorFaults& f) noexcept { config_.faults = f; }

  // The counts (relaxed atomics: any thread, any time).
  MirrorChannelCounts counts(MirrorPort p, int robot) const noexcept;
  MirrorChannelCounts total() const noexcept;  // every channel summed
  // The refusals; `last` is written by mirror-rx, so it is whole only after Stop() (or on
  // the thread that calls PumpReceive).
  MirrorRefusals refusals() const noexcept;
  std::uint64_t sender_id() const noexcept { return sender_; }
  std::string Channel(MirrorPort p, int robot) const;
  // One datagram's UDP payload on channel (p, robot): LCM's framing, the header, `value_bytes`.
  int DatagramBytes(MirrorPort p, int robot, int value_bytes) const noexcept;
  MirrorEnd end() const noexcept { return end_; }
  // The coordinator's end: when a datagram from robot i was last applied or repeated
  // (CLOCK_MONOTONIC of this host; 0: never). Any thread.
  std::int64_t last_heard_ns(int robot) const noexcept {
    return robot >= 0 && robot < kMaxRobots ? heard_ns_[static_cast<std::size_t>(robot)].load(std::memory_order_relaxed)
                                            : 0;
  }
  int robot() const noexcept { return robot_; }

 private:
  struct ChannelState;
  PortMirror(const PortMirrorConfig& config, TeamBus* bus, MirrorEnd end, int robot);
  bool Writes(MirrorPort p, int robot) const noexcept;
  bool Reads(MirrorPort p, int robot) const noexcept;
  ChannelState& At(MirrorPort p, int robot) noexcept;
  const ChannelState& At(MirrorPort p, int robot) const noexcept;
  // Sends value (bytes) on channel c as a new value (fresh) or a re-send.
  void SendValue(ChannelState& c, MirrorPort p, int robot, const void* value, int bytes, bool fresh,
                 std::int64_t now_ns) noexcept;
  void Transmit(ChannelState& c, const char* name, int bytes, int group) noexcept;
  void Handle(const char* channel, const std::uint8_t* payload, int bytes) noexcept;
  void Apply(MirrorPort p, int robot, const std::uint8_t* value, int bytes) noexcept;
  void Refuse(std::atomic<std::int64_t>* counter, const char* what, const char* channel) noexcept;
  bool Draw(double share) noexcept;
  void Prologue(const char* name) noexcept;  // a thread's name and scheduling (Start)

  PortMirrorConfig config_;
  TeamBus* bus_;
  MirrorEnd end_;
  int robot_;
  std::uint64_t sender_ = 0;
  std::uint64_t layout_ = 0;
  int plan_header_bytes_ = 0;
  std::int64_t resend_ns_ = 0;
  std::int64_t poll_ns_ = 0;
  std::unique_ptr<LcmUdpSocket> socket_;
  std::unique_ptr<ChannelState[]> channels_;  // kMirrorPorts × kMaxRobots
  base::WakeEvent outbox_;
  // Fault injection state (mirror-tx only).
  std::uint64_t datagrams_ = 0;
  std::uint64_t draw_state_ = 0;
  std::unique_ptr<std::uint8_t[]> held_;  // a datagram held back (reorder_every), of held_channel_
  ChannelState* held_channel_ = nullptr;
  int held_bytes_ = 0;
  int held_group_ = 0;
  // Refusals (mirror-rx only writes them).
  std::atomic<std::int64_t> malformed_{0}, other_layout_{0}, unknown_port_{0}, ignored_{0};
  std::array<char, 96> last_refusal_{};
  std::array<std::atomic<std::int64_t>, kMaxRobots> heard_ns_{};  // mirror-rx writes
  std::atomic<bool> stop_{false};
  std::atomic<int> granted_{0};
  std::thread tx_, rx_;
};

}  // namespace aclm::firmware

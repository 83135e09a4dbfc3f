#pragma once
// The ADMM iterates over a network (planning/admm_link.h; docs/deployment.md "ADMM between
// computers"). AdmmWire is the wire format: every message is its LCM type
// (firmware/lcm/lcmt_admm_coupling.lcm, lcmt_admm_iterate.lcm), with the stamp (solve,
// iteration, robot), a per-channel sequence number and the sender's clock. NetworkLink
// carries those bytes through a simulated network with the faults of [link] (LinkConfig):
// loss, a delay per message against the iteration's deadline, duplicates, a partition of
// one robot; the receiver decodes, refuses stale and duplicate copies by their stamp, and
// what missed its iteration is replaced by the sender's previous message (AdmmTeam keeps it).
// The faults are drawn per channel from the seed, in the channel's own order, so a run is
// deterministic whatever the threads' interleaving (--clock sim: the same state hash).
//
// Send/Receive are RT entry points (no allocation, lock or throw): the channels, their
// message buffers and queues are allocated by the constructor. Threads as in admm_link.h;
// SetNow/TakeSolveDelayNs/SilentRobot on the coordinator's (mpc) thread between solves,
// counts() after the run or between solves.

#include <array>
#include <cstdint>
#include <memory>

#include "aclm/firmware/config/link_config.h"
#include "aclm/base/team_size.h"
#include "aclm/planning/admm_link.h"

namespace aclm::firmware {

struct AdmmWireHeader {
  std::int64_t seq = 0;
  std::int64_t sender_ns = 0;  // on the wire in µs
  planning::IterateStamp stamp{};
  int nodes = 0;
};

// The horizon the LCM types hold (their fixed arrays).
inline constexpr int kAdmmWireMaxNodes = 100;

class AdmmWire {
 public:
  AdmmWire();
  ~AdmmWire();
  AdmmWire(const AdmmWire&) = delete;
  AdmmWire& operator=(const AdmmWire&) = delete;
  // Bytes of one encoded message (fixed per direction).
  static int EncodedBytes(planning::LinkDirection d) noexcept;
  // Values of the flat layout (admm_link.h) for a horizon of `nodes` nodes, known at run time:
  // planning::kCouplingValues<N> / kIterateValues<N>.
  static constexpr int Values(planning::LinkDirection d, int nodes) noexcept {
    return 12 * nodes + 6 + (d == planning::LinkDirection::kToRobot ? 2 : 1);
  }
  // Encodes the flat layout of admm_link.h (`count` values for h.nodes nodes) into `out`.
  // Returns the bytes written, or −1 when `capacity` is too small or count and nodes disagree.
  int Encode(planning::LinkDirection d, const AdmmWireHeader& h, const double* values, int count,
             std::uint8_t* out, int capacity) noexcept;
  // Decodes one message into the flat layout. False — `values` untouched — when the bytes are
  // not a message of this direction (fingerprint, length), or its node count disagrees with
  // `count`, or a value is not finite.
  bool Decode(planning::LinkDirection d, const std::uint8_t* in, int length, AdmmWireHeader* h, double* values,
              int count) noexcept;

 private:
  struct Messages;
  std::unique_ptr<Messages> m_;
};

// What one channel (a direction to or from one robot) saw.
struct LinkCounts {
  std::int64_t sent = 0;               // messages handed to the link
  std::int64_t bytes = 0;              // their encoded bytes
  std::int64_t lost = 0;               // dropped by the loss draw
  std::int64_t partitioned = 0;        // dropped because the robot was cut off
  std::int64_t late = 0;               // delivered after their iteration's deadline
  std::int64_t duplicated = 0;         // delivered twice
  std::int64_t accepted = 0;           // received in time with the expected stamp
  std::int64_t refused_stale = 0;      // arrived with another stamp (late, reordered)
  std::int64_t refused_duplicate = 0;  // a second copy of an accepted stamp
  std::int64_t refused_malformed = 0;  // did not decode
  std::int64_t overflow = 0;           // dropped: the channel's queue was full
  std::int64_t missed = 0;             // Receive found nothing usable
  void Add(const LinkCounts& o) noexcept;
};

// The degraded-link guard's measure (docs/deployment.md), one for every transport: per robot
// an exponential average of the share of its messages that missed their iteration (weight
// 1/32 per expected message), the robot degraded once it rises above the limit and clear
// again once it falls below half of it (hysteresis). Owned by the coordinator's thread.
class MissGuard {
 public:
  static constexpr double kAlpha = 1.0 / 32.0;
  // One expected message of robot i's: it came (got) or missed its iteration.
  static void Record(double* share, bool got) noexcept { *share += kAlpha * ((got ? 0.0 : 1.0) - *share); }
  // The degraded robot with the largest share (−1: none), *share that share (0–1), from each
  // robot's share now (shares[0..robots)).
  int Degraded(const double* shares, int robots, double limit, double* share) noexcept {
    int worst = -1;
    double worst_share = 0.0;
    for (int i = 0; i < robots && i < kMaxRobots; ++i) {
      bool& d = degraded_[static_cast<std::size_t>(i)];
      if (shares[i] > limit) d = true;
      if (shares[i] < 0.5 * limit) d = false;
      if (d && (worst < 0 || shares[i] > worst_share)) {
        worst = i;
        worst_share = shares[i];
      }
    }
    if (share != nullptr) *share = worst_share;
    return worst;
  }

 private:
  std::array<bool, kMaxRobots> degraded_{};
};

class NetworkLink final : public planning::AdmmLink {
 public:
  // Start-up (allocates). `config.loss` etc. as in LinkConfig; robots ≤ kMaxRobots; nodes ≤
  // kAdmmWireMaxNodes.
  NetworkLink(const LinkConfig& config, int robots, int nodes);
  ~NetworkLink() override;

  void Send(planning::LinkDirection d, const planning::IterateStamp& s, const double* values,
            int count) noexcept override;
  bool Receive(planning::LinkDirection d, const planning::IterateStamp& s, double* values,
               int count) noexcept override;

  // The run time of the solve about to start (the mpc thread, before the solve): the
  // senders' clock, the partition's window and the silence clock. The first call starts
  // every robot's silence clock.
  void SetNow(std::int64_t now_ns) noexcept;
  // The solve's modelled network time: Σ over its exchanges of the slowest robot's round
  // trip (each way its delay, a miss the whole deadline). Resets it.
  std::int64_t TakeSolveDelayNs() noexcept;
  // The robot silent the longest for more than silence_after (the coordinator has not
  // accepted its iterate, or it has not accepted a coupling, for that long), −1 if none;
  // *silent_s its silence.
  int SilentRobot(double* silent_s) const noexcept;
  // The robot whose link is degraded — the share of its messages (the worse direction) that
  // missed their iteration rose above miss_limit and has not yet fallen below half of it —
  // with the largest share, −1 if none; *share that share (0–1). Coordinator's thread,
  // between solves.
  int DegradedRobot(double* share) noexcept;

  const LinkCounts& counts(planning::LinkDirection d, int robot) const noexcept;
  LinkCounts Total() const noexcept;
  const LinkConfig& config() const noexcept { return config_; }
  int robots() const noexcept { return robots_; }

 private:
  struct Channel;
  Channel& At(planning::LinkDirection d, int robot) noexcept;
  const Channel& At(planning::LinkDirection d, int robot) const noexcept;
  LinkConfig config_;
  int robots_;
  int nodes_;
  std::int64_t now_ns_ = 0;
  bool started_ = false;
  std::unique_ptr<Channel[]> channels_;  // [direction][robot]
  // The solve's exchanges: the slowest round trip of each (index iteration + 1), written by
  // the coordinator's Receive(kToCoordinator).
  static constexpr int kMaxExchanges = 64;
  std::array<std::int64_t, kMaxExchanges> exchange_ns_{};
  std::int64_t solve_ = -1;
  MissGuard miss_guard_;  // DegradedRobot
};

}  // namespace aclm::firmware

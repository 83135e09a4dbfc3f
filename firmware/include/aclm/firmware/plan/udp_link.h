#pragma once
// The ADMM iterates between processes and computers (planning/admm_link.h; docs/deployment.md
// "ADMM between computers"): every message is its LCM type (AdmmWire) in one LCM UDP
// multicast datagram — the "LC02" short-message framing of LCM's udpm protocol: magic,
// sequence number, channel name, payload — so that any LCM client on the group can decode
// them (LCM's C++ client is tested). Channels: <prefix>_COUPLING_<i> (coordinator → robot i),
// sent to group + 1 + i, and <prefix>_ITERATE_<i> (robot i → coordinator), sent to the group
// itself: each host joins only the group of what it reads, so a robot's interface carries
// its own couplings, not the team's. One 9.7 kB datagram per message: on loopback one packet,
// on Ethernet the IP layer fragments it (7 frames at MTU 1500).
//
// One UdpLink per process, in one role: the coordinator's end reads the ITERATE channels,
// robot i's end reads its COUPLING channel. Receive waits — in wall time, on the socket —
// until the message stamped exactly `s` has arrived or the deadline has passed, counted from
// the start of that exchange: the first Send or Receive of its stamp (the coordinator's
// couplings go out, then it waits for the answers, one deadline for all of them).
// Messages for other channels that arrive meanwhile are kept (the latest per channel).
// WaitCoupling is the robot process's loop: the next coupling of a newer solve or iteration,
// whatever its stamp, within a timeout.
//
// Send/Receive/WaitCoupling are RT entry points: no allocation, lock or throw (fixed buffers
// from Open; sendto, poll and recv only). Not thread-safe: one thread per end, as in
// admm_link.h.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "aclm/base/team_size.h"
#include "aclm/firmware/plan/lcm_udp_socket.h"
#include "aclm/firmware/plan/network_link.h"
#include "aclm/planning/admm_link.h"

namespace aclm::firmware {

struct UdpLinkConfig {
  LcmUdpConfig net;                     // group, port, ttl
  std::string channel_prefix = "ACLM_ADMM";
  double deadline = 0.002;              // s, per iteration: how long Receive waits
  // Fault injection (tests, docs/runtime.md): each message this end sends is lost with this
  // probability (a seeded draw per message, so a lockstep run repeats). A lost message goes out
  // as a marker on the channel's `_LOST` twin, so that the receiver treats it as missed at
  // once instead of waiting out its deadline: the run stays deterministic.
  double loss = 0.0;
  std::uint64_t loss_seed = 1;
  // The degraded-link guard (MissGuard, the coordinator's end): a robot whose share of
  // iterates that missed their iteration rises above this is degraded (LinkConfig::miss_limit).
  double miss_limit = 0.5;
};

enum class UdpLinkRole { kCoordinator, kRobot };

class UdpLink final : public planning::AdmmLink {
 public:
  // Start-up (allocates, opens and joins the socket). `robot`: which robot this end is
  // (kRobot), ignored for the coordinator. Null and *error on a bad config or socket failure.
  static std::unique_ptr<UdpLink> Open(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots,
                                       int nodes, std::string* error);
  ~UdpLink() override;
  UdpLink(const UdpLink&) = delete;
  UdpLink& operator=(const UdpLink&) = delete;

  void Send(planning::LinkDirection d, const planning::IterateStamp& s, const double* values,
            int count) noexcept override;
  bool Receive(planning::LinkDirection d, const planning::IterateStamp& s, double* values,
               int count) noexcept override;
  // Optional (set-up): asked every 20 ms while Receive waits for robot i's answer; true ends
  // the wait as a miss (a robot known to be gone is not waited for until the deadline).
  void SetGiveUp(bool (*give_up)(void* context, int robot), void* context) noexcept {
    give_up_ = give_up;
    give_up_context_ = context;
  }
  // Robot end: the next coupling for this robot stamped after the last one returned (a later
  // solve, or a later iteration of the same solve), within timeout_s. False on timeout.
  // `lost` (optional): the coupling was lost on the way (fault injection); `values` untouched.
  bool WaitCoupling(double timeout_s, planning::IterateStamp* s, double* values, int count, bool* lost = nullptr) noexcept;

  // The coordinator's end: the robot whose iterates miss their iteration too often
  // (MissGuard over UdpLinkConfig::miss_limit), −1 if none; *share its share (0–1). The
  // coordinator's thread, between solves (docs/deployment.md, the degraded-link guard).
  int DegradedRobot(double* share) noexcept {
    return miss_guard_.Degraded(miss_share_.data(), robots_, config_.miss_limit, share);
  }

  // Every datagram this end read, per direction; sent per direction.
  const LinkCounts& counts(planning::LinkDirection d) const noexcept;
  // The channel name of a direction and robot (for lcm-spy, tests).
  std::string Channel(planning::LinkDirection d, int robot) const;

 private:
  struct Mailbox;
  static constexpr int kNameBytes = LcmUdpSocket::kChannelBytes;
  UdpLink(const UdpLinkConfig& config, UdpLinkRole role, int robot, int robots, int nodes);
  bool Listens(planning::LinkDirection d, int robot) const noexcept;
  std::int64_t Exchange(const planning::IterateStamp& s) noexcept;
  Mailbox& Mail(planning::LinkDirection d, int robot) noexcept;
  // Reads datagrams until (d, robot)'s mailbox holds an undelivered message stamped exactly
  // `s` (exact) or later than `s` (!exact), or until `until_ns` (monotonic). True if it does.
  bool Pump(std::int64_t until_ns, planning::LinkDirection d, int robot, const planning::IterateStamp& s,
            bool exact) noexcept;
  // Reads every datagram waiting on the socket into the mailboxes.
  void Drain() noexcept;
  void Take(const char* channel, const std::uint8_t* payload, int bytes) noexcept;

  UdpLinkConfig config_;
  UdpLinkRole role_;
  int robot_;
  int robots_;
  int nodes_;
  std::unique_ptr<LcmUdpSocket> socket_;
  bool (*give_up_)(void* context, int robot) = nullptr;
  void* give_up_context_ = nullptr;
  // The exchange (solve, iteration) under way and when it began: the first Send or Receive
  // of a new stamp. Receive's deadline counts from there, so the answers of one iteration
  // share one deadline.
  planning::IterateStamp exchange_{0, -2, 0};
  std::int64_t exchange_start_ns_ = 0;
  planning::IterateStamp last_coupling_{0, -2, 0};  // the robot end's last WaitCoupling
  std::uint32_t datagram_seq_ = 0;
  std::array<std::int64_t, 2 * kMaxRobots> seq_{};
  std::array<LinkCounts, 2> counts_{};
  std::array<double, kMaxRobots> miss_share_{};  // per robot, its iterates (MissGuard::Record)
  MissGuard miss_guard_;
  std::unique_ptr<Mailbox[]> mail_;  // per (direction, robot)
  std::unique_ptr<double[]> scratch_;  // a decoded message before its stamp is checked
  AdmmWire tx_wire_, rx_wire_;
  std::array<std::array<char, kNameBytes>, 2 * kMaxRobots> names_{};
  std::array<std::array<char, kNameBytes>, 2 * kMaxRobots> lost_names_{};  // the channels' _LOST twins
  std::uint64_t loss_state_ = 0;  // the loss draws' generator (splitmix64)
  bool DrawLoss() noexcept;
};

}  // namespace aclm::firmware

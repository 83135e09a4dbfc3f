#pragma once
// The robots' subproblems in the robots' own processes (docs/runtime.md, "The team in several
// processes"): the coordinator's side of the team bus (BusRemoteRobots: tells robot i each
// window, takes the receipts of its slices) and robot i's loop in its process
// (RunRemoteSubproblem: opens the windows it is told, answers every coupling that arrives over
// UDP, keeps the slice of each answer in its RobotSliceStore and publishes its receipt).
// RT entry points: no allocation, no lock (futex and socket waits with deadlines).

#include <atomic>
#include <cstdint>

#include "aclm/base/thread_setup.h"
#include "aclm/firmware/plan/remote_robots.h"
#include "aclm/firmware/plan/plan_source.h"
#include "aclm/firmware/plan/udp_link.h"
#include "aclm/firmware/runtime/robot_slice_store.h"
#include "aclm/firmware/runtime/team_bus.h"

namespace aclm::firmware {

class BusRemoteRobots final : public RemoteRobots {
 public:
  // Every robot of the team on `bus` is remote; a receipt not there within timeout_s is not,
  // nor is one of a robot the bus says is lost; a robot whose receipts have not come for
  // silence_after_s is silent.
  BusRemoteRobots(TeamBus* bus, int robots, double timeout_s, double silence_after_s = 0.1) noexcept
      : bus_(bus), robots_(robots), timeout_s_(timeout_s), silence_after_s_(silence_after_s) {}
  bool remote(int i) const noexcept override { return i >= 0 && i < robots_; }
  void OpenWindow(int i, const RobotWindow& w) noexcept override;
  bool TakeReceipt(int i, std::int64_t solve, int iteration, RobotSliceReceipt* out) noexcept override;
  int SilentRobot(std::int64_t now_ns, double* silent_s) const noexcept override;
  std::int64_t slices_missed() const noexcept { return slices_missed_; }
  // For UdpLink::SetGiveUp: robot i is lost (context: this).
  static bool Lost(void* self, int robot) noexcept {
    return static_cast<const BusRemoteRobots*>(self)->bus_->robot_lost[static_cast<std::size_t>(robot)].load(
        std::memory_order_acquire);
  }

 private:
  TeamBus* bus_;
  int robots_;
  double timeout_s_;
  double silence_after_s_;
  std::int64_t slices_missed_ = 0;
  std::int64_t window_ns_ = 0;  // the stamp of the window opened last
  std::array<std::int64_t, hal::kMaxRobots> heard_ns_{};  // the window stamp of robot i's last slice
};

struct RemoteSubproblemLoop {
  TeamBus* bus = nullptr;
  int robot = 0;
  RobotSide* side = nullptr;  // this process's plan source, robot `robot`'s side
  RobotSliceStore* slices = nullptr;  // robot `robot`'s own slices (its wbc thread reads them)
  UdpLink* link = nullptr;    // the robot end
  const std::atomic<bool>* stop = nullptr;   // the coordinator's solves are over (TeamBus::coordinator_done)
  const std::atomic<bool>* abort = nullptr;  // the start-up failed (this process's)
  // The run is over (TeamBus::stop) and nothing came for this long: the coordinator is gone.
  const std::atomic<bool>* run_over = nullptr;
  double idle_timeout_s = 30.0;
  std::uint32_t window_seen = 0;  // the window generation before the loops started
  // Counters (the loop's thread; read after the join).
  std::int64_t windows = 0, answers = 0, stale = 0, lost = 0;
  base::ThreadGrant grant{};
};

// Robot i's subproblem until *stop.
void RunRemoteSubproblem(RemoteSubproblemLoop* L) noexcept;

}  // namespace aclm::firmware

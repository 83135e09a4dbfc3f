#pragma once
// The robots' subproblems in the robots' own processes (docs/runtime.md, "The team in several
// processes"; docs/deployment.md). The coordinator's MPC (MpcPlanSource) solves the payload
// and the consensus; robot i's process solves robot i's subproblem, with the ADMM messages
// over the link (firmware/plan/udp_link.h) as between computers. What the two sides exchange
// besides those messages:
//   coordinator → robot i  RobotWindow: a window opens — the solve's index, its start, the
//                          mode, robot i's measured state on the reference's branch, the
//                          reference and the payload model the robots plan against, the
//                          payload's orientation at the first solve (the hand orientation is
//                          kept relative to it);
//   robot i → coordinator  RobotSliceReceipt: after each answer, that robot i has its plan
//                          slice of that (solve, iteration) — built from its own solution and
//                          the payload poses of the coupling it answered — whether every
//                          number of it is finite, and its CBF minimum. The slice itself
//                          stays in robot i's process (runtime/robot_slice_store.h): the
//                          coordinator's plan names which solve and iteration robot i follows.
// Both are plain data, handed over the team bus in lockstep (runtime/team_bus.h).

#include <cstdint>

#include <Eigen/Core>

#include "aclm/control/plan.h"
#include "aclm/planning/admm_link.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/robot_model.h"

namespace aclm::firmware {

struct RobotWindow {
  std::int64_t solve = 0;     // the ADMM stamps' solve index (1, 2, …)
  std::int64_t stamp_ns = 0;  // the observation's stamp
  double t = 0.0;             // window start, gait time
  std::int32_t mode = 0;      // planning::WindowMode
  planning::RobotOcpState x_now = planning::RobotOcpState::Zero();
  planning::WaypointReference reference;
  double payload_mass = 0.0;
  Eigen::Matrix3d payload_inertia_B = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R0_start = Eigen::Matrix3d::Identity();
};

struct RobotSliceReceipt {
  std::int64_t solve = 0;
  std::int32_t iteration = -2;
  bool finite = false;     // every number of the slice is finite (RobotPlanFinite)
  double cbf_min = 0.0;    // the smallest CBF argument of its collision spheres over the horizon (+inf: no obstacle)
};

// The coordinator's side: tells robot i a window opens, takes the receipt of its slice of an
// iteration (waits for it: the lockstep; false when it does not come or is not finite). RT
// entry points.
class RemoteRobots {
 public:
  virtual ~RemoteRobots() = default;
  virtual bool remote(int i) const noexcept = 0;
  virtual void OpenWindow(int i, const RobotWindow& w) noexcept = 0;
  virtual bool TakeReceipt(int i, std::int64_t solve, int iteration, RobotSliceReceipt* out) noexcept = 0;
  // The robot whose slices have not come for the longest, longer than the link's silence
  // limit, at run time now_ns (−1: none) and for how long (s): the team holds
  // (PlanSolveInfo::link_silent_robot, as for the simulated network).
  virtual int SilentRobot(std::int64_t now_ns, double* silent_s) const noexcept = 0;
};

// Robot i's side, in its process (MpcPlanSource::robot_side()): its window, its answers, its
// slice. RT entry points.
class RobotSide {
 public:
  virtual ~RobotSide() = default;
  virtual void OpenWindow(int i, const RobotWindow& w) noexcept = 0;
  virtual bool Answer(int i, const planning::IterateStamp& s, const double* coupling) noexcept = 0;
  virtual double* CouplingIn(int i) noexcept = 0;
  virtual const double* Iterate(int i) const noexcept = 0;
  virtual int coupling_values() const noexcept = 0;
  virtual int iterate_values() const noexcept = 0;
  virtual int message_nodes() const noexcept = 0;  // N of the messages
  // Robot i's slice from its solution and the coupling it answered last. False if not finite.
  virtual bool Slice(int i, control::RobotPlan* out) noexcept = 0;
  // The smallest CBF argument of robot i's collision spheres along a slice of its (the
  // planner's radii and α; +inf without obstacles).
  virtual double SliceCbfMinimum(int i, const control::RobotPlan& slice) const noexcept = 0;
};

}  // namespace aclm::firmware

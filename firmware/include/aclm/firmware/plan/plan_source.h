#pragma once
// What the `mpc` thread runs (docs/firmware.md "Plan source"): one small interface between
// the runtime and whatever fills the MPC → WBC plan, so that replacing the simple reference
// source (control/reference.h) by the distributed MPC is one line in MakePlanSource().
// Compute() is an RT entry point on the mpc thread: no allocation, no lock, no throw.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>

#include "aclm/base/thread_setup.h"
#include "aclm/control/plan.h"
#include "aclm/control/reference.h"
#include "aclm/hal/types.h"

namespace aclm::firmware {

// What the mpc thread saw of the team when a solve starts (from the WBC threads' estimates).
struct ObservedRobot {
  std::int64_t stamp_ns = 0;
  std::array<double, 3> p_WB{};    // trunk, world, m
  std::array<double, 3> ypr{};     // yaw (unwrapped), pitch, roll
  std::array<double, 3> v_WB{};
  std::array<double, 3> p_WCom{};   // combined CoM (the WBC's model at the estimated state)
  std::array<double, 3> v_WCom{};
  std::array<std::array<double, 3>, hal::kFeet> p_WFoot{};  // foot sphere centres, world
  std::array<double, 3> p_WHand{};
  std::array<double, 9> R_WHand{1, 0, 0, 0, 1, 0, 0, 0, 1};  // hand orientation, row-major
  // The payload's wrench ON the hand [f; τ] at the hand site, world, from the arm's joint
  // torques (control/estimation/hand_wrench.h); valid only while the robot carries and the
  // estimate is good (the payload identification's input).
  std::array<double, 6> hand_wrench{};
  bool wrench_valid = false;
};
struct PlanObservation {
  std::int64_t stamp_ns = 0;  // time of the state (the run's clock)
  double t = 0.0;             // the same on the gait clock, s
  int robots = 0;
  std::array<ObservedRobot, hal::kMaxRobots> robot{};
};

// The payload's planned CoM pose per plan node (x, y, z, yaw), for the log and telemetry.
struct PayloadPlan {
  int nodes = 0;
  // Planned payload CoM position and ZYX orientation per node: x y z [m], yaw pitch roll [rad].
  std::array<std::array<double, 6>, control::kPlanMaxNodes> pose{};
};

// Per-solve diagnostics; stage times are thread CPU ns, 0 where the source has no such stage.
struct PlanSolveInfo {
  std::int64_t payload_ns = 0;    // ADMM payload subproblem
  std::int64_t robots_ns = 0;     // ADMM robot subproblems (critical path: the slowest)
  std::int64_t consensus_ns = 0;  // dual update and residual
  int admm_iterations = 0, sqp_iterations = 0;
  double residual = 0.0;
  std::int32_t status = 0;
  // The smallest CBF barrier argument (planning/cbf.h) over the solved horizon's nodes and
  // the scene's obstacles, of any robot and of the payload; +inf without obstacles (or from
  // a plan source that has none). `aclm experiment obstacles` counts a solve as CBF-active
  // when one is below kCbfActiveArgument (mpc_loop.h).
  double cbf_min_robot = std::numeric_limits<double>::infinity();
  double cbf_min_payload = std::numeric_limits<double>::infinity();
  std::array<double, hal::kMaxRobots> cbf_min_each_robot{};  // per robot (cbf_min_robot is their minimum)
  // With [link] transport = "lcm" (plan/network_link.h): the solve's messages replaced by the
  // sender's previous one (couplings a robot missed, iterates the coordinator missed), the
  // modelled network time of its exchanges (added to the solve's latency under --clock sim),
  // and the robot silent for longer than [link] silence_after (−1: none) with its silence.
  int couplings_missed = 0, iterates_missed = 0;
  std::int64_t link_delay_ns = 0;
  int link_silent_robot = -1;
  double link_silent_s = 0.0;
  // The robot whose link is degraded (NetworkLink::DegradedRobot; −1: none) and its share of
  // missed messages.
  int link_degraded_robot = -1;
  double link_miss_share = 0.0;
  // Robots whose slice stays in their own process (bit i: robot i's subproblem runs there;
  // plan/remote_robots.h): `plan->robot[i]` is not written, robot i follows its own slice of
  // the ADMM stamp (slice_solve, slice_iteration), which it said is finite.
  std::uint32_t own_slices = 0;
  std::int64_t slice_solve = 0;
  std::int32_t slice_iteration = -1;
};

class NetworkLink;
class RobotSide;

enum class [[nodiscard]] PlanSourceStatus : std::int32_t {
  kOk = 0,
  kFailed = 1,  // nothing usable was written; the previous plan stays in force
};

class PlanSource {
 public:
  virtual ~PlanSource() = default;
  virtual const char* name() const noexcept = 0;
  // Fills `plan` (every robot) and `payload` from the observation.
  virtual PlanSourceStatus Compute(const PlanObservation& obs, control::Plan* plan,
                                   PayloadPlan* payload, PlanSolveInfo* info) noexcept = 0;
  // A validated goal (LCM ACLM_GOAL) from the next Compute on: the payload CoM position
  // (world) and yaw, at up to `max_speed` m/s (≤ 0: the scenario's speed), leaving from the
  // payload's current pose at gait time `t_now`. False when the source cannot follow goals.
  // RT-safe (called on the thread that calls Compute).
  virtual bool SetGoal(const std::array<double, 3>& position, double yaw, double max_speed, double t_now) noexcept {
    (void)position;
    (void)yaw;
    (void)max_speed;
    (void)t_now;
    return false;
  }
  // The payload's mass and inertia (about its CoM, payload frame) the source plans with from
  // the next Compute on (online identification). False when the source has no payload model.
  // RT-safe (the thread that calls Compute).
  virtual bool SetPayloadModel(double mass, const Eigen::Matrix3d& inertia_B) noexcept {
    (void)mass;
    (void)inertia_B;
    return false;
  }
  // The payload pose estimate the last Compute planned from (position of the payload frame,
  // world, and its orientation). False when the source makes none.
  virtual bool PayloadPose(Eigen::Vector3d* p_W0, Eigen::Matrix3d* R_W0) const noexcept {
    (void)p_W0;
    (void)R_W0;
    return false;
  }
  // What the OS granted the source's own worker threads (mpc-robot-<i>); 0 when it has none.
  virtual int WorkerGrants(base::ThreadGrant* out, int capacity) const noexcept {
    (void)out;
    (void)capacity;
    return 0;
  }
  // The network link the source's iterates travel over (null: none, in place).
  virtual const NetworkLink* link() const noexcept { return nullptr; }
  // A robot's side of the distributed MPC, for robot processes (remote_robots.h; null: none).
  virtual RobotSide* robot_side() noexcept { return nullptr; }
  // Planning horizon in nodes and node spacing (for meta data).
  virtual int nodes() const noexcept = 0;
  virtual double node_dt() const noexcept = 0;
};

// The simple reference source (control::SimpleReference): stand, trot in place, then walk
// from the start to the last waypoint at the scenario's speed; the payload's planned pose
// moves with the team's travelled distance.
struct ReferenceSourceSettings {
  control::SimpleReferenceSettings reference;
  std::array<double, 3> payload_start{};
  double payload_yaw = 0.0;
};
// Start-up: `robots` nominal poses measured before the run.
// Every number a plan hand-off would publish is finite: node times, each robot's states,
// inputs and hand targets over `plan.nodes`, the payload poses. The runtime publishes a plan
// only when this holds (a NaN found mid-plan leaves the last good plan aging, so the
// stale-plan hold triggers). RT-safe.
// (Robots whose bit is set in `skip` are not looked at: their slices are elsewhere.)
bool PlanFinite(const control::Plan& plan, const PayloadPlan& payload, std::uint32_t skip = 0) noexcept;
// Every number of one robot's slice over `nodes` nodes is finite.
bool RobotPlanFinite(const control::RobotPlan& r, int nodes) noexcept;

// Every observed number is finite. The runtime does not hand a non-finite observation to the
// plan source (it would poison the source's filters for every later solve). RT-safe.
bool ObservationFinite(const PlanObservation& obs) noexcept;

std::unique_ptr<PlanSource> MakeReferencePlanSource(const ReferenceSourceSettings& settings,
                                                    const control::RobotNominal* robots, int count);

}  // namespace aclm::firmware

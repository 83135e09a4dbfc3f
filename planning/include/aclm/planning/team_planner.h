#pragma once
// The team's MPC loop (paper secs. "Distributed Update" and "Warm-Start for Distributed MPC"):
// per MPC period, from the measured payload and robot states at gait time t, shift every
// primal and dual trajectory by the elapsed time, refill every node context for the window
// [t, t + N·dt), re-zero the inputs the new contact modes eliminate, solve — distributed ADMM
// (AdmmTeam) or the centralized baseline (CentralTeam) — and expose the plan.
//
// TeamPlanner is the type-erased interface the commands and the firmware hold; the team size
// R and horizon N are template parameters underneath (fixed-size workspaces), picked at
// start-up by MakeTeamPlanner. Solve() is an RT entry point: no allocation, lock or throw.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "aclm/base/thread_setup.h"
#include "aclm/planning/admm.h"
#include "aclm/planning/admm_link.h"
#include "aclm/planning/reference.h"

namespace aclm::planning {

enum class SolverKind : std::int32_t { kDistributed = 0, kCentralized = 1 };
constexpr const char* ToString(SolverKind s) { return s == SolverKind::kDistributed ? "distributed" : "centralized"; }

// Everything a planner is built from (start-up). The terrain must outlive the planner.
struct TeamSetup {
  TeamGeometry team{};
  const Terrain* terrain = nullptr;
  WaypointReference reference{};
  GaitParams gait{};
  ConstraintParams constraints{};
  RobotWeights robot_weights{};
  PayloadWeights payload_weights{};
  double dt = 0.01;  // node spacing
  int nodes = 100;   // N: 50 or 100 (compiled sizes)
  AdmmSettings admm{};
  SolverKind solver = SolverKind::kDistributed;
  std::array<int, kMaxRobots> cpus{-1, -1, -1, -1, -1, -1, -1, -1};  // mpc-robot-<i> pinning
  bool worker_fifo = false;  // SCHED_FIFO for mpc-robot-<i> (aclm run --rt)
  int worker_priority = 60;
  // The distributed solver's transport of the iterates (admm_link.h); null: in place. Must
  // outlive the planner.
  AdmmLink* link = nullptr;
};

// Team sizes and horizons compiled into the binary.
bool PlannerSizeSupported(SolverKind solver, int robots, int nodes);
std::string PlannerSizesText();  // for error messages ("distributed: R = 1, 2, 3, 4, 8; ...")

// What the MPC sees at the start of a solve.
struct TeamMeasurement {
  double t = 0.0;  // gait clock, s
  PayloadState payload = PayloadState::Zero();
  std::array<RobotOcpState, kMaxRobots> robot{};
};

struct TeamPlanStats {
  AdmmStatus status = AdmmStatus::kMaxIterations;
  int solves = 0;
  AdmmStats admm{};  // the last solve (iterations, residual, the solver's own times)
  // The whole MPC period's solve, the solver's times plus everything before it on the
  // caller's thread: the warm-start shift and the node contexts (reference, gait, footholds
  // and their regions) — the payload's alone for the distributed solver, whose robots open
  // their own windows on their workers (admm_robot.h; AdmmStats::window_ns, the slowest),
  // every one for the centralized solver — and the projection of the inputs.
  std::int64_t contexts_ns = 0;       // that preparation, thread CPU time (the caller's thread)
  std::int64_t wall_ns = 0;           // preparation + solve, monotonic clock
  // Preparation + the solver's critical path (for the distributed solver that includes the
  // slowest robot's window).
  std::int64_t critical_path_ns = 0;
};

// Riccati throughput of the last solve's last backward sweep (the fairness check of the
// centralized baseline: docs/distributed-mpc.md).
struct RiccatiReport {
  double flops = 0.0;
  std::int64_t ns = 0;
};

class TeamPlanner {
 public:
  using Wrench = Eigen::Matrix<double, 6, 1>;
  virtual ~TeamPlanner() = default;
  virtual SolverKind solver() const noexcept = 0;
  virtual int robots() const noexcept = 0;
  virtual int nodes() const noexcept = 0;
  virtual double dt() const noexcept = 0;

  // One MPC solve at m.t. The first call (or the first after Reset) starts from the
  // references with zero duals; later calls warm-start by shifting over m.t − t0().
  virtual AdmmStatus Solve(const TeamMeasurement& m) noexcept = 0;
  // A new reference (goal) from the next solve on; the warm start is kept.
  virtual void SetReference(const WaypointReference& ref) noexcept = 0;
  // The payload's mass and inertia (about its CoM, payload frame) from the next solve on: the
  // payload subproblem's dynamics, the references' gravity share and the robots' handle
  // references (online identification, docs/estimation.md). Call between solves (the mpc
  // thread). RT-safe; a non-positive mass or a non-finite inertia is ignored (false).
  virtual bool SetPayloadModel(double mass, const Mat3& inertia_B) noexcept = 0;
  virtual void Reset() noexcept = 0;

  virtual const TeamPlanStats& stats() const noexcept = 0;
  virtual double t0() const noexcept = 0;  // window start of the last solve
  virtual const PayloadState& PayloadX(int k) const noexcept = 0;
  virtual Wrench PayloadWrench(int i, int k) const noexcept = 0;  // ū_i, ON the payload
  virtual const RobotOcpState& RobotX(int i, int k) const noexcept = 0;
  virtual const RobotOcpInput& RobotU(int i, int k) const noexcept = 0;  // u_h ON the robot
  virtual ContactMode RobotMode(int i, int k) const noexcept = 0;
  virtual const RobotNodeContext& RobotContext(int i, int k) const noexcept = 0;
  virtual const PayloadState& PayloadReference(int k) const noexcept = 0;
  virtual RiccatiReport RobotRiccati() const noexcept = 0;  // robot 0 (distributed) or the stacked team
  // What the OS granted the mpc-robot-<i> workers (none for the centralized solver).
  virtual int WorkerGrants(base::ThreadGrant* out, int capacity) const noexcept = 0;

  // Robots in other processes (the distributed solver only; the centralized one returns
  // false / null). The coordinator's side, at set-up: robot i answers from its own process
  // over the link (AdmmTeam::remote). Robot i's process: its side of every solve — its window
  // opens (admm_robot.h: from x_now, with the reference last set), it answers a coupling —
  // and its messages: where a coupling is received into, the iterate it sends, the latest
  // coupling it applied (the payload's poses, k = 0…N, its first 6(N + 1) values). RT-safe.
  virtual bool SetRobotRemote(int i) noexcept {
    (void)i;
    return false;
  }
  virtual bool OpenRobotWindow(int i, double t, WindowMode mode, std::int64_t solve, const RobotOcpState& x_now) noexcept {
    (void)i, (void)t, (void)mode, (void)solve, (void)x_now;
    return false;
  }
  virtual bool AnswerRobot(int i, const IterateStamp& s, const double* coupling) noexcept {
    (void)i, (void)s, (void)coupling;
    return false;
  }
  virtual double* RobotCouplingIn(int i) noexcept {
    (void)i;
    return nullptr;
  }
  virtual const double* RobotIterate(int i) const noexcept {
    (void)i;
    return nullptr;
  }
  virtual const double* RobotCoupling(int i) const noexcept {
    (void)i;
    return nullptr;
  }
};

// Start-up (allocates the workspaces, starts the mpc-robot-<i> workers). Returns nullptr and
// sets *error when the size is not compiled or the setup is inconsistent.
std::unique_ptr<TeamPlanner> MakeTeamPlanner(const TeamSetup& setup, std::string* error);

}  // namespace aclm::planning

#pragma once
// TeamMpc<Solver>: the MPC loop of team_planner.h over either AdmmTeam<R, N> or
// CentralTeam<R, N> (both expose the same set-up members and solution accessors). Included
// only by the per-size instantiation files, so that each team size compiles in its own TU.

#include <algorithm>
#include <cmath>
#include <memory>
#include <type_traits>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/team_planner.h"

namespace aclm::planning {

template <class Solver>
class TeamMpc final : public TeamPlanner {
 public:
  static constexpr int R = Solver::kRobots;
  static constexpr int N = Solver::kNodes;
  // The distributed solver's robots open their own windows (admm_robot.h): they shift their
  // warm starts and refill their contexts on their workers, from the payload poses the
  // coordinator sends; the centralized baseline refills every context here.
  static constexpr bool kRobotsOpenWindows = requires(Solver& s) { s.OpenWindow(0.0, WindowMode::kShift); };

  TeamMpc(const TeamSetup& setup, SolverKind kind) : setup_(setup), kind_(kind), gait_(setup.gait) {
    if constexpr (std::is_constructible_v<Solver, const int*, bool, int>) {
      s_ = std::make_unique<Solver>(setup.cpus.data(), setup.worker_fifo, setup.worker_priority);
    } else {
      s_ = std::make_unique<Solver>();
    }
    Solver& s = *s_;
    s.team = setup.team;
    s.team.robots = R;
    s.payload_model.dt = setup.dt;
    s.payload_model.terrain = setup.terrain;
    s.payload_model.constraints = setup.constraints;
    s.payload_model.weights = setup.payload_weights;
    InitPayloadModel(s.team, &s.payload_model);
    for (int i = 0; i < R; ++i) {
      auto& r = s.robots[Uz(i)];
      r.model.gait = setup.gait;
      r.model.dt = setup.dt;
      r.model.terrain = setup.terrain;
      r.model.constraints = setup.constraints;
      r.model.weights = setup.robot_weights;
      InitRobotModel(s.team, i, &r.model);
      if constexpr (kRobotsOpenWindows) r.reference = setup.reference;
    }
    if constexpr (requires { s.settings.rho; }) {
      s.settings = setup.admm;
    } else {
      s.settings.sqp = setup.admm.sqp;
    }
    if constexpr (requires { s.PrepareModels(); }) s.PrepareModels();
    if constexpr (requires { s.link; }) s.link = setup.link;
  }

  SolverKind solver() const noexcept override { return kind_; }
  int robots() const noexcept override { return R; }
  int nodes() const noexcept override { return N; }
  double dt() const noexcept override { return setup_.dt; }

  AdmmStatus Solve(const TeamMeasurement& m) noexcept override {
    Solver& s = *s_;
    const double dt = setup_.dt;
    const std::int64_t wall0 = base::MonotonicNowNs();
    const std::int64_t cpu0 = base::ThreadCpuNowNs();
    if constexpr (kRobotsOpenWindows) {
      if (started_) s.ShiftCoordinator(m.t - t0_);
      FillPayloadContexts<R>(s.team, setup_.reference, *setup_.terrain, m.t, dt, N, s.payload_ctx.data());
      if (!started_) s.InitCoordinatorFromReference();
      for (int i = 0; i < R; ++i) s.robots[Uz(i)].x_now = m.robot[Uz(i)];
      s.OpenWindow(m.t, started_ ? WindowMode::kShift : WindowMode::kRestart);
    } else {
      if (started_) s.ShiftWarmStart(m.t - t0_);
      FillPayloadContexts<R>(s.team, setup_.reference, *setup_.terrain, m.t, dt, N, s.payload_ctx.data());
      // The robots' handle positions come from the payload's latest (shifted) trajectory, or
      // its reference in the first window.
      for (int k = 0; k <= N; ++k) px_[Uz(k)] = started_ ? s.PayloadX(k) : s.payload_ctx[Uz(k)].x_ref;
      for (int i = 0; i < R; ++i) {
        auto& r = s.robots[Uz(i)];
        FillRobotContexts(s.team, i, gait_, *setup_.terrain, setup_.reference, setup_.constraints.perceptive, m.t, dt,
                          N, px_.data(), r.ctx.data(), &m.robot[Uz(i)]);
        r.x_init = m.robot[Uz(i)];
      }
      if (started_) {
        s.ProjectInputs();
      } else {
        s.InitFromReference();
      }
    }
    s.payload_init = m.payload;
    started_ = true;
    t0_ = m.t;
    stats_.contexts_ns = base::ThreadCpuNowNs() - cpu0;
    stats_.status = s.Solve();
    if constexpr (std::is_same_v<std::decay_t<decltype(s.stats)>, AdmmStats>) {
      stats_.admm = s.stats;
    } else {  // the centralized baseline: one thread, exact copies
      stats_.admm = AdmmStats{};
      stats_.admm.iterations = s.stats.iterations;
      stats_.admm.wall_ns = s.stats.wall_ns;
      stats_.admm.critical_path_ns = s.stats.critical_path_ns;
      stats_.admm.subproblem_failures = s.stats.subproblem_failures;
    }
    stats_.wall_ns = base::MonotonicNowNs() - wall0;
    // The distributed robots' refills are in the solver's critical path (the slowest
    // window); the centralized solver's are all in contexts_ns.
    stats_.critical_path_ns = stats_.admm.critical_path_ns + stats_.contexts_ns;
    ++stats_.solves;
    return stats_.status;
  }

  void SetReference(const WaypointReference& ref) noexcept override {
    setup_.reference = ref;
    if constexpr (kRobotsOpenWindows) {
      for (auto& r : s_->robots) r.reference = ref;
    }
  }
  bool SetPayloadModel(double mass, const Mat3& inertia_B) noexcept override {
    if (!(mass > 0.0) || !std::isfinite(mass) || !inertia_B.allFinite()) return false;
    Solver& s = *s_;
    s.team.payload.mass = mass;
    s.team.payload.inertia_B = inertia_B;
    s.payload_model.payload.mass = mass;
    s.payload_model.payload.inertia_B = inertia_B;
    return true;
  }
  void Reset() noexcept override { started_ = false; }

  const TeamPlanStats& stats() const noexcept override { return stats_; }
  double t0() const noexcept override { return t0_; }
  const PayloadState& PayloadX(int k) const noexcept override { return s_->PayloadX(k); }
  Wrench PayloadWrench(int i, int k) const noexcept override {
    return s_->PayloadU(k).template segment<6>(6 * i);
  }
  const RobotOcpState& RobotX(int i, int k) const noexcept override { return s_->RobotX(i, k); }
  const RobotOcpInput& RobotU(int i, int k) const noexcept override { return s_->RobotU(i, k); }
  ContactMode RobotMode(int i, int k) const noexcept override { return s_->robots[Uz(i)].ctx[Uz(k)].mode; }
  const RobotNodeContext& RobotContext(int i, int k) const noexcept override {
    return s_->robots[Uz(i)].ctx[Uz(k)];
  }
  const PayloadState& PayloadReference(int k) const noexcept override { return s_->payload_ctx[Uz(k)].x_ref; }
  RiccatiReport RobotRiccati() const noexcept override {
    if constexpr (requires { s_->robots[0].sqp; }) {
      return {s_->robots[0].sqp.RiccatiFlops(), s_->robots[0].sqp.stats.riccati_ns};
    } else {
      return {s_->RiccatiFlops(), s_->RiccatiNs()};
    }
  }

  int WorkerGrants(base::ThreadGrant* out, int capacity) const noexcept override {
    if constexpr (requires { s_->pool(); }) {
      const int n = std::min(capacity, s_->pool().size());
      for (int i = 0; i < n; ++i) out[i] = s_->pool().grant(i);
      return n;
    } else {
      (void)out;
      (void)capacity;
      return 0;
    }
  }

  bool SetRobotRemote(int i) noexcept override {
    if constexpr (kRobotsOpenWindows) {
      if (i < 0 || i >= R) return false;
      s_->remote[Uz(i)] = true;
      return true;
    } else {
      (void)i;
      return false;
    }
  }
  bool OpenRobotWindow(int i, double t, WindowMode mode, std::int64_t solve, const RobotOcpState& x_now) noexcept override {
    auto* r = Robot(i);
    if (r == nullptr) return false;
    r->x_now = x_now;
    r->OpenWindowTimed(t, mode, solve);
    return true;
  }
  bool AnswerRobot(int i, const IterateStamp& st, const double* coupling) noexcept override {
    if constexpr (kRobotsOpenWindows) {
      auto* r = Robot(i);
      return r != nullptr && r->Answer(st, coupling, s_->settings);
    } else {
      (void)i, (void)st, (void)coupling;
      return false;
    }
  }
  double* RobotCouplingIn(int i) noexcept override {
    auto* r = Robot(i);
    return r != nullptr ? r->coupling_in.data() : nullptr;
  }
  const double* RobotIterate(int i) const noexcept override {
    const auto* r = Robot(i);
    return r != nullptr ? r->iterate_tx.data() : nullptr;
  }
  const double* RobotCoupling(int i) const noexcept override {
    const auto* r = Robot(i);
    return r != nullptr ? r->coupling_rx.data() : nullptr;
  }

  Solver& solver_impl() { return *s_; }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  // Robot i's side of the distributed solver (null: the centralized one, or no such robot).
  auto* Robot(int i) noexcept {
    if constexpr (kRobotsOpenWindows) {
      return i >= 0 && i < R ? &s_->robots[Uz(i)] : nullptr;
    } else {
      (void)i;
      return static_cast<AdmmRobot<N>*>(nullptr);
    }
  }
  const auto* Robot(int i) const noexcept { return const_cast<TeamMpc*>(this)->Robot(i); }
  TeamSetup setup_;
  SolverKind kind_;
  GaitSchedule gait_;
  std::unique_ptr<Solver> s_;
  std::array<PayloadState, N + 1> px_{};
  bool started_ = false;
  double t0_ = 0.0;
  TeamPlanStats stats_{};
};

template <int R, int N>
std::unique_ptr<TeamPlanner> MakeDistributedPlanner(const TeamSetup& setup);
template <int R, int N>
std::unique_ptr<TeamPlanner> MakeCentralizedPlanner(const TeamSetup& setup);

}  // namespace aclm::planning

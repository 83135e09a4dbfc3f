#pragma once
// Consensus ADMM over the team (paper eqs. updates, DESIGN.md "Core math"): per iteration
// m, the payload subproblem with the robots' previous iterate, then every robot subproblem
// in parallel on the worker pool with the new payload iterate, then the scaled dual update
// w_i ← w_i + A_i u_i + B_i u0 = w_i + [f_ih + f̄_ih; τ_ih + τ̄_ih]. Residual (after the dual
// update) with s[k] the stacked consensus violations, in two metrics: the paper's
// dt·Σ_k ‖s[k]‖₂ and the authors' released code's √(dt·Σ_k ‖s[k]‖₂²); both are computed every
// iteration, AdmmSettings::stopping_metric picks the one compared with ε (default: the
// paper's; or the other, or both). Stop below ε or at the cap. Inter-system terms use the
// other side's latest iterate as constants.
// One AdmmTeam is created at start-up on the heap (it holds every workspace); Solve is
// allocation-free.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/admm_link.h"
#include "aclm/planning/admm_robot.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/sqp.h"
#include "aclm/planning/worker_pool.h"

namespace aclm::planning {

// ResidualMetric and AdmmSettings: params.h (plain structs, read by the firmware's config).

enum class [[nodiscard]] AdmmStatus : std::int32_t {
  kConverged = 0,      // residual < ε
  kMaxIterations = 1,  // cap reached (the normal MPC outcome at 2 × 1)
  kSubproblemFailed = 2,
};

struct AdmmStats {
  int iterations = 0;
  double residual = 0.0;                   // the stopping metric's value (settings.stopping_metric)
  double residual_paper = 0.0;             // dt·Σ_k ‖s[k]‖₂
  double residual_root_sum_squares = 0.0;  // √(dt·Σ_k ‖s[k]‖₂²)
  int residual_peak_node = 0;              // k of the largest ‖s[k]‖₂ (where consensus is worst)
  double residual_peak = 0.0;              // that ‖s[k]‖₂ [N, N·m]
  std::int64_t wall_ns = 0;           // coordinator, whole solve
  // Thread CPU time: the slowest robot's window (opening it: shift, contexts, projection)
  // plus Σ_m (payload + slowest robot + consensus).
  std::int64_t critical_path_ns = 0;
  std::int64_t window_ns = 0;         // the slowest robot's window
  std::int64_t payload_ns = 0;        // Σ_m payload subproblem (thread CPU time)
  std::int64_t robots_ns = 0;         // Σ_m slowest robot subproblem (thread CPU time)
  std::int64_t consensus_ns = 0;      // Σ_m dual update and residual (thread CPU time)
  int subproblem_failures = 0;
  // With a link (admm_link.h), the messages of this solve that did not arrive in time and
  // were replaced by the sender's previous one: couplings a robot missed, robot iterates
  // (warm start included) the coordinator missed. Always 0 without a link.
  int couplings_missed = 0;
  int iterates_missed = 0;
};

template <int R, int N>
class AdmmTeam {
 public:
  using Payload = PayloadProblem<R>;
  using Wrench = Eigen::Matrix<double, 6, 1>;

  // The coordinator's side of robot i: its duals, the coupling it sends, its copy of the
  // robot's latest iterate as received (what consensus and the payload read).
  struct RobotPeer {
    std::array<Wrench, N> w;  // scaled duals
    std::array<double, kCouplingValues<N>> coupling_tx{};
    std::array<double, kIterateValues<N>> iterate_rx{};
    bool has_iterate = false;  // one of the robot's iterates has been received
  };

  TeamGeometry team;
  PayloadOcpModel payload_model;
  std::array<PayloadNodeContext<R>, N + 1> payload_ctx;
  PayloadState payload_init;
  SqpSolver<Payload, N> payload_sqp;
  std::array<AdmmRobot<N>, R> robots;  // the robots' sides (admm_robot.h)
  std::array<RobotPeer, R> peers;       // the coordinator's view of each
  AdmmSettings settings;
  AdmmStats stats;
  // The transport of the iterates (admm_link.h); null: copied in place (one process).
  AdmmLink* link = nullptr;
  // Robots that answer from another process over the link (their AdmmRobot here stays
  // unused: their plans are in their own processes; needs a link).
  std::array<bool, R> remote{};

  static constexpr int kRobots = R;
  static constexpr int kNodes = N;

  // Start-up: creates R named workers "mpc-robot-<i>".
  explicit AdmmTeam(const int* cpus = nullptr, bool fifo = false, int priority = 0)
      : pool_(R, "mpc-robot-", cpus, fifo, priority) {
    for (int i = 0; i < R; ++i) {
      robots[Uz(i)].team = &team;
      robots[Uz(i)].index = i;
    }
  }
  AdmmTeam(const AdmmTeam&) = delete;
  AdmmTeam& operator=(const AdmmTeam&) = delete;
  const WorkerPool& pool() const { return pool_; }

  // The solution, the same accessors as CentralTeam (the MPC loop and the commands use
  // either through these): payload state and its wrench copies ū (ON the payload), robot
  // state and full input (u_h = the wrench ON the robot).
  const PayloadState& PayloadX(int k) const { return payload_sqp.x[Uz(k)]; }
  const PayloadInput<R>& PayloadU(int k) const { return payload_sqp.u[Uz(k)]; }
  const RobotOcpState& RobotX(int i, int k) const { return robots[Uz(i)].sqp.x[Uz(k)]; }
  const RobotOcpInput& RobotU(int i, int k) const { return robots[Uz(i)].sqp.u[Uz(k)]; }

  // First window, every side: zero duals, references as primal guess (contexts must be
  // filled). The coordinator's share alone: InitCoordinatorFromReference.
  void InitFromReference() {
    InitCoordinatorFromReference();
    for (AdmmRobot<N>& r : robots) r.InitFromReference();
  }
  void InitCoordinatorFromReference() {
    for (int k = 0; k <= N; ++k) payload_sqp.x[Uz(k)] = payload_ctx[Uz(k)].x_ref;
    for (int k = 0; k < N; ++k) payload_sqp.u[Uz(k)] = payload_ctx[Uz(k)].u_ref;
    for (RobotPeer& p : peers) {
      for (Wrench& w : p.w) w.setZero();
    }
  }

  // Across MPC periods with fixed contexts (tests): shift every side's primal and dual
  // trajectories by the elapsed time, then refill the contexts and call ProjectInputs() so
  // that inputs the new modes eliminate are re-zeroed (DESIGN.md "Conventions"). The MPC loop
  // shifts the coordinator's side (ShiftCoordinator) and lets the robots open their windows
  // (OpenWindow).
  void ShiftWarmStart(double elapsed_s) {
    ShiftCoordinator(elapsed_s);
    for (AdmmRobot<N>& r : robots) r.ShiftWarmStart(ShiftNodes(elapsed_s, payload_model.dt));
  }
  void ProjectInputs() {
    for (AdmmRobot<N>& r : robots) r.ProjectInputs();
  }
  // The coordinator's side: the payload's iterate, the duals and its copies of the robots'
  // iterates (a robot that misses the next window is then read at the right times).
  void ShiftCoordinator(double elapsed_s) {
    const double s = ShiftNodes(elapsed_s, payload_model.dt);
    ShiftTrajectory(&payload_sqp.x, s);
    ShiftTrajectory(&payload_sqp.u, s);
    for (RobotPeer& p : peers) {
      ShiftTrajectory(&p.w, s, std::clamp(settings.dual_tail_hold, 0, N));
      ShiftRows6(p.iterate_rx.data(), N + 1, s);
      ShiftRows6(p.iterate_rx.data() + kIterateWrenchOffset<N>, N, s);
    }
  }
  // The next Solve's window starts at gait time t: the robots open it — shift, refill their
  // own contexts (admm_robot.h) — before they send their warm starts. Without it a Solve
  // works on the contexts as they are (WindowMode::kFixed). The couplings carry t and the
  // mode, so that a robot that is behind can open the window they belong to.
  void OpenWindow(double t, WindowMode mode) {
    window_t_ = t;
    window_mode_ = mode;
  }

  // Coordinator: robot i's coupling from the payload's latest iterate and the duals, and
  // the window the solve works in.
  void PackCoupling(int i) {
    RobotPeer& p = peers[Uz(i)];
    double* v = p.coupling_tx.data();
    for (int k = 0; k <= N; ++k) {
      const PayloadState& x0 = payload_sqp.x[Uz(k)];
      Eigen::Map<Vec3>(v + 6 * k) = x0.template segment<3>(0);
      Eigen::Map<Vec3>(v + 6 * k + 3) = x0.template segment<3>(6);
    }
    double* target = v + kCouplingTargetOffset<N>;
    for (int k = 0; k < N; ++k) {
      Eigen::Map<Wrench>(target + 6 * k) = -(payload_sqp.u[Uz(k)].template segment<6>(6 * i) + p.w[Uz(k)]);
    }
    v[kCouplingWindowOffset<N>] = window_t_;
    v[kCouplingWindowOffset<N> + 1] = static_cast<double>(static_cast<std::int32_t>(window_mode_));
  }

  // Both directions in place, as one process without a link does (tests): robot i's contexts
  // from the payload's latest iterate, the coordinator's copy of every robot's iterate.
  void CouplingInPlace(int i) {
    PackCoupling(i);
    robots[Uz(i)].coupling_rx = peers[Uz(i)].coupling_tx;
    robots[Uz(i)].ApplyCoupling(settings.rho);
  }
  void IteratesInPlace() {
    for (int i = 0; i < R; ++i) {
      robots[Uz(i)].PackIterate();
      peers[Uz(i)].iterate_rx = robots[Uz(i)].iterate_tx;
      peers[Uz(i)].has_iterate = true;
    }
  }

  // Coupling data of the payload's contexts from the robots' latest iterates (as received)
  // and the duals.
  void UpdatePayloadCoupling() {
    for (int k = 0; k <= N; ++k) {
      PayloadNodeContext<R>& c = payload_ctx[Uz(k)];
      for (int i = 0; i < R; ++i) {
        const RobotPeer& r = peers[Uz(i)];
        const double* v = r.iterate_rx.data();
        c.robot_r[Uz(i)] = Eigen::Map<const Vec3>(v + 6 * k);
        c.robot_R[Uz(i)] = RotationFromZyx(Eigen::Map<const Vec3>(v + 6 * k + 3));
        if (k < N) {
          c.al_target.template segment<6>(6 * i) =
              -(Eigen::Map<const Wrench>(v + kIterateWrenchOffset<N> + 6 * k) + r.w[Uz(k)]);
        }
      }
      c.al_active = k < N;
    }
    payload_model.rho = settings.rho;
  }

  // Scaled dual update and both residual metrics (after the update, DESIGN.md
  // "Conventions"); returns the stopping metric's value.
  double UpdateDuals() {
    double res = 0.0, res_sq = 0.0, peak_sq = -1.0;
    for (int k = 0; k < N; ++k) {
      double s2 = 0.0;
      for (int i = 0; i < R; ++i) {
        RobotPeer& r = peers[Uz(i)];
        const Wrench s = Eigen::Map<const Wrench>(r.iterate_rx.data() + kIterateWrenchOffset<N> + 6 * k) +
                         payload_sqp.u[Uz(k)].template segment<6>(6 * i);
        r.w[Uz(k)] += s;
        s2 += s.squaredNorm();
      }
      res += std::sqrt(s2);
      res_sq += s2;
      if (s2 > peak_sq) {
        peak_sq = s2;
        stats.residual_peak_node = k;
      }
    }
    stats.residual_peak = std::sqrt(std::max(peak_sq, 0.0));
    stats.residual_paper = payload_model.dt * res;
    stats.residual_root_sum_squares = std::sqrt(payload_model.dt * res_sq);
    switch (settings.stopping_metric) {
      case ResidualMetric::kPaper: return stats.residual_paper;
      case ResidualMetric::kRootSumSquares: return stats.residual_root_sum_squares;
      case ResidualMetric::kBoth: break;
    }
    return std::max(stats.residual_paper, stats.residual_root_sum_squares);
  }

  AdmmStatus Solve() {
    const std::int64_t t0 = base::MonotonicNowNs();
    stats.iterations = 0;
    stats.critical_path_ns = 0;
    stats.window_ns = 0;
    stats.payload_ns = 0;
    stats.robots_ns = 0;
    stats.consensus_ns = 0;
    stats.couplings_missed = 0;
    stats.iterates_missed = 0;
    ++solve_index_;
    // Iteration −1: every robot opens its window (on its own clock: no message) and sends its
    // warm start.
    iteration_ = -1;
    pool_.Run(&AdmmTeam::RobotJob, this, R);
    stats.window_ns = CollectAnswers(-1);
    stats.critical_path_ns = stats.window_ns;
    AdmmStatus status = AdmmStatus::kMaxIterations;
    for (int m = 0; m < settings.max_iterations; ++m) {
      // (a) payload with the robots' previous iterate — only once every robot has been heard
      // (before that the coordinator's copy of a robot is no iterate at all; the payload keeps
      // its warm start, the couplings still go out so that the robots can answer).
      const std::int64_t c0 = base::ThreadCpuNowNs();
      SqpStatus ps = SqpStatus::kMaxIterations;
      if (AllRobotsHeard()) {
        UpdatePayloadCoupling();
        const Payload pp(&payload_model, payload_ctx.data(), N, &payload_init);
        ps = payload_sqp.Solve(pp, settings.sqp);
      }
      const std::int64_t payload_ns = base::ThreadCpuNowNs() - c0;
      // (b) robots in parallel with the new payload iterate.
      iteration_ = m;
      for (int i = 0; i < R; ++i) {
        PackCoupling(i);
        if (link != nullptr) link->Send(LinkDirection::kToRobot, Stamp(i, m), peers[Uz(i)].coupling_tx.data(), kCouplingValues<N>);
      }
      pool_.Run(&AdmmTeam::RobotJob, this, R);
      const std::int64_t slowest = CollectAnswers(m);
      bool ok = SqpUsable(ps) || ps == SqpStatus::kLineSearchFailed;
      for (int i = 0; i < R; ++i) {
        const auto rs = static_cast<SqpStatus>(static_cast<std::int32_t>(peers[Uz(i)].iterate_rx[Uz(kIterateStatusOffset<N>)]));
        if (!(SqpUsable(rs) || rs == SqpStatus::kLineSearchFailed)) ok = false;
      }
      // (c) dual update, residual.
      const std::int64_t d0 = base::ThreadCpuNowNs();
      stats.residual = UpdateDuals();
      const std::int64_t consensus_ns = base::ThreadCpuNowNs() - d0;
      stats.payload_ns += payload_ns;
      stats.robots_ns += slowest;
      stats.consensus_ns += consensus_ns;
      stats.critical_path_ns += payload_ns + slowest + consensus_ns;
      ++stats.iterations;
      if (!ok) {
        ++stats.subproblem_failures;
        status = AdmmStatus::kSubproblemFailed;
        break;
      }
      if (stats.residual < settings.tolerance) {
        status = AdmmStatus::kConverged;
        break;
      }
    }
    // A solve that never heard some robot has no consensus to offer: not usable.
    if (status != AdmmStatus::kSubproblemFailed && !AllRobotsHeard()) {
      ++stats.subproblem_failures;
      status = AdmmStatus::kSubproblemFailed;
    }
    window_mode_ = WindowMode::kFixed;  // the next solve works in this window unless opened
    stats.wall_ns = base::MonotonicNowNs() - t0;
    return status;
  }
  bool AllRobotsHeard() const {
    for (const RobotPeer& p : peers) {
      if (!p.has_iterate) return false;
    }
    return true;
  }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  IterateStamp Stamp(int i, int m) const { return IterateStamp{solve_index_, m, i}; }
  // After the robots' jobs of iteration m: every robot's iterate to the coordinator's copy
  // (in place, or over the link: a miss keeps the previous copy and is counted), the robots'
  // missed couplings counted. Returns the slowest robot's thread CPU time.
  std::int64_t CollectAnswers(int m) {
    std::int64_t slowest = 0;
    for (int i = 0; i < R; ++i) {
      AdmmRobot<N>& r = robots[Uz(i)];
      RobotPeer& p = peers[Uz(i)];
      if (link == nullptr) {
        p.iterate_rx = r.iterate_tx;
        p.has_iterate = true;
      } else if (link->Receive(LinkDirection::kToCoordinator, Stamp(i, m), p.iterate_rx.data(), kIterateValues<N>)) {
        p.has_iterate = true;
      } else {
        ++stats.iterates_missed;
      }
      if (remote[Uz(i)]) continue;  // its misses and times are its own process's
      if (r.missed_coupling) ++stats.couplings_missed;
      slowest = std::max(slowest, r.cpu_ns);
    }
    return slowest;
  }
  // Robot i's side of an iteration (its worker): open the window (iteration −1), or receive
  // the coupling and answer it; send the iterate.
  static void RobotJob(void* self, int i) {
    auto* t = static_cast<AdmmTeam*>(self);
    if (t->remote[Uz(i)]) return;  // it answers from its own process
    AdmmRobot<N>& r = t->robots[Uz(i)];
    const IterateStamp s = t->Stamp(i, t->iteration_);
    if (s.iteration < 0) {
      r.OpenWindowTimed(t->window_t_, t->window_mode_, s.solve);
    } else {
      const double* coupling = t->peers[Uz(i)].coupling_tx.data();  // in place
      if (t->link != nullptr) {
        coupling = t->link->Receive(LinkDirection::kToRobot, s, r.coupling_in.data(), kCouplingValues<N>)
                       ? r.coupling_in.data()
                       : nullptr;
      }
      if (!r.Answer(s, coupling, t->settings)) return;  // a stale coupling (cannot happen in one process)
    }
    if (t->link != nullptr) t->link->Send(LinkDirection::kToCoordinator, s, r.iterate_tx.data(), kIterateValues<N>);
  }
  std::int64_t solve_index_ = 0;
  int iteration_ = 0;
  double window_t_ = 0.0;
  WindowMode window_mode_ = WindowMode::kFixed;
  WorkerPool pool_;
};

// Geometry, models and contexts of the default flat team (the cargo box for R = 2, handles
// and robots on a circle otherwise), for either team workspace (AdmmTeam, CentralTeam).
// Set-up code.
template <class Team>
void FillFlatTeamSetup(Team* t, const Terrain* terrain, const WaypointReference& ref, const GaitParams& gp, double dt) {
  constexpr int R = Team::kRobots;
  constexpr int N = Team::kNodes;
  constexpr double kPi = 3.14159265358979323846;
  t->team.robots = R;
  if (R != 2) {
    for (int i = 0; i < R; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      const double a = 2.0 * kPi * i / R;
      t->team.payload.handle_B[ui] = Vec3(0.6 * std::cos(a), 0.6 * std::sin(a), 0.35);
      t->team.payload.handle_yaw[ui] = a;
      t->team.formation.robot_offset_P[ui] = Vec3(1.5 * std::cos(a), 1.5 * std::sin(a), 0);
      t->team.formation.robot_yaw_P[ui] = a + kPi;
    }
  }
  t->payload_model.dt = dt;
  t->payload_model.terrain = terrain;
  InitPayloadModel(t->team, &t->payload_model);
  FillPayloadContexts<R>(t->team, ref, *terrain, 0.0, dt, N, t->payload_ctx.data());
  t->payload_init = t->payload_ctx[0].x_ref;
  std::array<PayloadState, N + 1> px;
  for (int k = 0; k <= N; ++k) px[static_cast<std::size_t>(k)] = t->payload_ctx[static_cast<std::size_t>(k)].x_ref;
  GaitSchedule gait(gp);
  for (int i = 0; i < R; ++i) {
    auto& r = t->robots[static_cast<std::size_t>(i)];
    r.model.gait = gp;
    r.model.dt = dt;
    r.model.terrain = terrain;
    InitRobotModel(t->team, i, &r.model);
    if constexpr (requires { r.reference; }) r.reference = ref;
    FillRobotContexts(t->team, i, gait, *terrain, ref, false, 0.0, dt, N, px.data(), r.ctx.data());
    r.x_init = r.ctx[0].x_ref;
  }
}

// The default team (cargo box, 2 robots) on a terrain, walking from the origin to `goal`:
// models, contexts and references filled, primal from the references, duals zero.
template <int R, int N>
std::unique_ptr<AdmmTeam<R, N>> MakeFlatTeam(const Terrain* terrain, const WaypointReference& ref, const GaitParams& gp,
                                             double dt) {
  auto t = std::make_unique<AdmmTeam<R, N>>();
  FillFlatTeamSetup(t.get(), terrain, ref, gp, dt);
  t->InitFromReference();
  return t;
}

}  // namespace aclm::planning

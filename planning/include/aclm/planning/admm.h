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
  std::int64_t critical_path_ns = 0;  // Σ_m (payload + slowest robot + consensus), thread CPU time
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

// Time-shift warm start of one trajectory (paper sec. "Warm-Start for Distributed MPC"):
// a[k] ← a(t_k + shift·dt), linearly interpolated when shift is not an integer (exact copy
// when it is); beyond the end the last element repeats. Allocation-free (in place, forward).
template <class T, std::size_t M>
void ShiftTrajectory(std::array<T, M>* a, double shift_nodes) {
  if (shift_nodes <= 0.0) return;
  const int last = static_cast<int>(M) - 1;
  const int s = static_cast<int>(std::floor(shift_nodes));
  const double frac = shift_nodes - s;
  for (int k = 0; k <= last; ++k) {
    const int i0 = std::min(k + s, last);
    const int i1 = std::min(k + s + 1, last);
    if (frac == 0.0 || i0 == i1) {
      (*a)[static_cast<std::size_t>(k)] = (*a)[static_cast<std::size_t>(i0)];
    } else {
      (*a)[static_cast<std::size_t>(k)] =
          (1.0 - frac) * (*a)[static_cast<std::size_t>(i0)] + frac * (*a)[static_cast<std::size_t>(i1)];
    }
  }
}

template <int R, int N>
class AdmmTeam {
 public:
  using Payload = PayloadProblem<R>;
  using Wrench = Eigen::Matrix<double, 6, 1>;

  struct RobotSlot {
    RobotOcpModel model;
    std::array<RobotNodeContext, N + 1> ctx;
    RobotOcpState x_init;
    SqpSolver<RobotProblem, N> sqp;
    std::array<Wrench, N> w;  // scaled duals (the coordinator's)
    SqpStatus status = SqpStatus::kMaxIterations;
    std::int64_t cpu_ns = 0;
    // The messages (admm_link.h). The robot's side: the coupling it sends from and the one it
    // received (has_coupling: one ever arrived); the coordinator's side: the coupling it
    // sends, and its copy of the robot's latest iterate (what consensus and the payload read).
    std::array<double, kCouplingValues<N>> coupling_tx{}, coupling_rx{};
    std::array<double, kIterateValues<N>> iterate_tx{}, iterate_rx{};
    bool has_coupling = false;
    bool missed_coupling = false;  // this iteration's coupling did not arrive (robot's worker)
    bool has_iterate = false;      // the coordinator has received one of the robot's iterates
  };

  TeamGeometry team;
  PayloadOcpModel payload_model;
  std::array<PayloadNodeContext<R>, N + 1> payload_ctx;
  PayloadState payload_init;
  SqpSolver<Payload, N> payload_sqp;
  std::array<RobotSlot, R> robots;
  AdmmSettings settings;
  AdmmStats stats;
  // The transport of the iterates (admm_link.h); null: copied in place (one process).
  AdmmLink* link = nullptr;

  static constexpr int kRobots = R;
  static constexpr int kNodes = N;

  // Start-up: creates R named workers "mpc-robot-<i>".
  explicit AdmmTeam(const int* cpus = nullptr, bool fifo = false, int priority = 0)
      : pool_(R, "mpc-robot-", cpus, fifo, priority) {}
  const WorkerPool& pool() const { return pool_; }

  // The solution, the same accessors as CentralTeam (the MPC loop and the commands use
  // either through these): payload state and its wrench copies ū (ON the payload), robot
  // state and full input (u_h = the wrench ON the robot).
  const PayloadState& PayloadX(int k) const { return payload_sqp.x[Uz(k)]; }
  const PayloadInput<R>& PayloadU(int k) const { return payload_sqp.u[Uz(k)]; }
  const RobotOcpState& RobotX(int i, int k) const { return robots[Uz(i)].sqp.x[Uz(k)]; }
  const RobotOcpInput& RobotU(int i, int k) const { return robots[Uz(i)].sqp.u[Uz(k)]; }

  // First window: zero duals, references as primal guess (contexts must be filled).
  void InitFromReference() {
    for (int k = 0; k <= N; ++k) payload_sqp.x[Uz(k)] = payload_ctx[Uz(k)].x_ref;
    for (int k = 0; k < N; ++k) payload_sqp.u[Uz(k)] = payload_ctx[Uz(k)].u_ref;
    for (int i = 0; i < R; ++i) {
      RobotSlot& r = robots[Uz(i)];
      const RobotProblem prob(&r.model, r.ctx.data(), N, &r.x_init);
      for (int k = 0; k <= N; ++k) r.sqp.x[Uz(k)] = r.ctx[Uz(k)].x_ref;
      for (int k = 0; k < N; ++k) {
        r.sqp.u[Uz(k)] = r.ctx[Uz(k)].u_ref;
        prob.Project(k, r.sqp.x[Uz(k)], &r.sqp.u[Uz(k)]);
        r.w[Uz(k)].setZero();
      }
    }
  }

  // Across MPC periods: shift every primal and dual trajectory by the elapsed time. Call
  // before refilling the contexts for the new window, then ProjectInputs() so that inputs the
  // new modes eliminate are re-zeroed (DESIGN.md "Conventions").
  void ShiftWarmStart(double elapsed_s) {
    double s = elapsed_s / payload_model.dt;
    // A period that is a multiple of dt (up to rounding) shifts exactly, without blending.
    if (std::abs(s - std::round(s)) < 1e-9) s = std::round(s);
    ShiftTrajectory(&payload_sqp.x, s);
    ShiftTrajectory(&payload_sqp.u, s);
    for (int i = 0; i < R; ++i) {
      RobotSlot& r = robots[Uz(i)];
      ShiftTrajectory(&r.sqp.x, s);
      ShiftTrajectory(&r.sqp.u, s);
      ShiftTrajectory(&r.w, s);
    }
  }
  void ProjectInputs() {
    for (int i = 0; i < R; ++i) {
      RobotSlot& r = robots[Uz(i)];
      const RobotProblem prob(&r.model, r.ctx.data(), N, &r.x_init);
      for (int k = 0; k < N; ++k) prob.Project(k, r.sqp.x[Uz(k)], &r.sqp.u[Uz(k)]);
    }
  }

  // Coordinator: robot i's coupling from the payload's latest iterate and the duals.
  void PackCoupling(int i) {
    RobotSlot& r = robots[Uz(i)];
    double* v = r.coupling_tx.data();
    for (int k = 0; k <= N; ++k) {
      const PayloadState& x0 = payload_sqp.x[Uz(k)];
      Eigen::Map<Vec3>(v + 6 * k) = x0.template segment<3>(0);
      Eigen::Map<Vec3>(v + 6 * k + 3) = x0.template segment<3>(6);
    }
    double* target = v + kCouplingTargetOffset<N>;
    for (int k = 0; k < N; ++k) {
      Eigen::Map<Wrench>(target + 6 * k) = -(payload_sqp.u[Uz(k)].template segment<6>(6 * i) + r.w[Uz(k)]);
    }
  }

  // Robot i: its contexts' coupling data from the coupling it received.
  void ApplyCoupling(int i) {
    RobotSlot& r = robots[Uz(i)];
    const double* v = r.coupling_rx.data();
    const double* target = v + kCouplingTargetOffset<N>;
    PayloadState x0 = PayloadState::Zero();  // the pose is all the handle geometry reads
    for (int k = 0; k <= N; ++k) {
      x0.template segment<3>(0) = Eigen::Map<const Vec3>(v + 6 * k);
      x0.template segment<3>(6) = Eigen::Map<const Vec3>(v + 6 * k + 3);
      RobotNodeContext& c = r.ctx[Uz(k)];
      c.p_handle = HandlePosition(team.payload, x0, i);
      c.R_handle = HandleFrame(team.payload, x0, i);
      c.r0 = x0.template segment<3>(0);
      c.R0 = RotationFromZyx(x0.template segment<3>(6));
      c.al_active = k < N;
      if (k < N) c.al_target = Eigen::Map<const Wrench>(target + 6 * k);
    }
    r.model.rho = settings.rho;
  }

  // Robot i: its iterate as the coordinator needs it.
  void PackIterate(int i) {
    RobotSlot& r = robots[Uz(i)];
    double* v = r.iterate_tx.data();
    for (int k = 0; k <= N; ++k) {
      const RobotOcpState& x = r.sqp.x[Uz(k)];
      Eigen::Map<Vec3>(v + 6 * k) = x.template segment<3>(0);
      Eigen::Map<Vec3>(v + 6 * k + 3) = x.template segment<3>(6);
    }
    double* wrench = v + kIterateWrenchOffset<N>;
    for (int k = 0; k < N; ++k) Eigen::Map<Wrench>(wrench + 6 * k) = r.sqp.u[Uz(k)].template segment<6>(24);
    v[kIterateStatusOffset<N>] = static_cast<double>(static_cast<std::int32_t>(r.status));
  }

  // Both directions in place, as one process without a link does (tests): robot i's contexts
  // from the payload's latest iterate, the coordinator's copy of every robot's iterate.
  void CouplingInPlace(int i) {
    PackCoupling(i);
    robots[Uz(i)].coupling_rx = robots[Uz(i)].coupling_tx;
    ApplyCoupling(i);
  }
  void IteratesInPlace() {
    for (int i = 0; i < R; ++i) {
      PackIterate(i);
      robots[Uz(i)].iterate_rx = robots[Uz(i)].iterate_tx;
      robots[Uz(i)].has_iterate = true;
    }
  }

  // Coupling data of the payload's contexts from the robots' latest iterates (as received)
  // and the duals.
  void UpdatePayloadCoupling() {
    for (int k = 0; k <= N; ++k) {
      PayloadNodeContext<R>& c = payload_ctx[Uz(k)];
      for (int i = 0; i < R; ++i) {
        const RobotSlot& r = robots[Uz(i)];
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
        RobotSlot& r = robots[Uz(i)];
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
    stats.payload_ns = 0;
    stats.robots_ns = 0;
    stats.consensus_ns = 0;
    stats.couplings_missed = 0;
    stats.iterates_missed = 0;
    ++solve_index_;
    // The robots' warm starts reach the coordinator (iteration −1).
    for (int i = 0; i < R; ++i) {
      PackIterate(i);
      CarryIterate(i, -1);
    }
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
        if (link != nullptr) link->Send(LinkDirection::kToRobot, Stamp(i, m), robots[Uz(i)].coupling_tx.data(), kCouplingValues<N>);
      }
      pool_.Run(&AdmmTeam::RobotJob, this, R);
      std::int64_t slowest = 0;
      bool ok = SqpUsable(ps) || ps == SqpStatus::kLineSearchFailed;
      for (int i = 0; i < R; ++i) {
        CarryIterate(i, m);
        RobotSlot& r = robots[Uz(i)];
        if (r.missed_coupling) {
          ++stats.couplings_missed;
          r.missed_coupling = false;
        }
        slowest = std::max(slowest, r.cpu_ns);
        const auto rs = static_cast<SqpStatus>(static_cast<std::int32_t>(r.iterate_rx[Uz(kIterateStatusOffset<N>)]));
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
    stats.wall_ns = base::MonotonicNowNs() - t0;
    return status;
  }
  bool AllRobotsHeard() const {
    for (const RobotSlot& r : robots) {
      if (!r.has_iterate) return false;
    }
    return true;
  }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  IterateStamp Stamp(int i, int m) const { return IterateStamp{solve_index_, m, i}; }
  // Robot i's iterate (tx) to the coordinator's copy (rx): in place, or over the link (a
  // miss keeps the previous copy). Coordinator's thread; the robot's Send precedes it.
  void CarryIterate(int i, int m) {
    RobotSlot& r = robots[Uz(i)];
    if (link == nullptr) {
      r.iterate_rx = r.iterate_tx;
      r.has_iterate = true;
      return;
    }
    if (m < 0) link->Send(LinkDirection::kToCoordinator, Stamp(i, m), r.iterate_tx.data(), kIterateValues<N>);
    if (link->Receive(LinkDirection::kToCoordinator, Stamp(i, m), r.iterate_rx.data(), kIterateValues<N>)) {
      r.has_iterate = true;
    } else {
      ++stats.iterates_missed;
    }
  }
  // Robot i's side of an iteration (its worker): receive the coupling, solve, send the iterate.
  static void RobotJob(void* self, int i) {
    auto* t = static_cast<AdmmTeam*>(self);
    const std::int64_t c0 = base::ThreadCpuNowNs();
    RobotSlot& r = t->robots[Uz(i)];
    const int m = t->iteration_;
    if (t->link == nullptr) {
      r.coupling_rx = r.coupling_tx;
      r.has_coupling = true;
    } else if (t->link->Receive(LinkDirection::kToRobot, t->Stamp(i, m), r.coupling_rx.data(), kCouplingValues<N>)) {
      r.has_coupling = true;
    } else {
      r.missed_coupling = true;  // counted by the coordinator after the join
    }
    if (r.has_coupling) {
      t->ApplyCoupling(i);
      const RobotProblem prob(&r.model, r.ctx.data(), N, &r.x_init);
      r.status = r.sqp.Solve(prob, t->settings.sqp);
    }
    t->PackIterate(i);
    if (t->link != nullptr) t->link->Send(LinkDirection::kToCoordinator, t->Stamp(i, m), r.iterate_tx.data(), kIterateValues<N>);
    r.cpu_ns = base::ThreadCpuNowNs() - c0;
  }
  std::int64_t solve_index_ = 0;
  int iteration_ = 0;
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

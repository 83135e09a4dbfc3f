#pragma once
// Centralized baseline (DESIGN.md "Core math", issue 4): the standard multiple-shooting SQP
// with ONE Riccati on the stacked team (P dense; A and B by their blocks, riccati_central.h), with the exact coupled dynamics — no payload
// input u0 and no state copies — built from the same kernel templates as the subproblems
// (SqpSolver, RiccatiBackward/RiccatiForward, the robot and payload stage linearizations),
// one warm-started SQP iteration per solve: the analogue of the paper's OCS2 baseline.
//
// Stacked state  X = [x0 (12); x_1 (24); …; x_R (24)]   (12 + 24R)
// Full input     U = [u_1 (30); …; u_R (30)]            (30R)
// Free input     robot i's free inputs (its node's InputMap order: handle wrench first) in
//                the fixed slot [18i, 18i + 18); the slot's unused columns are inert padding
//                (B = 0, S = 0, r = 0, R = I). Fixed slots give every stage the same block
//                pattern, which the structured sweep (riccati_central.h) exploits.
// The payload's wrench copies are exact: ū_i = −u_h,i (u_h,i = robot i's full inputs 24..29,
// the wrench ON the robot; ū ON the payload, DESIGN.md "Conventions").
// Cost: Σ robot stage costs + payload stage cost at ū = −u_h (no AL term on either side;
// the payload's regularization r_wrench·‖ū − ū_ref‖² thereby acts on −u_h), plus barriers.
//
// Coupled backward-Euler step (docs/centralized-baseline.md): robot i's handle position at
// node k+1 is p_h = r0_{k+1} + R(θ0_{k+1}) o_i from the stacked payload state. It enters the
// robot's flow only through l̇ += (p_h − r) × f_h, so
//   δx_{i,k+1} = A_i δx_{i,k} + B_i δu_i + b_i + G_i δx0_{k+1},
//   G_i = B_i[:, τ_h free columns 3..5] · (−[f_h]×) · J_p,  J_p = ∂p_h/∂x0 = [I, 0, ∂R/∂θ_a o_i, 0],
// (B_i's τ_h columns are the backward-Euler inverse applied to dt·e_l, the same shape as the
// p_h term), and δx0_{k+1} = A0 δx0_k + B0 δū + b0 with δū_i = −δu_h,i (robot i's free
// columns 0..5). So the robot rows of the stacked stage are the robot's own rows plus G_i
// times the payload rows.
//
// Inter-system barriers (arm box, formation) are counted once: on the robot side, with the
// payload state of the current iterate as a constant (the payload model's copy is switched
// off). The handle cone's frame also comes from the current iterate. Deviation from a fully
// exact Gauss–Newton model: their dependence on the payload state is not differentiated.
//
// Memory: at R = 4 (nx = 108, capacity 72) one stage of the workspace is ≈ 0.7 MB, N = 100
// ≈ 71 MB. CentralTeam is created once on the heap (MakeFlatCentral / std::make_unique);
// Solve and every Problem method are allocation-free (large temporaries live in the
// workspace's scratch, never on the stack).

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>

#include "aclm/base/periodic_timer.h"
#include "aclm/planning/admm.h"
#include "aclm/planning/reference.h"
#include "aclm/planning/sqp.h"

namespace aclm::planning {

// kNx, kNu (free-input capacity: a fixed slot per robot), Row(i), Col(i): riccati_central.h.
template <int R>
struct CentralDims : CentralRiccatiLayout<R> {
  using Layout = CentralRiccatiLayout<R>;
  static_assert(Layout::kNx == PayloadDims::kNx + RobotDims::kNx * R && Layout::kNu == RobotDims::kNu * R);
  static constexpr int kNuFull = RobotDims::kNuFull * R;
  static constexpr int RobotRow(int i) { return Layout::Row(i); }
  static constexpr int RobotInputRow(int i) { return RobotDims::kNuFull * i; }
};

// Mutable scratch of the stacked linearization (owned by the workspace; the Problem's const
// methods write it through a pointer, like the robot contexts' coupling fields).
template <int R>
struct CentralScratch {
  std::array<LqStage<RobotDims::kNx, RobotDims::kNu>, R> robot_lq;  // each robot's own stage
  PayloadLqStage<PayloadDims::kNx, 6 * R> payload_lq;                     // the payload's stage at ū = −u_h
  std::array<Eigen::Matrix<double, RobotDims::kNx, PayloadDims::kNx>, R> G;  // (24, 12) ∂x_{i,k+1}/∂x0_{k+1}
};

template <int R>
class CentralProblem {
 public:
  using Dims = CentralDims<R>;
  static constexpr int kNx = Dims::kNx;
  static constexpr int kNu = Dims::kNu;
  using State = Eigen::Matrix<double, kNx, 1>;
  using Input = Eigen::Matrix<double, Dims::kNuFull, 1>;
  using Lq = LqStage<kNx, kNu>;
  using FreeInput = Eigen::Matrix<double, kNu, 1>;

  // payload_model must have constraints.inter_system off (counted on the robot side) and the
  // contexts al_active off; robot_ctx[i] has n + 1 writable entries (their p_handle,
  // R_handle, r0, R0 are refreshed from the stacked payload state).
  CentralProblem(const PayloadOcpModel* payload_model, const PayloadNodeContext<R>* payload_ctx,
                 const std::array<const RobotOcpModel*, R>& robot_model, const std::array<RobotNodeContext*, R>& robot_ctx,
                 int n, const State* x_init, CentralScratch<R>* scratch, bool exact_coupling = true)
      : pm_(payload_model),
        pc_(payload_ctx),
        rm_(robot_model),
        rc_(robot_ctx),
        n_(n),
        x_init_(x_init),
        s_(scratch),
        exact_coupling_(exact_coupling) {}

  // The payload's inputs implied by the robots' handle wrenches: ū_i = −u_h,i.
  static PayloadInput<R> PayloadCopy(const Input& u) {
    PayloadInput<R> ub;
    for (int i = 0; i < R; ++i)
      ub.template segment<6>(6 * i) = -u.template segment<6>(Dims::RobotInputRow(i) + RobotDims::kFh);
    return ub;
  }

  // Coupling fields of robot i's node-k context from payload state x0 (allocation-free).
  void RefreshContext(int i, int k, const PayloadState& x0) const {
    RobotNodeContext& c = rc_[Uz(i)][k];
    c.p_handle = HandlePosition(pm_->payload, x0, i);
    c.R_handle = HandleFrame(pm_->payload, x0, i);
    c.r0 = x0.template segment<3>(0);
    c.R0 = RotationFromZyx(x0.template segment<3>(6));
  }
  void RefreshContexts(const State* x) const {
    for (int k = 0; k <= n_; ++k) {
      const PayloadState x0 = x[k].template head<12>();
      for (int i = 0; i < R; ++i) RefreshContext(i, k, x0);
    }
  }

  // The SQP runs the structured sweep of riccati_central.h on this problem's stages.
  static constexpr bool kCentralStructure = true;
  static constexpr int kRobots = R;

  // Offset of robot i's free inputs in the stacked free vector (the same at every node).
  static constexpr int FreeOffset(int i) { return Dims::Col(i); }

  double LinearizeStage(int k, const State& x_k, const Input& u_k, const State& x_k1, Lq* lq, double* defect) const {
    const PayloadState x0k = x_k.template head<12>();
    const PayloadState x0k1 = x_k1.template head<12>();
    for (int i = 0; i < R; ++i) {
      RefreshContext(i, k, x0k);
      RefreshContext(i, k + 1, x0k1);
    }
    lq->A.setZero();
    lq->B.setZero();
    lq->b.setZero();
    lq->Q.setZero();
    lq->S.setZero();
    lq->R.setZero();
    lq->q.setZero();
    lq->r.setZero();
    // Payload rows and its cost at ū = −u_h.
    auto& l0 = s_->payload_lq;
    const PayloadProblem<R> pp(pm_, pc_, n_, nullptr);
    double d0 = 0.0;
    double merit = pp.LinearizeStage(k, x0k, PayloadCopy(u_k), x0k1, &l0, &d0);
    lq->A.template topLeftCorner<12, 12>() = l0.A;
    lq->b.template head<12>() = l0.b;
    lq->Q.template topLeftCorner<12, 12>() = l0.Q;
    lq->q.template head<12>() = l0.q;
    std::array<int, R> off{};
    int total = 0;
    for (int i = 0; i < R; ++i) {
      off[Uz(i)] = FreeOffset(i);
      total += rc_[Uz(i)][k].map.n_free;
    }
    // δū = T δu with T(6i + c, off_i + c) = −1 (f_h, τ_h are robot i's free inputs 0..5):
    // B0 T, Tᵀ R0 T, Tᵀ r0, Tᵀ S0.
    for (int i = 0; i < R; ++i) {
      for (int c = 0; c < 6; ++c) {
        const int col = off[Uz(i)] + c;
        lq->B.col(col).template head<12>() = -l0.B.col(6 * i + c);
        lq->r(col) -= l0.r(6 * i + c);
        lq->S.row(col).template head<12>() -= l0.S.row(6 * i + c);
        for (int j = 0; j < R; ++j)
          for (int e = 0; e < 6; ++e) lq->R(col, off[Uz(j)] + e) += l0.R(6 * i + c, 6 * j + e);
      }
    }
    *defect = d0;
    // Robot rows: own stage plus G_i × payload rows.
    for (int i = 0; i < R; ++i) {
      const int row = Dims::RobotRow(i);
      const int ur = Dims::RobotInputRow(i);
      const RobotOcpState xi = x_k.template segment<24>(row);
      const RobotOcpState xi1 = x_k1.template segment<24>(row);
      const RobotOcpInput ui = u_k.template segment<30>(ur);
      auto& li = s_->robot_lq[Uz(i)];
      const RobotProblem rp(rm_[Uz(i)], rc_[Uz(i)], n_, nullptr);
      double di = 0.0;
      merit += rp.LinearizeStage(k, xi, ui, xi1, &li, &di);
      *defect += di;
      const int nf = li.nu;
      const int o = off[Uz(i)];
      lq->A.template block<24, 24>(row, row) = li.A;
      lq->B.block(row, o, 24, nf) = li.B.leftCols(nf);
      lq->b.template segment<24>(row) = li.b;
      lq->Q.template block<24, 24>(row, row) = li.Q;
      lq->q.template segment<24>(row) = li.q;
      lq->S.block(o, row, nf, 24) = li.S.topRows(nf);
      lq->R.block(o, o, nf, nf) += li.R.topLeftCorner(nf, nf);
      lq->r.segment(o, nf) += li.r.head(nf);
      if (!exact_coupling_) continue;  // the ADMM's approximated state copy (tests)
      // G_i = B_i[:, 3..5] (−[f_h]×) J_p at the payload state x0_{k+1}.
      RotationZyx rot;
      CalcRotationZyx(x0k1.template segment<3>(6), &rot);
      const Vec3 oi = pm_->payload.handle_B[Uz(i)];
      Eigen::Matrix<double, 3, 12> jp = Eigen::Matrix<double, 3, 12>::Zero();
      jp.template leftCols<3>().setIdentity();
      for (int a = 0; a < 3; ++a) jp.col(6 + a) = rot.dR[a] * oi;
      Eigen::Matrix<double, 24, 3> bt;
      bt.noalias() = li.B.template middleCols<3>(3) * (-Skew(ui.template segment<3>(RobotDims::kFh)));
      auto& g = s_->G[Uz(i)];
      g.noalias() = bt * jp;
      lq->A.template block<24, 12>(row, 0).noalias() = g * l0.A;
      lq->B.template middleRows<24>(row).noalias() += g * lq->B.template topRows<12>();
      lq->b.template segment<24>(row).noalias() += g * l0.b;
    }
    for (int i = 0; i < R; ++i)  // inert padding
      for (int c = off[Uz(i)] + rc_[Uz(i)][k].map.n_free; c < off[Uz(i)] + RobotDims::kNu; ++c) lq->R(c, c) = 1.0;
    lq->nu = total;
    return merit;
  }

  double LinearizeTerminal(const State& x_n, Lq* lq) const {
    lq->Q.setZero();
    lq->q.setZero();
    const PayloadProblem<R> pp(pm_, pc_, n_, nullptr);
    double merit = pp.LinearizeTerminal(x_n.template head<12>(), &s_->payload_lq);
    lq->Q.template topLeftCorner<12, 12>() = s_->payload_lq.Q;
    lq->q.template head<12>() = s_->payload_lq.q;
    for (int i = 0; i < R; ++i) {
      const int row = Dims::RobotRow(i);
      auto& li = s_->robot_lq[Uz(i)];
      const RobotProblem rp(rm_[Uz(i)], rc_[Uz(i)], n_, nullptr);
      merit += rp.LinearizeTerminal(x_n.template segment<24>(row), &li);
      lq->Q.template block<24, 24>(row, row) = li.Q;
      lq->q.template segment<24>(row) = li.q;
    }
    return merit;
  }

  // Line-search evaluation: the defects are the exact coupled ones (each robot's p_h from the
  // trial payload state x0_{k+1}); the barriers' payload-dependent data (handle frame, arm box,
  // formation) stay at the current iterate, as in the linearization.
  double EvalStage(int k, const State& x_k, const Input& u_k, const State& x_k1, double* defect) const {
    const PayloadState x0k1 = x_k1.template head<12>();
    const PayloadProblem<R> pp(pm_, pc_, n_, nullptr);
    double d0 = 0.0;
    double merit = pp.EvalStage(k, x_k.template head<12>(), PayloadCopy(u_k), x0k1, &d0);
    *defect = d0;
    for (int i = 0; i < R; ++i) {
      const int row = Dims::RobotRow(i);
      const RobotOcpState xi = x_k.template segment<24>(row);
      const RobotOcpInput ui = u_k.template segment<30>(Dims::RobotInputRow(i));
      const RobotOcpModel& m = *rm_[Uz(i)];
      const RobotProblem rp(&m, rc_[Uz(i)], n_, nullptr);
      *defect += RobotDefect(m.robot, m.dt, xi, ui, x_k1.template segment<24>(row), HandlePosition(pm_->payload, x0k1, i))
                     .template lpNorm<1>();
      merit += rp.StageCost(k, xi, ui) + rp.BarrierSum(k, xi, ui);
    }
    return merit;
  }

  double EvalTerminal(const State& x_n) const {
    const PayloadProblem<R> pp(pm_, pc_, n_, nullptr);
    double merit = pp.EvalTerminal(x_n.template head<12>());
    for (int i = 0; i < R; ++i) {
      const RobotProblem rp(rm_[Uz(i)], rc_[Uz(i)], n_, nullptr);
      merit += rp.EvalTerminal(x_n.template segment<24>(Dims::RobotRow(i)));
    }
    return merit;
  }

  void ApplyStep(int k, const State& x_k_new, const FreeInput& du, double alpha, Input* u_k) const {
    for (int i = 0; i < R; ++i) {
      const RobotNodeContext& c = rc_[Uz(i)][k];
      const int ur = Dims::RobotInputRow(i);
      const int off = FreeOffset(i);
      RobotOcpInput ui = u_k->template segment<30>(ur);
      for (int f = 0; f < c.map.n_free; ++f) ui(c.map.full_of_free[Uz(f)]) += alpha * du(off + f);
      ApplyRobotElimination(c.mode, c.swing, rm_[Uz(i)]->gait.swing_feedback_kz,
                            x_k_new.template segment<24>(Dims::RobotRow(i)), &ui);
      u_k->template segment<30>(ur) = ui;
    }
  }

  // Makes every robot's input consistent with its node's mode (selection and elimination).
  void Project(int k, const State& x_k, Input* u_k) const {
    for (int i = 0; i < R; ++i) {
      const RobotNodeContext& c = rc_[Uz(i)][k];
      const int ur = Dims::RobotInputRow(i);
      RobotOcpInput ui = u_k->template segment<30>(ur);
      ApplyRobotElimination(c.mode, c.swing, rm_[Uz(i)]->gait.swing_feedback_kz,
                            x_k.template segment<24>(Dims::RobotRow(i)), &ui);
      u_k->template segment<30>(ur) = ui;
    }
  }

  const State& InitialState() const { return *x_init_; }
  int nodes() const { return n_; }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  const PayloadOcpModel* pm_;
  const PayloadNodeContext<R>* pc_;
  std::array<const RobotOcpModel*, R> rm_;
  std::array<RobotNodeContext*, R> rc_;
  int n_;
  const State* x_init_;
  CentralScratch<R>* s_;
  bool exact_coupling_;
};

struct CentralSettings {
  SqpSettings sqp{};  // sqp.max_iterations SQP iterations per solve (1: the MPC baseline)
  // false: the linearization omits ∂x_{i,k+1}/∂x0_{k+1} (G_i), i.e. uses the ADMM's
  // approximated state copy (p_h constant within an iteration); the defects stay exact, so
  // the SQP still converges to a feasible point — the one the ADMM converges to. For tests
  // and the comparison in docs/centralized-baseline.md; the baseline is exact (true).
  bool exact_coupling = true;
};

struct CentralStats {
  int iterations = 0;                 // SQP iterations of the last solve
  double residual = 0.0;              // always 0: the copies are exact (AdmmStats' field)
  std::int64_t wall_ns = 0;           // whole solve, monotonic clock
  std::int64_t critical_path_ns = 0;  // the solve's thread CPU time (one thread)
  int subproblem_failures = 0;        // solves that returned kSubproblemFailed (cumulative)
  SqpStatus sqp_status = SqpStatus::kMaxIterations;
  double riccati_flops = 0.0;         // the last iteration's backward sweep (RiccatiStageFlops)
  std::int64_t riccati_ns = 0;        // its thread CPU time
};

// The stacked team's workspace, with the same public set-up members and accessors as
// AdmmTeam<R, N> (admm.h) so that one MPC loop template drives either. Create once at
// start-up on the heap; Solve is allocation-free.
template <int R, int N>
class CentralTeam {
 public:
  using Problem = CentralProblem<R>;
  using State = typename Problem::State;
  using Input = typename Problem::Input;

  struct RobotSlot {
    RobotOcpModel model;
    std::array<RobotNodeContext, N + 1> ctx;
    RobotOcpState x_init;
  };

  TeamGeometry team;
  PayloadOcpModel payload_model;
  std::array<PayloadNodeContext<R>, N + 1> payload_ctx;
  PayloadState payload_init;
  std::array<RobotSlot, R> robots;
  SqpSolver<Problem, N> sqp;  // the stacked iterate (sqp.x, sqp.u) and its workspace
  CentralSettings settings;
  CentralStats stats;

  static constexpr int kRobots = R;
  static constexpr int kNodes = N;

  CentralTeam() = default;
  CentralTeam(const CentralTeam&) = delete;
  CentralTeam& operator=(const CentralTeam&) = delete;

  // The solution (same accessors as AdmmTeam): PayloadU(k) is ū = −u_h (ON the payload).
  const PayloadState& PayloadX(int k) const { return payload_x_[Uz(k)]; }
  const PayloadInput<R>& PayloadU(int k) const { return payload_u_[Uz(k)]; }
  const RobotOcpState& RobotX(int i, int k) const { return robot_x_[Uz(i)][Uz(k)]; }
  const RobotOcpInput& RobotU(int i, int k) const { return robot_u_[Uz(i)][Uz(k)]; }

  // The problem on this workspace's models, contexts and scratch (the central payload model
  // is refreshed from payload_model with its inter-system copy off).
  Problem MakeProblem() {
    central_payload_model_ = payload_model;
    central_payload_model_.constraints.inter_system = false;
    std::array<const RobotOcpModel*, R> rm{};
    std::array<RobotNodeContext*, R> rc{};
    for (int i = 0; i < R; ++i) {
      rm[Uz(i)] = &robots[Uz(i)].model;
      rc[Uz(i)] = robots[Uz(i)].ctx.data();
    }
    x_init_.template head<12>() = payload_init;
    for (int i = 0; i < R; ++i) x_init_.template segment<24>(CentralDims<R>::RobotRow(i)) = robots[Uz(i)].x_init;
    return Problem(&central_payload_model_, payload_ctx.data(), rm, rc, N, &x_init_, &scratch_, settings.exact_coupling);
  }

  // First window: the references as primal guess (contexts must be filled).
  void InitFromReference() {
    DisableAl();
    const Problem prob = MakeProblem();
    for (int k = 0; k <= N; ++k) {
      State& x = sqp.x[Uz(k)];
      x.template head<12>() = payload_ctx[Uz(k)].x_ref;
      for (int i = 0; i < R; ++i) x.template segment<24>(CentralDims<R>::RobotRow(i)) = robots[Uz(i)].ctx[Uz(k)].x_ref;
    }
    for (int k = 0; k < N; ++k) {
      Input& u = sqp.u[Uz(k)];
      for (int i = 0; i < R; ++i) u.template segment<30>(CentralDims<R>::RobotInputRow(i)) = robots[Uz(i)].ctx[Uz(k)].u_ref;
      prob.Project(k, sqp.x[Uz(k)], &u);
    }
    prob.RefreshContexts(sqp.x.data());
    SyncSolution();
  }

  // Across MPC periods: shift the stacked primal trajectory by the elapsed time (exact for
  // multiples of dt up to 1e-9), then refill the contexts and call ProjectInputs().
  void ShiftWarmStart(double elapsed_s) {
    double s = elapsed_s / payload_model.dt;
    if (std::abs(s - std::round(s)) < 1e-9) s = std::round(s);
    ShiftTrajectory(&sqp.x, s);
    ShiftTrajectory(&sqp.u, s);
    SyncSolution();
  }
  void ProjectInputs() {
    const Problem prob = MakeProblem();
    for (int k = 0; k < N; ++k) prob.Project(k, sqp.x[Uz(k)], &sqp.u[Uz(k)]);
    SyncSolution();
  }

  AdmmStatus Solve() {
    const std::int64_t t0 = base::MonotonicNowNs();
    const std::int64_t c0 = base::ThreadCpuNowNs();
    DisableAl();
    const Problem prob = MakeProblem();
    const int it0 = sqp.stats.iterations;
    const SqpStatus s = sqp.Solve(prob, settings.sqp);
    SyncSolution();
    stats.iterations = sqp.stats.iterations - it0;
    stats.residual = 0.0;
    stats.sqp_status = s;
    stats.riccati_flops = sqp.RiccatiFlops();
    stats.riccati_ns = sqp.stats.riccati_ns;
    AdmmStatus status = AdmmStatus::kMaxIterations;
    if (s == SqpStatus::kConverged) {
      status = AdmmStatus::kConverged;
    } else if (s == SqpStatus::kNanDetected || s == SqpStatus::kFactorizationFailed) {
      status = AdmmStatus::kSubproblemFailed;
      ++stats.subproblem_failures;
    }  // kLineSearchFailed: the previous iterate is kept and usable (as in AdmmTeam)
    stats.critical_path_ns = base::ThreadCpuNowNs() - c0;
    stats.wall_ns = base::MonotonicNowNs() - t0;
    return status;
  }

  // Riccati of the last SQP iteration (for `aclm bench mpc`): flops and thread CPU time.
  double RiccatiFlops() const { return sqp.RiccatiFlops(); }
  std::int64_t RiccatiNs() const { return sqp.stats.riccati_ns; }

  // Merit (cost + barriers, no AL) and ‖defects‖₁ of a stacked trajectory in this problem
  // (tests, reports: e.g. an ADMM solution evaluated in the exact coupled problem). The
  // robots' coupling fields are taken from x, then restored from the iterate.
  double Objective(const std::array<State, N + 1>& x, const std::array<Input, N>& u, double* defect) {
    DisableAl();
    const Problem prob = MakeProblem();
    prob.RefreshContexts(x.data());
    double merit = 0.0;
    *defect = (prob.InitialState() - x[0]).template lpNorm<1>();
    for (int k = 0; k < N; ++k) {
      double d = 0.0;
      merit += prob.EvalStage(k, x[Uz(k)], u[Uz(k)], x[Uz(k + 1)], &d);
      *defect += d;
    }
    merit += prob.EvalTerminal(x[N]);
    prob.RefreshContexts(sqp.x.data());
    return merit;
  }

 private:
  static constexpr std::size_t Uz(int k) { return static_cast<std::size_t>(k); }
  void DisableAl() {
    for (auto& c : payload_ctx) c.al_active = false;
    for (auto& r : robots)
      for (auto& c : r.ctx) c.al_active = false;
  }
  void SyncSolution() {
    for (int k = 0; k <= N; ++k) {
      const State& x = sqp.x[Uz(k)];
      payload_x_[Uz(k)] = x.template head<12>();
      for (int i = 0; i < R; ++i) robot_x_[Uz(i)][Uz(k)] = x.template segment<24>(CentralDims<R>::RobotRow(i));
    }
    for (int k = 0; k < N; ++k) {
      const Input& u = sqp.u[Uz(k)];
      payload_u_[Uz(k)] = Problem::PayloadCopy(u);
      for (int i = 0; i < R; ++i) robot_u_[Uz(i)][Uz(k)] = u.template segment<30>(CentralDims<R>::RobotInputRow(i));
    }
  }

  PayloadOcpModel central_payload_model_;
  CentralScratch<R> scratch_;
  State x_init_ = State::Zero();
  std::array<PayloadState, N + 1> payload_x_;
  std::array<PayloadInput<R>, N> payload_u_;
  std::array<std::array<RobotOcpState, N + 1>, R> robot_x_;
  std::array<std::array<RobotOcpInput, N>, R> robot_u_;
};

// The default team as one stacked problem (mirrors MakeFlatTeam): primal from the references.
template <int R, int N>
std::unique_ptr<CentralTeam<R, N>> MakeFlatCentral(const Terrain* terrain, const WaypointReference& ref,
                                                   const GaitParams& gp, double dt) {
  auto t = std::make_unique<CentralTeam<R, N>>();
  FillFlatTeamSetup(t.get(), terrain, ref, gp, dt);
  t->InitFromReference();
  return t;
}

}  // namespace aclm::planning

// Centralized baseline (planning/centralized.h): the coupled linearization against finite
// differences of the implicit backward-Euler map, ADMM against the centralized solution,
// allocation-free warm-started iterations, and the Riccati throughput of both (printed only).

#include "aclm/planning/centralized.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "aclm/planning/standard_problems.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::planning {

namespace {

struct Fixture {
  Terrain terrain = StandardFlatTerrain();
  WaypointReference ref;
  GaitParams gp;
  explicit Fixture(double goal_x) {
    PayloadPose wp[2];
    wp[1].position = Vec3(goal_x, 0, 0);
    ref.Set(wp, 2, 0.0, ReferenceParams{});
  }
};

// The exact stacked backward-Euler residual g(Y) = Y − X_k − dt·F(Y, U) written from the
// continuous flows only (payload with ū = −u_h, robots with p_h from Y's payload part).
template <int R, int N>
Eigen::VectorXd StackedResidual(const CentralTeam<R, N>& t, const Eigen::VectorXd& xk, const Eigen::VectorXd& u,
                                const Eigen::VectorXd& y) {
  using D = CentralDims<R>;
  Eigen::VectorXd g(D::kNx);
  const PayloadState y0 = y.head<12>();
  PayloadInput<R> ub;
  for (int i = 0; i < R; ++i) ub.template segment<6>(6 * i) = -u.segment<6>(D::RobotInputRow(i) + RobotDims::kFh);
  const double dt = t.payload_model.dt;
  g.head<12>() = y0 - xk.head<12>() - dt * PayloadFlow<R>(t.payload_model.payload, y0, ub);
  for (int i = 0; i < R; ++i) {
    const auto& m = t.robots[static_cast<std::size_t>(i)].model;
    const RobotOcpState yi = y.segment<24>(D::RobotRow(i));
    const RobotOcpInput ui = u.segment<30>(D::RobotInputRow(i));
    const Vec3 ph = HandlePosition(t.payload_model.payload, y0, i);
    g.segment<24>(D::RobotRow(i)) = yi - xk.segment<24>(D::RobotRow(i)) - m.dt * RobotFlow(m.robot, yi, ui, ph);
  }
  return g;
}

// Φ(X_k, U): the implicit step solved by Newton with a finite-difference Jacobian.
template <int R, int N>
Eigen::VectorXd ImplicitStep(const CentralTeam<R, N>& t, const Eigen::VectorXd& xk, const Eigen::VectorXd& u) {
  Eigen::VectorXd y = xk;
  const int n = static_cast<int>(xk.size());
  for (int it = 0; it < 30; ++it) {
    const Eigen::VectorXd g = StackedResidual(t, xk, u, y);
    if (g.lpNorm<Eigen::Infinity>() < 1e-13) break;
    Eigen::MatrixXd jac(n, n);
    for (int c = 0; c < n; ++c) {
      const double h = 1e-7 * std::max(1.0, std::abs(y(c)));
      Eigen::VectorXd yp = y, ym = y;
      yp(c) += h;
      ym(c) -= h;
      jac.col(c) = (StackedResidual(t, xk, u, yp) - StackedResidual(t, xk, u, ym)) / (2.0 * h);
    }
    y -= jac.partialPivLu().solve(g);
  }
  return y;
}

TEST(Central, CoupledLinearizationMatchesFiniteDifferencesOfTheImplicitStep) {
  constexpr int R = 2, N = 10;
  Fixture f(1.0);
  auto t = MakeFlatCentral<R, N>(&f.terrain, f.ref, f.gp, 0.05);
  using Problem = CentralProblem<R>;
  using D = CentralDims<R>;
  const int k = 2;  // trot: LF and RH in swing (free inputs 16 + 16, swing z eliminated)
  ASSERT_LT(t->robots[0].ctx[k].map.n_free, 18);
  // A generic point: the reference perturbed, the payload turned and tilted.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Problem::State xk = t->sqp.x[k];
  for (int r = 0; r < D::kNx; ++r) xk(r) += 0.02 * uni(rng);
  xk.segment<3>(6) += Vec3(0.3, 0.1, -0.08);  // payload yaw, pitch, roll
  Problem::Input uk = t->sqp.u[k];
  for (int r = 0; r < D::kNuFull; ++r) uk(r) += 2.0 * uni(rng);
  Problem prob = t->MakeProblem();
  prob.Project(k, xk, &uk);
  const Eigen::VectorXd x1 = ImplicitStep(*t, xk, uk);
  ASSERT_LT(StackedResidual(*t, xk, uk, x1).lpNorm<Eigen::Infinity>(), 1e-11);

  auto lq = std::make_unique<LqStage<Problem::kNx, Problem::kNu>>();
  double defect = -1.0;
  const Problem::State x1s = x1;
  (void)prob.LinearizeStage(k, xk, uk, x1s, lq.get(), &defect);
  EXPECT_LT(defect, 1e-9);
  EXPECT_LT(lq->b.lpNorm<Eigen::Infinity>(), 1e-9);

  // A: perturb X_k (the swing elimination ṗ_z(p_z) re-applied), central differences.
  const double eps = 1e-6;
  Eigen::MatrixXd a_fd(D::kNx, D::kNx);
  for (int c = 0; c < D::kNx; ++c) {
    Problem::State xp = xk, xm = xk;
    xp(c) += eps;
    xm(c) -= eps;
    Problem::Input up = uk, um = uk;
    prob.Project(k, xp, &up);
    prob.Project(k, xm, &um);
    a_fd.col(c) = (ImplicitStep(*t, xp, up) - ImplicitStep(*t, xm, um)) / (2.0 * eps);
  }
  const double a_err = (a_fd - Eigen::MatrixXd(lq->A)).lpNorm<Eigen::Infinity>();
  EXPECT_LT(a_err, 1e-6 * (1.0 + a_fd.lpNorm<Eigen::Infinity>()));
  // B: perturb each free input through the stacked packing.
  Eigen::MatrixXd b_fd = Eigen::MatrixXd::Zero(D::kNx, Problem::kNu);
  int total = 0;
  for (int i = 0; i < R; ++i) {
    const InputMap& map = t->robots[static_cast<std::size_t>(i)].ctx[k].map;
    const int off = Problem::FreeOffset(i);
    EXPECT_EQ(off, 18 * i);  // fixed slots
    for (int fr = 0; fr < map.n_free; ++fr) {
      const int full = D::RobotInputRow(i) + map.full_of_free[static_cast<std::size_t>(fr)];
      Problem::Input up = uk, um = uk;
      up(full) += eps;
      um(full) -= eps;
      b_fd.col(off + fr) = (ImplicitStep(*t, xk, up) - ImplicitStep(*t, xk, um)) / (2.0 * eps);
    }
    total += map.n_free;
  }
  EXPECT_EQ(lq->nu, total);
  const double b_err = (b_fd - Eigen::MatrixXd(lq->B)).lpNorm<Eigen::Infinity>();
  EXPECT_LT(b_err, 1e-6 * (1.0 + b_fd.lpNorm<Eigen::Infinity>()));
  // Each slot's padding inert.
  for (int i = 0; i < R; ++i) {
    const int n_free = t->robots[static_cast<std::size_t>(i)].ctx[k].map.n_free;
    for (int c = Problem::FreeOffset(i) + n_free; c < Problem::FreeOffset(i + 1); ++c) {
      EXPECT_EQ(lq->B.col(c).lpNorm<Eigen::Infinity>(), 0.0);
      EXPECT_EQ(lq->S.row(c).lpNorm<Eigen::Infinity>(), 0.0);
      EXPECT_EQ(lq->r(c), 0.0);
      EXPECT_EQ(lq->R(c, c), 1.0);
    }
  }
  EXPECT_TRUE(HasCentralStructure<R>(*lq)) << "the structured sweep's block pattern";
  // The coupling is really exercised: the robots' rows depend on the payload state and on
  // the other robot's handle wrench (through the payload), far above the tolerance.
  const double coupling_a = a_fd.block(D::RobotRow(0), 0, 24, 12).lpNorm<Eigen::Infinity>();
  const double coupling_b = b_fd.block(D::RobotRow(0), Problem::FreeOffset(1), 24, 6).lpNorm<Eigen::Infinity>();
  std::printf("coupled linearization: |A - A_fd| %.2e, |B - B_fd| %.2e, coupling |dx1/dx0| %.3e, "
              "|dx1/du_h2| %.3e\n", a_err, b_err, coupling_a, coupling_b);
  EXPECT_GT(coupling_a, 1e-3);
  EXPECT_GT(coupling_b, 1e-6);

  // b: at a perturbed x_{k+1}, x_{k+1} + b is the Newton correction towards Φ (error O(|p|²)).
  Problem::State x1p = x1s;
  for (int r = 0; r < D::kNx; ++r) x1p(r) += 1e-4 * uni(rng);
  (void)prob.LinearizeStage(k, xk, uk, x1p, lq.get(), &defect);
  EXPECT_GT(defect, 1e-5);
  const double before = (x1p - x1s).lpNorm<Eigen::Infinity>();
  const double after = (x1p + lq->b - x1s).lpNorm<Eigen::Infinity>();
  std::printf("affine term: |x1 - phi| %.2e -> |x1 + b - phi| %.2e\n", before, after);
  EXPECT_LT(after, 1e-2 * before);
}

// The whole stacked trajectory of an ADMM team, for the centralized problem's evaluation.
template <int R, int N>
void StackAdmm(const AdmmTeam<R, N>& a, std::array<typename CentralProblem<R>::State, N + 1>* x,
               std::array<typename CentralProblem<R>::Input, N>* u) {
  using D = CentralDims<R>;
  for (int k = 0; k <= N; ++k) {
    (*x)[static_cast<std::size_t>(k)].template head<12>() = a.PayloadX(k);
    for (int i = 0; i < R; ++i) (*x)[static_cast<std::size_t>(k)].template segment<24>(D::RobotRow(i)) = a.RobotX(i, k);
  }
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < R; ++i) (*u)[static_cast<std::size_t>(k)].template segment<30>(D::RobotInputRow(i)) = a.RobotU(i, k);
}

// Handle-wrench differences between an ADMM team and a central team over every node and
// robot: the largest component of any f_h, τ_h; the largest vertical force (the handle's
// share of the load); the RMS of the 6-vector over the horizon.
struct WrenchGap {
  double max = 0.0, fz = 0.0, rms = 0.0;
};
template <int R, int N>
WrenchGap Gap(const AdmmTeam<R, N>& a, const CentralTeam<R, N>& c) {
  WrenchGap g;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < R; ++i) {
      const Eigen::Matrix<double, 6, 1> d = a.RobotU(i, k).template segment<6>(24) - c.RobotU(i, k).template segment<6>(24);
      g.max = std::max(g.max, d.template lpNorm<Eigen::Infinity>());
      g.fz = std::max(g.fz, std::abs(d(2)));
      g.rms += d.squaredNorm();
    }
  }
  g.rms = std::sqrt(g.rms / (N * R));
  return g;
}

template <int R, int N>
std::unique_ptr<CentralTeam<R, N>> SolvedCentral(const Fixture& f, double dt, bool exact) {
  auto c = MakeFlatCentral<R, N>(&f.terrain, f.ref, f.gp, dt);
  c->payload_model.constraints.inter_system = false;
  for (auto& r : c->robots) r.model.constraints.inter_system = false;
  c->settings.exact_coupling = exact;
  c->settings.sqp.max_iterations = 50;
  const AdmmStatus s = c->Solve();
  // Gauss–Newton SQP on the exact coupled problem may end at the cap with small steps left
  // (3 robots: ‖step‖∞ ≈ 0.1 in a swing-foot velocity with α = 0.25–0.5, the merit changing
  // in the 7th digit; 2 robots converge in 19 iterations).
  EXPECT_NE(s, AdmmStatus::kSubproblemFailed);
  std::printf("central (exact coupling %d): %s after %d SQP iterations, merit %.6f, defect %.1e\n", exact ? 1 : 0,
              ToString(c->stats.sqp_status), c->stats.iterations, c->sqp.stats.merit, c->sqp.stats.defect);
  return c;
}

template <int R>
void AdmmConvergesToCentral() {
  constexpr int N = 20;
  constexpr double dt = 0.05;
  Fixture f(1.0);
  auto central = SolvedCentral<R, N>(f, dt, true);
  auto copy = SolvedCentral<R, N>(f, dt, false);  // the ADMM's approximated state copy
  EXPECT_EQ(copy->stats.sqp_status, SqpStatus::kConverged);
  auto admm = MakeFlatTeam<R, N>(&f.terrain, f.ref, f.gp, dt);
  auto admm1 = MakeFlatTeam<R, N>(&f.terrain, f.ref, f.gp, dt);
  for (auto* a : {admm.get(), admm1.get()}) {
    a->payload_model.constraints.inter_system = false;
    for (auto& r : a->robots) r.model.constraints.inter_system = false;
  }
  admm->settings.max_iterations = 400;
  admm->settings.tolerance = 1e-6;
  admm->settings.sqp.max_iterations = 3;
  EXPECT_EQ(admm->Solve(), AdmmStatus::kConverged);
  // One ADMM iteration of one SQP iteration: must be visibly further from the solution.
  admm1->settings.max_iterations = 1;
  admm1->settings.sqp.max_iterations = 1;
  (void)admm1->Solve();

  using Problem = CentralProblem<R>;
  auto x = std::make_unique<std::array<typename Problem::State, N + 1>>();
  auto u = std::make_unique<std::array<typename Problem::Input, N>>();
  double d_c = 0.0, d_a = 0.0, d_a1 = 0.0;
  const double j_c = central->Objective(central->sqp.x, central->sqp.u, &d_c);
  StackAdmm<R, N>(*admm, x.get(), u.get());
  const double j_a = central->Objective(*x, *u, &d_a);
  StackAdmm<R, N>(*admm1, x.get(), u.get());
  const double j_a1 = central->Objective(*x, *u, &d_a1);
  const double load = central->team.payload.mass * kGravity / R;
  const WrenchGap g = Gap(*admm, *central), g1 = Gap(*admm1, *central), gc = Gap(*admm, *copy);
  std::printf("R=%d N=%d dt=%.2f, %% of m0 g/R = %.3f N:\n"
              "  ADMM (%d it, residual %.1e) vs central: J %.6f vs %.6f (rel %.2e, ADMM defect in the exact problem "
              "%.1e), wrench gap max %.2f %%, f_z %.2f %%, RMS %.2f %%\n"
              "  ADMM vs central with the state copy: wrench gap max %.4f %%\n"
              "  1x1 ADMM vs central: J %.6f (rel %.2e), wrench gap max %.2f %%, f_z %.2f %%, RMS %.2f %%\n",
              R, N, dt, load, admm->stats.iterations, admm->stats.residual, j_a, j_c, std::abs(j_a - j_c) / std::abs(j_c),
              d_a, 100 * g.max / load, 100 * g.fz / load, 100 * g.rms / load, 100 * gc.max / load, j_a1,
              std::abs(j_a1 - j_c) / std::abs(j_c), 100 * g1.max / load, 100 * g1.fz / load, 100 * g1.rms / load);
  EXPECT_LT(admm->stats.residual, 1e-6);
  EXPECT_LT(d_c, 1e-5);
  // Total cost within 0.1 % (converged runs: ≈ 1e-5 relative). It was 1 %, until the 1 N cone
  // smoothing made even the 1×1 ADMM land within 1 % (0.98 % at R = 3); the control below
  // then no longer showed the bound can fail.
  EXPECT_LT(std::abs(j_a - j_c), 1e-3 * std::abs(j_c));
  // Handle wrenches within 2 % of the static per-handle load: against the central solution
  // of the same approximated-copy problem, every component at every node; against the exact
  // coupled problem, each handle's vertical load at every node and the whole wrench in RMS
  // over the horizon (its first nodes differ by up to ≈ 5 %: the copy's effect,
  // docs/centralized-baseline.md).
  EXPECT_LT(gc.max, 0.02 * load);
  EXPECT_LT(g.fz, 0.02 * load);
  EXPECT_LT(g.rms, 0.02 * load);
  // The checks can fail: the barely iterated ADMM is outside them.
  EXPECT_GT(g1.fz, 0.02 * load);
  EXPECT_GT(g1.rms, 0.02 * load);
  EXPECT_GT(std::abs(j_a1 - j_c), 1e-3 * std::abs(j_c));
  // Central's exact copies carry the payload's weight on the handles.
  for (int k = 0; k < N; ++k) {
    Vec3 lift = Vec3::Zero();
    for (int i = 0; i < R; ++i) lift += central->PayloadU(k).template segment<3>(6 * i);
    EXPECT_NEAR(lift.z(), central->team.payload.mass * kGravity, 0.1 * central->team.payload.mass * kGravity) << k;
  }
}

TEST(Central, AdmmConvergesToTheCentralizedSolutionTwoRobots) { AdmmConvergesToCentral<2>(); }
TEST(Central, AdmmConvergesToTheCentralizedSolutionThreeRobots) { AdmmConvergesToCentral<3>(); }

template <int R, int N>
void OneIterationAllocatesNothing(double dt) {
  Fixture f(1.0);
  auto t = MakeFlatCentral<R, N>(&f.terrain, f.ref, f.gp, dt);
  (void)t->Solve();  // first touch of every page outside the guard
  // The MPC period: shift, project, one warm-started SQP iteration.
  AdmmStatus st;
  {
    aclm::testing::AllocGuard guard;
    t->ShiftWarmStart(dt);
    t->ProjectInputs();
    st = t->Solve();
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_NE(st, AdmmStatus::kSubproblemFailed);
  EXPECT_EQ(t->stats.iterations, 1);
  EXPECT_GT(t->stats.critical_path_ns, 0);
  EXPECT_GT(t->RiccatiFlops(), 0.0);
  EXPECT_GT(t->RiccatiNs(), 0);
  // The accessors follow the iterate.
  EXPECT_EQ(t->RobotX(R - 1, 3), (t->sqp.x[3].template segment<24>(CentralDims<R>::RobotRow(R - 1))).eval());
  EXPECT_EQ(t->PayloadU(2).template segment<6>(0), (-t->sqp.u[2].template segment<6>(24)).eval());
}

TEST(Central, WarmStartedIterationAllocatesNothingTwoRobots) { OneIterationAllocatesNothing<2, 50>(0.02); }
TEST(Central, WarmStartedIterationAllocatesNothingFourRobots) { OneIterationAllocatesNothing<4, 20>(0.05); }

TEST(Central, SetupMatchesTheAdmmTeam) {
  Fixture f(1.0);
  auto c = MakeFlatCentral<3, 10>(&f.terrain, f.ref, f.gp, 0.05);
  auto a = MakeFlatTeam<3, 10>(&f.terrain, f.ref, f.gp, 0.05);
  for (int k = 0; k <= 10; ++k) {
    EXPECT_EQ(c->PayloadX(k), a->PayloadX(k));
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(c->RobotX(i, k), a->RobotX(i, k));
      if (k < 10) {
        EXPECT_EQ(c->RobotU(i, k), a->RobotU(i, k));
      }
    }
  }
}

// Riccati throughput, central (dense RiccatiBackward on the stack) vs the robot's
// (structured). Printed only (no timing assertion in a unit test); the numbers that count
// come from a Release build (docs/centralized-baseline.md).
// The structured sweep (riccati_central.h) equals the dense recursion on real stacked
// linearizations of a trotting team: every stage has the block pattern it assumes, the same
// cost-to-go and the same step, with fewer flops.
template <int R>
void CentralStructuredSweepEqualsDense() {
  constexpr int N = 50;
  constexpr int nx = CentralDims<R>::kNx, nu = CentralDims<R>::kNu;
  Fixture f(1.0);
  auto t = MakeFlatCentral<R, N>(&f.terrain, f.ref, f.gp, 0.02);
  t->payload_init.template segment<3>(0) += Vec3(0.02, -0.01, 0.01);  // a nonzero initial-state step
  for (int it = 0; it < 2; ++it) (void)t->Solve();
  const auto prob = t->MakeProblem();
  ASSERT_EQ(t->sqp.Linearize(prob), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<nx, nu>, N + 1>>(t->sqp.lq());
  int sparse = 0;
  for (int k = 0; k < N; ++k) {
    ASSERT_TRUE(HasCentralStructure<R>((*lq)[static_cast<std::size_t>(k)])) << k;
    sparse += CentralSparseFeetEntries<R>((*lq)[static_cast<std::size_t>(k)]);
  }
  EXPECT_GT(sparse, 0);  // swing feet: the sparse entries are exercised
  auto dense = std::make_unique<std::array<RiccatiStage<nx, nu>, N + 1>>();
  auto fast = std::make_unique<std::array<RiccatiStage<nx, nu>, N + 1>>();
  const double reg = SqpSettings{}.hessian_regularization;
  ASSERT_EQ((RiccatiBackward<nx, nu>(lq->data(), dense->data(), N, reg)), RiccatiStatus::kOk);
  ASSERT_EQ(RiccatiBackwardCentral<R>(lq->data(), fast->data(), N, reg), RiccatiStatus::kOk);
  for (int k : {0, 13, 37, 49}) {
    const auto uk = static_cast<std::size_t>(k);
    const auto& a = (*dense)[uk];
    const auto& b = (*fast)[uk];
    EXPECT_LT((a.P - b.P).cwiseAbs().maxCoeff(), 1e-10 * a.P.cwiseAbs().maxCoeff()) << k;
    EXPECT_EQ((b.P - b.P.transpose()).cwiseAbs().maxCoeff(), 0.0) << k;
    EXPECT_LT((a.Y - b.Y).cwiseAbs().maxCoeff(), 1e-8 * (1 + a.Y.cwiseAbs().maxCoeff())) << k;
    EXPECT_LT((a.p - b.p).cwiseAbs().maxCoeff(), 1e-9 * (1 + a.p.cwiseAbs().maxCoeff())) << k;
  }
  const typename CentralProblem<R>::State dx0 = prob.InitialState() - t->sqp.x[0];
  auto dx_a = std::make_unique<std::array<typename CentralProblem<R>::State, N + 1>>();
  auto dx_b = std::make_unique<std::array<typename CentralProblem<R>::State, N + 1>>();
  auto du_a = std::make_unique<std::array<Eigen::Matrix<double, nu, 1>, N>>();
  auto du_b = std::make_unique<std::array<Eigen::Matrix<double, nu, 1>, N>>();
  ASSERT_EQ((RiccatiForward<nx, nu>(lq->data(), dense->data(), N, dx0, dx_a->data(), du_a->data())), RiccatiStatus::kOk);
  ASSERT_EQ((RiccatiForward<nx, nu>(lq->data(), fast->data(), N, dx0, dx_b->data(), du_b->data())), RiccatiStatus::kOk);
  double du_max = 0.0, du_err = 0.0, dx_err = 0.0;
  for (int k = 0; k < N; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    du_max = std::max(du_max, (*du_a)[uk].cwiseAbs().maxCoeff());
    du_err = std::max(du_err, ((*du_a)[uk] - (*du_b)[uk]).cwiseAbs().maxCoeff());
    dx_err = std::max(dx_err, ((*dx_a)[uk + 1] - (*dx_b)[uk + 1]).cwiseAbs().maxCoeff());
  }
  std::printf("R = %d: structured vs dense sweep: |du| %.3e, |du diff| %.2e, |dx diff| %.2e\n", R, du_max, du_err, dx_err);
  EXPECT_GT(du_max, 1e-6);  // a real step, not zeros
  EXPECT_LT(du_err, 1e-9 * (1 + du_max));
  EXPECT_LT(dx_err, 1e-10);
  double dense_flops = 0.0;
  for (int k = 0; k < N; ++k) dense_flops += RiccatiStageFlops(nx, (*lq)[static_cast<std::size_t>(k)].nu);
  EXPECT_LT(t->sqp.RiccatiFlops(), 0.5 * dense_flops);
}
TEST(Riccati, CentralStructuredSweepEqualsDenseTwoRobots) { CentralStructuredSweepEqualsDense<2>(); }
TEST(Riccati, CentralStructuredSweepEqualsDenseThreeRobots) { CentralStructuredSweepEqualsDense<3>(); }

template <int R, int N>
double CentralGflops(double dt, int reps) {
  Fixture f(1.0);
  auto t = MakeFlatCentral<R, N>(&f.terrain, f.ref, f.gp, dt);
  std::vector<double> g;
  for (int r = 0; r < reps; ++r) {
    (void)t->Solve();
    g.push_back(t->RiccatiFlops() / static_cast<double>(std::max<std::int64_t>(t->RiccatiNs(), 1)));
  }
  std::sort(g.begin(), g.end());
  const double med = g[g.size() / 2];
  std::printf("central R=%d N=%d: %.2f MFLOP/sweep, %.1f us, %.2f GFLOP/s (median of %d); last solve (1 SQP "
              "iteration) %.1f us thread CPU, linearization %.1f us, line search %.1f us\n",
              R, N, t->RiccatiFlops() * 1e-6, static_cast<double>(t->RiccatiNs()) * 1e-3, med, reps,
              static_cast<double>(t->stats.critical_path_ns) * 1e-3, static_cast<double>(t->sqp.stats.linearize_ns) * 1e-3,
              static_cast<double>(t->sqp.stats.line_search_ns) * 1e-3);
  return med;
}

TEST(Central, RiccatiThroughputIsReported) {
  constexpr int N = 50;
  constexpr int kReps = 5;
  StandardRobotProblem<N> robot(GaitType::kTrot, 0.02, 1.0, true);
  std::vector<double> g;
  for (int r = 0; r < kReps; ++r) {
    const SqpStatus s = robot.sqp->Iterate(robot.problem(), SqpSettings{});
    EXPECT_TRUE(SqpUsable(s) || s == SqpStatus::kLineSearchFailed);
    g.push_back(robot.sqp->RiccatiFlops() / static_cast<double>(std::max<std::int64_t>(robot.sqp->stats.riccati_ns, 1)));
  }
  std::sort(g.begin(), g.end());
  const double robot_gflops = g[g.size() / 2];
  std::printf("robot N=%d: %.2f MFLOP/sweep, %.2f GFLOP/s (structured sweep, median of %d)\n", N,
              robot.sqp->RiccatiFlops() * 1e-6, robot_gflops, kReps);
  // The same robot stages through the dense kernel the central problem uses.
  {
    std::vector<LqStage<24, 18>> lq(robot.sqp->lq().begin(), robot.sqp->lq().end());
    std::vector<RiccatiStage<24, 18>> rs(lq.size());
    double flops = 0.0;
    for (int k = 0; k < N; ++k) flops += RiccatiStageFlops(24, lq[static_cast<std::size_t>(k)].nu);
    std::vector<double> gd;
    for (int r = 0; r < kReps; ++r) {
      const std::int64_t t0 = base::ThreadCpuNowNs();
      const RiccatiStatus s = RiccatiBackward<24, 18>(lq.data(), rs.data(), N, 1e-8);
      const std::int64_t t1 = base::ThreadCpuNowNs();
      EXPECT_EQ(s, RiccatiStatus::kOk);
      gd.push_back(flops / static_cast<double>(std::max<std::int64_t>(t1 - t0, 1)));
    }
    std::sort(gd.begin(), gd.end());
    std::printf("robot N=%d, dense kernel: %.2f MFLOP/sweep, %.2f GFLOP/s (median of %d)\n", N, flops * 1e-6,
                gd[gd.size() / 2], kReps);
  }
  const double c2 = CentralGflops<2, N>(0.02, kReps);
  const double c3 = CentralGflops<3, N>(0.02, kReps);
  const double c4 = CentralGflops<4, N>(0.02, 3);
  std::printf("central/robot GFLOP/s ratio: R=2 %.2f, R=3 %.2f, R=4 %.2f (fairness bound 1/1.5 .. 1.5)\n",
              c2 / robot_gflops, c3 / robot_gflops, c4 / robot_gflops);
  EXPECT_GT(c2, 0.0);
  EXPECT_GT(c4, 0.0);
}

}  // namespace
}  // namespace aclm::planning

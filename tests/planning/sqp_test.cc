#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>

#include "aclm/testing/alloc_guard.h"
#include "fixtures.h"

namespace aclm::planning {
namespace {

using testing::PayloadSetup;
using testing::RobotSetup;

TEST(Sqp, TrottingRobotWithConstantHandleWrenchConverges) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  // Start away from the reference.
  s.x_init.segment<3>(0) += Vec3(-0.05, 0.03, 0.02);
  s.x_init(6) += 0.05;
  SqpSettings st;
  SqpStatus status = SqpStatus::kMaxIterations;
  std::string trace;
  for (int it = 0; it < 60 && status == SqpStatus::kMaxIterations; ++it) {
    status = s.sqp->Iterate(s.problem(), st);
    trace += std::to_string(s.sqp->stats.step_inf) + "/" + std::to_string(s.sqp->stats.alpha) + " ";
  }

  EXPECT_EQ(status, SqpStatus::kConverged) << ToString(status) << ", steps/alphas: " << trace;
  EXPECT_LT(s.sqp->stats.defect, 1e-6);
  // Handle wrench close to its consensus target; feet forces carry the weight.
  const RobotOcpInput& u0 = s.sqp->u[10];
  EXPECT_NEAR(u0(RobotDims::kFh + 2), -s.team.payload.mass * kGravity / 2, 1.0);
  double fz = 0;
  for (int j = 0; j < 4; ++j) fz += u0(3 * j + 2);
  EXPECT_NEAR(fz + u0(RobotDims::kFh + 2), s.team.robot.mass * kGravity, 0.05 * s.team.robot.mass * kGravity);
  // The robot walked: its CoM at the end of the horizon has moved forward.
  EXPECT_GT(s.sqp->x[50](0), s.x_init(0) + 0.1);
}

TEST(Sqp, PayloadWithGivenWrenchesConverges) {
  PayloadSetup<2, 50> s(0.02, 1.0, true);
  s.x_init.segment<3>(0) += Vec3(0.02, -0.02, 0.01);
  SqpSettings st;
  SqpStatus status = SqpStatus::kMaxIterations;
  std::string trace;
  for (int it = 0; it < 40 && status == SqpStatus::kMaxIterations; ++it) {
    status = s.sqp->Iterate(s.problem(), st);
    trace += std::to_string(s.sqp->stats.step_inf) + "/" + std::to_string(s.sqp->stats.alpha) + " ";
  }

  EXPECT_EQ(status, SqpStatus::kConverged) << ToString(status) << ", steps/alphas: " << trace;
  EXPECT_LT(s.sqp->stats.defect, 1e-8);
  // Vertical copies carry the weight.
  const auto& u = s.sqp->u[25];
  EXPECT_NEAR(u(2) + u(8), s.team.payload.mass * kGravity, 0.5);
}

TEST(Sqp, FullIterationAllocatesNothing) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  PayloadSetup<4, 50> p(0.02, 1.0, true);
  SqpSettings st;
  const RobotProblem rp = s.problem();
  const PayloadProblem<4> pp = p.problem();
  (void)s.sqp->Iterate(rp, st);  // first touch outside the guard
  SqpStatus rs, ps;
  {
    aclm::testing::AllocGuard guard;
    rs = s.sqp->Iterate(rp, st);
    ps = p.sqp->Iterate(pp, st);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_TRUE(aclm::testing::HooksInstalled());
  EXPECT_TRUE(SqpUsable(rs)) << ToString(rs);
  EXPECT_TRUE(SqpUsable(ps)) << ToString(ps);
  EXPECT_EQ(s.sqp->stats.iterations, 2);
  EXPECT_EQ(p.sqp->stats.iterations, 1);
  EXPECT_GT(s.sqp->stats.alpha, 0.0);
  EXPECT_GT(s.sqp->stats.riccati_ns, 0);
}

// The structured robot sweep equals the dense one on a real trot linearization.
TEST(Riccati, RobotStructuredSweepEqualsDense) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  const RobotProblem rp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(rp), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<24, 18>, 51>>(s.sqp->lq());
  auto a = std::make_unique<std::array<RiccatiStage<24, 18>, 51>>();
  auto b = std::make_unique<std::array<RiccatiStage<24, 18>, 51>>();
  ASSERT_EQ((RiccatiBackward<24, 18>(lq->data(), a->data(), 50, 1e-8)), RiccatiStatus::kOk);
  ASSERT_EQ(RiccatiBackwardRobot(lq->data(), b->data(), 50, 1e-8), RiccatiStatus::kOk);
  for (int k : {0, 13, 37, 49}) {
    const double scale = (*a)[k].P.cwiseAbs().maxCoeff();
    EXPECT_LT(((*a)[k].P - (*b)[k].P).cwiseAbs().maxCoeff(), 1e-10 * scale) << k;
    EXPECT_LT(((*a)[k].Y - (*b)[k].Y).cwiseAbs().maxCoeff(), 1e-8 * (1 + (*a)[k].Y.cwiseAbs().maxCoeff())) << k;
    EXPECT_LT(((*a)[k].p - (*b)[k].p).cwiseAbs().maxCoeff(), 1e-9 * (1 + (*a)[k].p.cwiseAbs().maxCoeff())) << k;
  }
  EXPECT_LT(s.sqp->RiccatiFlops(), 50 * RiccatiStageFlops(24, 18));
}

// The structured sweep skips the padded inputs (columns from nu on): what it stores for them
// is exactly what the full recursion gives, Y = 0, y = 0 and L = diag(√(R + reg)) there.
TEST(Riccati, RobotSweepLeavesPaddedInputsInert) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  const RobotProblem rp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(rp), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<24, 18>, 51>>(s.sqp->lq());
  auto b = std::make_unique<std::array<RiccatiStage<24, 18>, 51>>();
  constexpr double kReg = 1e-8;
  ASSERT_EQ(RiccatiBackwardRobot(lq->data(), b->data(), 50, kReg), RiccatiStatus::kOk);
  int padded_stages = 0;
  for (int k = 0; k < 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const int nu = (*lq)[uk].nu;
    const auto& r = (*b)[uk];
    if (nu < 18) ++padded_stages;
    for (int i = nu; i < 18; ++i) {
      EXPECT_EQ(r.L(i, i), std::sqrt((*lq)[uk].R(i, i) + kReg)) << k << " " << i;
      EXPECT_EQ(r.y(i), 0.0) << k;
      EXPECT_TRUE((r.Y.row(i).array() == 0.0).all()) << k << " " << i;
      for (int j = 0; j < i; ++j) EXPECT_EQ(r.L(i, j), 0.0) << k << " " << i << "," << j;
    }
    EXPECT_GT(r.Y.topRows(nu).cwiseAbs().maxCoeff(), 0.0) << k;  // the free inputs' rows were solved
  }
  EXPECT_GT(padded_stages, 10);  // the trot has swing phases (16 free inputs)
}

// A trot stage with 16 free inputs gives exactly the same node (P, p, L, Y, y) at its own
// width as at the full width of 18 (the padding computed as zeros).
TEST(Riccati, RobotSweepAtSixteenInputsEqualsTheFullWidthStage) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  const RobotProblem rp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(rp), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<24, 18>, 51>>(s.sqp->lq());
  auto rs = std::make_unique<std::array<RiccatiStage<24, 18>, 51>>();
  ASSERT_EQ(RiccatiBackwardRobot(lq->data(), rs->data(), 50, 1e-8), RiccatiStatus::kOk);
  auto w = std::make_unique<RobotRiccatiScratch>();
  auto narrow = std::make_unique<RiccatiStage<24, 18>>();
  auto wide = std::make_unique<RiccatiStage<24, 18>>();
  int checked = 0;
  for (int k = 0; k < 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    if ((*lq)[uk].nu != 16) continue;
    ASSERT_TRUE(detail::RobotBackwardStage<16>((*lq)[uk], (*rs)[uk + 1], *narrow, *w, 1e-8)) << k;
    ASSERT_TRUE(detail::RobotBackwardStage<18>((*lq)[uk], (*rs)[uk + 1], *wide, *w, 1e-8)) << k;
    EXPECT_TRUE((narrow->P.array() == wide->P.array()).all()) << k;
    EXPECT_TRUE((narrow->p.array() == wide->p.array()).all()) << k;
    EXPECT_TRUE((narrow->L.array() == wide->L.array()).all()) << k;
    EXPECT_TRUE((narrow->Y.array() == wide->Y.array()).all()) << k;
    EXPECT_TRUE((narrow->y.array() == wide->y.array()).all()) << k;
    EXPECT_TRUE((narrow->P.array() == (*rs)[uk].P.array()).all()) << k;  // the sweep used the narrow one
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

// The robot's forward pass (riccati_robot.h) on a real trot linearization with a nonzero
// initial step: its transition b + A·δx + B·δu over the patterns is bit-identical to the dense
// GEMVs of riccati.h's RiccatiForward, stage by stage; the whole pass equals RiccatiForward to
// rounding (the back substitution rounds differently from Eigen's solve); padded inputs stay 0.
TEST(Riccati, RobotForwardPassEqualsTheGenericForwardPass) {
  RobotSetup<50> s(GaitType::kTrot, 0.02, 1.0, true);
  s.x_init.segment<3>(0) += Vec3(-0.05, 0.03, 0.02);
  s.x_init(6) += 0.05;
  const RobotProblem rp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(rp), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<24, 18>, 51>>(s.sqp->lq());
  auto rs = std::make_unique<std::array<RiccatiStage<24, 18>, 51>>();
  ASSERT_EQ(RiccatiBackwardRobot(lq->data(), rs->data(), 50, 1e-8), RiccatiStatus::kOk);
  using Vx = Eigen::Matrix<double, 24, 1>;
  using Vu = Eigen::Matrix<double, 18, 1>;
  const Vx dx0 = s.x_init - s.sqp->x[0];
  ASSERT_GT(dx0.cwiseAbs().maxCoeff(), 0.01);
  std::array<Vx, 51> dx_dense, dx_robot;
  std::array<Vu, 50> du_dense, du_robot;
  ASSERT_EQ((RiccatiForward<24, 18>(lq->data(), rs->data(), 50, dx0, dx_dense.data(), du_dense.data())),
            RiccatiStatus::kOk);
  ASSERT_EQ(RiccatiForwardRobot(lq->data(), rs->data(), 50, dx0, dx_robot.data(), du_robot.data()), RiccatiStatus::kOk);
  double du_max = 0.0;
  int padded = 0;
  for (int k = 0; k < 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const LqStage<24, 18>& st = (*lq)[uk];
    // The transition from the dense pass's own (δx, δu): exactly the dense GEMVs.
    Vx dense = st.b;
    dense.noalias() += st.A * dx_dense[uk];
    dense.noalias() += st.B * du_dense[uk];
    Vx robot;
    RobotTransition(st, dx_dense[uk].data(), du_dense[uk].data(), robot.data());
    ASSERT_TRUE((dense.array() == robot.array()).all()) << k << "\n" << (dense - robot).transpose();
    // The input step from the same δx: Eigen's solve to rounding.
    Vu u;
    RobotInputStep((*rs)[uk], st.nu, dx_dense[uk].data(), u.data());
    const double scale = 1.0 + du_dense[uk].cwiseAbs().maxCoeff();
    EXPECT_LT((u - du_dense[uk]).cwiseAbs().maxCoeff(), 1e-13 * scale) << k;
    // The whole passes.
    EXPECT_LT((du_robot[uk] - du_dense[uk]).cwiseAbs().maxCoeff(), 1e-12 * scale) << k;
    EXPECT_LT((dx_robot[uk + 1] - dx_dense[uk + 1]).cwiseAbs().maxCoeff(),
              1e-12 * (1.0 + dx_dense[uk + 1].cwiseAbs().maxCoeff()))
        << k;
    for (int i = st.nu; i < 18; ++i, ++padded) EXPECT_EQ(du_robot[uk](i), 0.0) << k << " " << i;
    du_max = std::max(du_max, du_dense[uk].cwiseAbs().maxCoeff());
  }
  EXPECT_GT(du_max, 1e-3);  // a real step, not zeros
  EXPECT_GT(padded, 10);    // swing phases: the padded inputs were exercised
}

// RobotInputStep's back substitution for every input count 1..18 (the unrolled contact-mode
// sizes 14..18 and the loop for the others) against Eigen's triangular solve on a random
// well-conditioned factor: δu = −L⁻ᵀ(y + Y·δx) to rounding, the padded entries exactly 0.
TEST(Riccati, RobotInputStepSolvesEveryInputCount) {
  std::srand(7);
  for (int nu = 1; nu <= 18; ++nu) {
    RiccatiStage<24, 18> r;
    r.L.setIdentity();
    r.Y.setZero();
    r.y.setZero();
    const Eigen::MatrixXd m = Eigen::MatrixXd::Random(nu, nu);
    const Eigen::MatrixXd h = m * m.transpose() + nu * Eigen::MatrixXd::Identity(nu, nu);
    r.L.topLeftCorner(nu, nu) = h.llt().matrixL();
    r.Y.topRows(nu) = Eigen::MatrixXd::Random(nu, 24);
    r.y.head(nu) = Eigen::VectorXd::Random(nu);
    const Eigen::Matrix<double, 24, 1> dx = Eigen::Matrix<double, 24, 1>::Random();
    Eigen::VectorXd expect = r.y.head(nu) + r.Y.topRows(nu) * dx;
    r.L.topLeftCorner(nu, nu).transpose().triangularView<Eigen::Upper>().solveInPlace(expect);
    Eigen::Matrix<double, 18, 1> u;
    u.setConstant(std::numeric_limits<double>::quiet_NaN());
    RobotInputStep(r, nu, dx.data(), u.data());
    EXPECT_LT((u.head(nu) + expect).cwiseAbs().maxCoeff(), 1e-13 * (1.0 + expect.cwiseAbs().maxCoeff())) << nu;
    for (int i = nu; i < 18; ++i) EXPECT_EQ(u(i), 0.0) << nu << " " << i;
  }
}

// The payload's push-through sweep (riccati_payload.h) equals the dense recursion on a real
// linearization: same cost-to-go, same step, for 2 and 4 robots.
template <int R>
void PayloadSweepEqualsDense() {
  PayloadSetup<R, 50> s(0.02, 1.0, true);
  s.x_init.template segment<3>(0) += Vec3(0.02, -0.02, 0.01);  // a nonzero initial-state step
  const PayloadProblem<R> pp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(pp), RiccatiStatus::kOk);
  const SqpSettings st;
  ASSERT_EQ(s.sqp->SolveLq(pp, st), RiccatiStatus::kOk);  // the solver's own kernel (push-through)
  auto lq = std::make_unique<std::array<LqStage<12, 6 * R>, 51>>(s.sqp->lq());
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(HasScaledIdentityInputHessian((*lq)[static_cast<std::size_t>(k)])) << k;
  auto dense = std::make_unique<std::array<RiccatiStage<12, 6 * R>, 51>>();
  auto fast = std::make_unique<std::array<PayloadRiccatiStage<12, 6 * R>, 51>>();
  ASSERT_EQ((RiccatiBackward<12, 6 * R>(lq->data(), dense->data(), 50, st.hessian_regularization)), RiccatiStatus::kOk);
  ASSERT_EQ((RiccatiBackwardPayload<12, 6 * R>(lq->data(), fast->data(), 50, st.hessian_regularization)),
            RiccatiStatus::kOk);
  // The sweep over A's nonzero blocks (the solver's, kPayloadTransition) gives exactly the
  // dense-A push-through sweep's numbers (== also equates ±0: a skipped term adds ±0).
  auto blocked = std::make_unique<std::array<PayloadRiccatiStage<12, 6 * R>, 51>>();
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(HasPayloadTransitionPattern((*lq)[static_cast<std::size_t>(k)])) << k;
  ASSERT_EQ((RiccatiBackwardPayload<12, 6 * R, true>(lq->data(), blocked->data(), 50, st.hessian_regularization)),
            RiccatiStatus::kOk);
  for (int k = 0; k <= 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    ASSERT_TRUE(((*blocked)[uk].P.array() == (*fast)[uk].P.array()).all()) << k;
    ASSERT_TRUE(((*blocked)[uk].p.array() == (*fast)[uk].p.array()).all()) << k;
    if (k == 50) continue;
    ASSERT_TRUE(((*blocked)[uk].Z.array() == (*fast)[uk].Z.array()).all()) << k;
    ASSERT_TRUE(((*blocked)[uk].z.array() == (*fast)[uk].z.array()).all()) << k;
  }
  auto not_payload = std::make_unique<LqStage<12, 6 * R>>((*lq)[7]);
  not_payload->A(1, 8) = 1e-3;  // the position row coupled to the attitude: not the pattern
  EXPECT_FALSE(HasPayloadTransitionPattern(*not_payload));
  for (int k : {0, 13, 37, 49}) {
    const auto uk = static_cast<std::size_t>(k);
    const double scale = (*dense)[uk].P.cwiseAbs().maxCoeff();
    EXPECT_LT(((*dense)[uk].P - (*fast)[uk].P).cwiseAbs().maxCoeff(), 1e-10 * scale) << k;
    EXPECT_LT(((*dense)[uk].p - (*fast)[uk].p).cwiseAbs().maxCoeff(), 1e-9 * (1 + (*dense)[uk].p.cwiseAbs().maxCoeff()))
        << k;
  }
  const PayloadState dx0 = s.x_init - s.sqp->x[0];
  std::array<PayloadState, 51> dx;
  std::array<Eigen::Matrix<double, 6 * R, 1>, 50> du;
  ASSERT_EQ((RiccatiForward<12, 6 * R>(lq->data(), dense->data(), 50, dx0, dx.data(), du.data())), RiccatiStatus::kOk);
  double du_max = 0.0;
  for (int k = 0; k < 50; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    du_max = std::max(du_max, du[uk].cwiseAbs().maxCoeff());
    EXPECT_LT((du[uk] - s.sqp->step_u()[uk]).cwiseAbs().maxCoeff(), 1e-9 * (1 + du[uk].cwiseAbs().maxCoeff())) << k;
    EXPECT_LT((dx[uk + 1] - s.sqp->step_x()[uk + 1]).cwiseAbs().maxCoeff(), 1e-10) << k;
  }
  EXPECT_GT(du_max, 1e-6);  // the comparison is of a real step, not of zeros
  // Fewer flops than the dense sweep, and the count grows with R only through BBᵀ.
  EXPECT_LT(s.sqp->RiccatiFlops(), 50 * RiccatiStageFlops(12, 6 * R));
}
TEST(Riccati, PayloadPushThroughSweepEqualsDenseTwoRobots) { PayloadSweepEqualsDense<2>(); }
TEST(Riccati, PayloadPushThroughSweepEqualsDenseFourRobots) { PayloadSweepEqualsDense<4>(); }

TEST(Riccati, PayloadSweepRefusesANonPositiveInputHessian) {
  PayloadSetup<2, 10> s(0.1, 1.0, true);
  const PayloadProblem<2> pp = s.problem();
  ASSERT_EQ(s.sqp->Linearize(pp), RiccatiStatus::kOk);
  auto lq = std::make_unique<std::array<LqStage<12, 12>, 11>>(s.sqp->lq());
  (*lq)[4].R = -Eigen::Matrix<double, 12, 12>::Identity();
  auto rs = std::make_unique<std::array<PayloadRiccatiStage<12, 12>, 11>>();
  EXPECT_EQ((RiccatiBackwardPayload<12, 12>(lq->data(), rs->data(), 10, 1e-8)), RiccatiStatus::kNotPositiveDefinite);
}

TEST(Sqp, NanIsDetectedAndNeverReturned) {
  RobotSetup<20> s(GaitType::kStand, 0.05, 0.0, false);
  const auto x_before = s.sqp->x;
  s.x_init(3) = std::numeric_limits<double>::quiet_NaN();
  const SqpStatus st = s.sqp->Iterate(s.problem(), SqpSettings{});
  EXPECT_EQ(st, SqpStatus::kNanDetected);
  for (int k = 0; k <= 20; ++k) EXPECT_TRUE(s.sqp->x[static_cast<std::size_t>(k)].allFinite());
  EXPECT_EQ((s.sqp->x[5] - x_before[5]).norm(), 0.0);
}

}  // namespace
}  // namespace aclm::planning

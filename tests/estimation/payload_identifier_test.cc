// Payload identification (control/estimation/payload_identifier.h) on synthetic data: a rigid
// body of known mass, CoM offset and inertia moved along a known path, the two hands' wrenches
// from its Newton–Euler equations (with noise), fed at 100 Hz. The identifier must recover the
// parameters the motion excites, keep the others at the model, respect its bounds, restart on a
// break, refuse non-finite samples and not allocate.
#include "aclm/control/estimation/payload_identifier.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "aclm/control/robot_model.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::control::estimation {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

struct Motion {
  double lin_amp = 0.1, lin_hz = 0.7;  // m, Hz per axis (phase-shifted)
  double ang_amp = 0.3, ang_hz = 0.9;  // rad, Hz per ZYX angle (0: no rotation)
};

Vec3 Position(const Motion& m, double t) {
  const double w = 2 * M_PI * m.lin_hz;
  return Vec3(1.0 + 0.3 * t + m.lin_amp * std::sin(w * t), -0.5 + m.lin_amp * std::sin(w * t + 1.0),
              0.8 + m.lin_amp * std::sin(1.3 * w * t + 2.0));
}
Mat3 Rotation(const Motion& m, double t) {
  const double w = 2 * M_PI * m.ang_hz;
  const Vec3 ypr(0.2 + m.ang_amp * std::sin(w * t), m.ang_amp * std::sin(1.1 * w * t + 0.5),
                 m.ang_amp * std::sin(0.8 * w * t + 1.5));
  return YawPitchRollToRotation(ypr);
}

// One sample at t: pose and the hands' wrenches ON the robots (reaction of what they apply).
PayloadIdSample Sample(const PayloadInertia& truth, const Motion& mo, double t, std::mt19937* rng, double fn,
                       double tn) {
  constexpr double h = 1e-4;
  const Vec3 p = Position(mo, t);
  const Vec3 a = (Position(mo, t + h) - 2.0 * p + Position(mo, t - h)) / (h * h);
  const Mat3 R = Rotation(mo, t);
  auto omega_W = [&](double s) {
    const Eigen::AngleAxisd aa(Rotation(mo, s + h) * Rotation(mo, s - h).transpose());
    return Vec3((aa.angle() / (2.0 * h)) * aa.axis());
  };
  const Vec3 w_W = omega_W(t);
  const Vec3 dw_W = (omega_W(t + h) - omega_W(t - h)) / (2.0 * h);
  const Vec3 a_B = R.transpose() * (a + Vec3(0, 0, 9.81));
  const Vec3 w_B = R.transpose() * w_W, dw_B = R.transpose() * dw_W;
  const Vector6d wrench_B = PayloadRegressor(a_B, w_B, dw_B) * PayloadParameterVector(truth);
  const Vec3 f_W = R * wrench_B.head<3>(), n_W = R * wrench_B.tail<3>();
  PayloadIdSample s;
  s.t = t;
  s.robots = 2;
  s.valid = true;
  s.p_W0 = p;
  s.R_W0 = R;
  const std::array<Vec3, 2> handle{Vec3(0.6, 0.05, 0.3), Vec3(-0.6, -0.05, 0.3)};
  Vec3 n_rest = n_W;
  std::normal_distribution<double> nf(0.0, fn), nt(0.0, tn);
  for (int i = 0; i < 2; ++i) {
    s.p_WHand[static_cast<std::size_t>(i)] = p + R * handle[static_cast<std::size_t>(i)];
    n_rest -= (s.p_WHand[static_cast<std::size_t>(i)] - p).cross(0.5 * f_W);
  }
  for (int i = 0; i < 2; ++i) {
    Vector6d on_robot;
    on_robot.head<3>() = -0.5 * f_W + Vec3(nf(*rng), nf(*rng), nf(*rng));
    on_robot.tail<3>() = -0.5 * n_rest + Vec3(nt(*rng), nt(*rng), nt(*rng));
    s.wrench_on_robot_W[static_cast<std::size_t>(i)] = on_robot;
  }
  return s;
}

PayloadInertia Box(double mass) {
  PayloadInertia p;
  p.mass = mass;
  p.inertia_B = mass / 3.0 * Vec3(0.5, 1.2, 1.5).asDiagonal();
  return p;
}

PayloadIdEstimate Feed(PayloadIdentifier* id, const PayloadInertia& truth, const Motion& mo, double t0, double t1,
                      double fn = 2.0, double tn = 0.5) {
  std::mt19937 rng(7);
  PayloadIdEstimate e;
  for (double t = t0; t <= t1 + 1e-9; t += 0.01) (void)id->Update(Sample(truth, mo, t, &rng, fn, tn), &e);
  return e;
}

TEST(PayloadIdentifier, RegressorIsNewtonEulerAboutTheFrameOrigin) {
  // A body whose CoM is off the frame origin, at rest under gravity: f = m g up (the hands
  // hold it), n_O = c × (m g) with the lever c.
  PayloadInertia p = Box(6.0);
  p.com_B = Vec3(0.1, -0.05, 0.02);
  const Vector6d w = PayloadRegressor(Vec3(0, 0, 9.81), Vec3::Zero(), Vec3::Zero()) * PayloadParameterVector(p);
  EXPECT_NEAR((w.head<3>() - Vec3(0, 0, 6.0 * 9.81)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((w.tail<3>() - p.com_B.cross(Vec3(0, 0, 6.0 * 9.81))).norm(), 0.0, 1e-12);
  // Spinning about z at constant rate with the CoM on the axis: no moment about O.
  PayloadInertia q = Box(2.0);
  const Vector6d w2 = PayloadRegressor(Vec3::Zero(), Vec3(0, 0, 3.0), Vec3::Zero()) * PayloadParameterVector(q);
  EXPECT_LT(w2.norm(), 1e-12);
  // Parallel axes round trip.
  const PayloadInertia back = PayloadInertiaFromVector(PayloadParameterVector(p));
  EXPECT_NEAR(back.mass, p.mass, 1e-12);
  EXPECT_LT((back.com_B - p.com_B).norm(), 1e-12);
  EXPECT_LT((back.inertia_B - p.inertia_B).norm(), 1e-12);
}

TEST(PayloadIdentifier, RecoversMassComAndInertiaFromAnExcitingMotion) {
  PayloadInertia truth = Box(9.0);
  truth.com_B = Vec3(0.04, -0.03, 0.02);
  // The model: twice as heavy, twice the inertia, CoM at the origin.
  PayloadInertia model = Box(18.0);
  PayloadIdentifier id(PayloadIdSettings{}, model);
  const PayloadIdEstimate e = Feed(&id, truth, Motion{}, 0.0, 20.0);
  EXPECT_TRUE(e.mass_identified);
  EXPECT_NEAR(e.bounded.mass, 9.0, 0.01 * 9.0);
  EXPECT_LT((e.raw.com_B - truth.com_B).norm(), 0.01);
  for (int j = 0; j < 3; ++j) {
    EXPECT_TRUE(e.inertia_identified[static_cast<std::size_t>(j)]) << "axis " << j;
    EXPECT_NEAR(e.bounded.inertia_B(j, j), truth.inertia_B(j, j), 0.1 * truth.inertia_B(j, j)) << "axis " << j;
  }
  EXPECT_FALSE(e.bounded_hit);
}

TEST(PayloadIdentifier, MassConvergesWithinOneSecondOfHoldingWithNoMotion) {
  // The team standing still: gravity alone identifies the mass; the inertia stays the model's.
  const PayloadInertia truth = Box(9.0);
  const PayloadInertia model = Box(18.0);
  PayloadIdentifier id(PayloadIdSettings{}, model);
  Motion still;
  still.lin_amp = 0.0;
  still.ang_amp = 0.0;
  std::mt19937 rng(3);
  PayloadIdEstimate e;
  double t_within = -1.0;
  for (double t = 0.0; t <= 3.0; t += 0.01) {
    PayloadIdSample s = Sample(truth, still, t, &rng, 2.0, 0.5);
    s.p_W0 = Vec3(0.0, 0.0, 0.8);  // standing: no drift either
    for (auto& p : s.p_WHand) p = p - Position(still, t) + s.p_W0;
    (void)id.Update(s, &e);
    if (t_within < 0.0 && e.mass_identified && std::abs(e.bounded.mass - 9.0) < 0.05 * 9.0) t_within = t;
  }
  ASSERT_GE(t_within, 0.0);
  EXPECT_LT(t_within, 1.0);
  EXPECT_NEAR(e.bounded.mass, 9.0, 0.01 * 9.0);
  for (int j = 0; j < 3; ++j) {
    EXPECT_FALSE(e.inertia_identified[static_cast<std::size_t>(j)]) << "axis " << j;
    EXPECT_DOUBLE_EQ(e.bounded.inertia_B(j, j), model.inertia_B(j, j)) << "axis " << j;
  }
}

TEST(PayloadIdentifier, BoundsHoldAndAreReported) {
  const PayloadInertia truth = Box(60.0);  // ten times the model
  PayloadIdentifier id(PayloadIdSettings{}, Box(6.0));
  const PayloadIdEstimate e = Feed(&id, truth, Motion{}, 0.0, 5.0);
  EXPECT_GT(e.raw.mass, 50.0);
  EXPECT_DOUBLE_EQ(e.bounded.mass, 4.0 * 6.0);
  EXPECT_TRUE(e.bounded_hit);
}

TEST(PayloadIdentifier, ABreakRestartsTheFiltersAndNonFiniteIsRefused) {
  const PayloadInertia truth = Box(9.0);
  PayloadIdentifier id(PayloadIdSettings{}, Box(9.0));
  PayloadIdEstimate e = Feed(&id, truth, Motion{}, 0.0, 2.0);
  const std::int64_t n = e.samples;
  ASSERT_GT(n, 0);
  std::mt19937 rng(1);
  PayloadIdSample s = Sample(truth, Motion{}, 2.01, &rng, 0.0, 0.0);
  s.valid = false;
  EXPECT_EQ(id.Update(s, &e), PayloadIdStatus::kInvalid);
  EXPECT_EQ(e.held_s, 0.0);
  s = Sample(truth, Motion{}, 2.02, &rng, 0.0, 0.0);
  EXPECT_EQ(id.Update(s, &e), PayloadIdStatus::kWarmingUp);
  EXPECT_EQ(e.samples, n);  // the information is kept, only the filters restart
  s.wrench_on_robot_W[1](2) = std::numeric_limits<double>::quiet_NaN();
  s.t = 2.03;
  EXPECT_EQ(id.Update(s, &e), PayloadIdStatus::kNonFinite);
  EXPECT_TRUE(std::isfinite(e.bounded.mass));
  EXPECT_EQ(e.samples, n);
}

TEST(PayloadIdentifier, UpdateDoesNotAllocate) {
  const PayloadInertia truth = Box(9.0);
  PayloadIdentifier id(PayloadIdSettings{}, Box(12.0));
  std::mt19937 rng(5);
  std::vector<PayloadIdSample> samples;
  for (int k = 0; k < 100; ++k) samples.push_back(Sample(truth, Motion{}, 0.01 * k, &rng, 1.0, 0.2));
  PayloadIdEstimate e;
  aclm::testing::AllocGuard guard;
  for (const PayloadIdSample& s : samples) (void)id.Update(s, &e);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_GT(e.samples, 0);
}

}  // namespace
}  // namespace aclm::control::estimation

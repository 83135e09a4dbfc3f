// The state estimator (control/src/estimation/state_estimator.cc) on a fuzzed stream of
// readings. Each input starts from the stand keyframe (Initialize) and is a script of steps:
// a clean reading 2 ms later with small noise, one field made NaN or Inf (joint q, dq, τ; IMU
// quaternion, gyro, accelerometer), a stamp that jumps (gap) or goes back, an invalid IMU or a
// quaternion off the unit sphere, absurd finite values, and a random gait hint.
// Properties:
//   - the estimate handed out by every Update is finite (every field the WBC reads), whatever
//     the status; a non-finite reading is never kOk;
//   - it recovers: after the script, clean readings from the stand pose are accepted (kOk)
//     within 3 of them, with a finite estimate.
#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "aclm/control/estimation/state_estimator.h"
#include "fuzz_bytes.h"
#include "fuzz_check.h"

namespace {

namespace est = ::aclm::control::estimation;
namespace hal = ::aclm::hal;

using ::aclm::fuzz::Bytes;

struct World {
  std::unique_ptr<est::StateEstimator> estimator;
  hal::RobotState stand;  // the stand keyframe at rest, feet loaded (stamp 0)
};

World& TheWorld() {
  static World* w = [] {
    auto* world = new World;
    std::string error;
    auto model = aclm::control::RobotModel::Load(ACLM_FUZZ_ROBOT_MJCF, &error);
    FUZZ_CHECK(model != nullptr, "model %s: %s", ACLM_FUZZ_ROBOT_MJCF, error.c_str());
    const aclm::control::VecQ q = model->stand_qpos();
    hal::RobotState& s = world->stand;
    for (int j = 0; j < hal::kJoints; ++j) s.joints[static_cast<std::size_t>(j)].q = q(7 + j);
    s.imu.valid = true;
    s.imu.quat_wxyz = {q(3), q(4), q(5), q(6)};
    s.imu.accel = {0.0, 0.0, 9.81};
    for (int f = 0; f < hal::kFeet; ++f) s.joints[static_cast<std::size_t>(3 * f + 1)].tau_est = -20.0;  // loaded legs
    world->estimator = std::make_unique<est::StateEstimator>(std::move(model), est::StateEstimatorParams{});
    return world;
  }();
  return *w;
}

bool Finite(const est::StateEstimate& e) {
  bool ok = e.p_WB.allFinite() && e.R_WB.allFinite() && e.ypr.allFinite() && e.v_WB.allFinite() &&
            e.w_B.allFinite() && e.w_WB.allFinite() && e.a_W.allFinite() && e.std_pv.allFinite() &&
            e.p_WH.allFinite() && e.R_WH.allFinite() && e.v_WH.allFinite() && e.w_WH.allFinite() &&
            e.p_WCom.allFinite();
  for (double v : e.quat_WB) ok = ok && std::isfinite(v);
  for (std::size_t f = 0; f < hal::kFeet; ++f) ok = ok && e.p_WF[f].allFinite() && e.f_WF[f].allFinite();
  return ok;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = TheWorld();
  est::StateEstimator& e = *w.estimator;
  hal::RobotState s = w.stand;
  s.stamp_ns = 1'000'000'000;
  FUZZ_CHECK(e.Initialize(s, 0.0, 0.0, 0.04) == est::EstimatorStatus::kOk, "initialisation at the stand pose failed");
  Bytes in(data, size);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  est::StateEstimate out;
  std::int64_t t = s.stamp_ns;  // the reading clock
  for (int step = 0; step < 200 && !in.empty(); ++step) {
    const std::uint8_t op = in.U8();
    est::GaitHint gait;
    bool non_finite = false;
    s = w.stand;
    t += 2'000'000;  // a fresh stamp by default
    s.stamp_ns = t;
    const int j = in.U8() % hal::kJoints;
    auto& js = s.joints[static_cast<std::size_t>(j)];
    switch (op % 8) {
      case 0:
      case 1:  // clean, with noise
        js.q += in.Signed(0.05);
        js.dq = in.Signed(1.0);
        js.tau_est += in.Signed(5.0);
        s.imu.gyro = {in.Signed(0.2), in.Signed(0.2), in.Signed(0.2)};
        break;
      case 2: {  // one non-finite field
        const std::uint8_t which = in.U8();
        const double v = (which & 1) ? nan : ((which & 2) ? inf : -inf);
        switch ((which >> 2) % 6) {
          case 0: js.q = v; break;
          case 1: js.dq = v; break;
          case 2: js.tau_est = v; break;
          case 3: s.imu.quat_wxyz[which % 4] = v; break;
          case 4: s.imu.gyro[which % 3] = v; break;
          default: s.imu.accel[which % 3] = v; break;
        }
        non_finite = true;
        break;
      }
      case 3: {  // stamps: a gap, the same stamp, or back in time
        const std::uint8_t b = in.U8();
        if (b < 85) {
          t += static_cast<std::int64_t>(b) * 10'000'000;  // up to 0.84 s without a reading
          s.stamp_ns = t;
        } else if (b < 170) {
          s.stamp_ns = t - 2'000'000;  // the previous stamp again
        } else {
          s.stamp_ns = t - static_cast<std::int64_t>(b - 170) * 1'000'000;  // back in time
        }
        break;
      }
      case 4: {  // an IMU that says it is invalid, or a quaternion off the unit sphere
        const std::uint8_t b = in.U8();
        if (b & 1) s.imu.valid = false;
        else s.imu.quat_wxyz[b % 4] *= 1.0 + in.Signed(2.0);
        break;
      }
      case 5: {  // absurd but finite
        const double big = std::ldexp(1.0, in.U8() % 60);
        js.q = (op & 0x80) ? big : -big;
        js.dq = in.Signed(big);
        s.imu.accel[in.U8() % 3] = in.Signed(big);
        break;
      }
      case 6:  // a gait schedule
        gait.valid = true;
        for (std::size_t f = 0; f < hal::kFeet; ++f) {
          gait.planned_contact[f] = (in.U8() & 1) != 0;
          gait.phase[f] = in.Signed(1.5);
          if (op & 0x40) gait.terrain_z[f] = in.Signed(2.0);
        }
        break;
      default:  // a twisted trunk: attitude from the IMU far from level
        s.imu.quat_wxyz = {in.Signed(1.0), in.Signed(1.0), in.Signed(1.0), in.Signed(1.0)};
        break;
    }
    const est::EstimatorStatus st = e.Update(s, gait, &out);
    FUZZ_CHECK(Finite(out), "estimate not finite after step %d (op %d, status %s)", step, op % 8, est::ToString(st));
    FUZZ_CHECK(!(non_finite && st == est::EstimatorStatus::kOk), "a non-finite reading was accepted (step %d)", step);
  }
  // Recovery: clean readings from the stand pose, 2 ms apart, after the last accepted stamp.
  int accepted = 0;
  t += 2'000'000;
  for (int k = 0; k < 3 && accepted == 0; ++k, t += 2'000'000) {
    s = w.stand;
    s.stamp_ns = t;
    accepted += e.Update(s, est::GaitHint{}, &out) == est::EstimatorStatus::kOk ? 1 : 0;
  }
  FUZZ_CHECK(accepted > 0, "no clean reading accepted after the script (last fault %s)", est::ToString(e.last_fault()));
  FUZZ_CHECK(Finite(out), "estimate not finite after recovery");
  return 0;
}

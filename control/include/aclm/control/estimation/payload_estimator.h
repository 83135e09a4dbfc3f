#pragma once
// Payload pose and twist from the hands through the rigid grasp (hardware has no payload
// sensor; docs/estimation.md "Payload from the grasp").
//
// Each holding robot i sees its hand at X_WH_i (from its estimated base pose and arm joints:
// StateEstimate::p_WH, R_WH, v_WH, w_WH) and holds the payload with a fixed grasp X_H0_i (the
// payload frame seen from the hand), so it predicts
//   R_W0 = R_WH R_H0,  p_W0 = p_WH + R_WH p_H0,
//   ω_W0 = ω_WH,       v_W0 = v_WH + ω_WH × (R_WH p_H0).
// The estimate averages the holding robots: positions and twists arithmetically, the attitude
// as the chordal L2 mean of the quaternions (signs aligned first, so robots that see the yaw as
// +π and −π agree), and the yaw is unwrapped against the previous estimate (a path may cross ±π).
// The spread (largest distance of a robot's prediction from the mean, and the largest angle)
// is reported: a large spread means a slipped grasp or a bad base estimate.
//
// Allocation-free, no exceptions. Config (the grasps) + state (the yaw history).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

#include "aclm/hal/types.h"

namespace aclm::control::estimation {

// The payload frame seen from a hand: X_H0.
struct GraspOffset {
  Eigen::Vector3d p_H0{0, 0, 0};
  Eigen::Matrix3d R_H0 = Eigen::Matrix3d::Identity();
};

// The nominal grasp from the handle offset in the payload frame (p_PH, handle yaw): the hand
// frame is the handle frame turned by π about its z axis (hand x into the payload, y along the
// bar; the scene builder's convention, docs/simulation.md).
GraspOffset NominalGraspOffset(const Eigen::Vector3d& p_PH, double handle_yaw) noexcept;
// The grasp measured at grasp time from the hand and payload poses: X_H0 = X_WH⁻¹ X_W0.
GraspOffset MeasuredGraspOffset(const Eigen::Vector3d& p_WH, const Eigen::Matrix3d& R_WH,
                                const Eigen::Vector3d& p_W0, const Eigen::Matrix3d& R_W0) noexcept;

struct HandObservation {
  bool holding = false;
  Eigen::Vector3d p_WH{0, 0, 0};
  Eigen::Matrix3d R_WH = Eigen::Matrix3d::Identity();
  Eigen::Vector3d v_WH{0, 0, 0};  // world
  Eigen::Vector3d w_WH{0, 0, 0};  // world
};

struct StateEstimate;
// Robot i's hand as the payload estimator needs it, from its state estimate.
HandObservation HandFromEstimate(const StateEstimate& estimate, bool holding) noexcept;

struct PayloadEstimate {
  Eigen::Vector3d p_W0{0, 0, 0};
  Eigen::Matrix3d R_W0 = Eigen::Matrix3d::Identity();
  std::array<double, 4> quat_W0{1, 0, 0, 0};  // w x y z
  Eigen::Vector3d ypr{0, 0, 0};  // yaw (unwrapped), pitch, roll
  Eigen::Vector3d v_W0{0, 0, 0};
  Eigen::Vector3d w_W0{0, 0, 0};
  int robots_used = 0;
  double position_spread = 0.0;  // m
  double angle_spread = 0.0;     // rad
};

enum class [[nodiscard]] PayloadEstimateStatus : std::int32_t {
  kOk = 0,
  kNoHolder = 1,     // no robot holds the payload: estimate unchanged
  kNonFinite = 2,    // a non-finite observation or result: estimate unchanged
  kInvalidCount = 3, // robots outside 1..kMaxRobots
};

constexpr const char* ToString(PayloadEstimateStatus s) noexcept {
  switch (s) {
    case PayloadEstimateStatus::kOk: return "ok";
    case PayloadEstimateStatus::kNoHolder: return "no holder";
    case PayloadEstimateStatus::kNonFinite: return "non-finite";
    case PayloadEstimateStatus::kInvalidCount: return "invalid count";
  }
  return "unknown";
}

class PayloadEstimator {
 public:
  PayloadEstimator() = default;
  // Setup: the grasp of robot i (robots in handle order).
  void SetGrasp(int robot, const GraspOffset& grasp) noexcept;
  const GraspOffset& grasp(int robot) const noexcept { return grasp_[static_cast<std::size_t>(robot)]; }

  // RT: estimate from the first `robots` observations.
  PayloadEstimateStatus Update(const HandObservation* hands, int robots,
                               PayloadEstimate* out) noexcept;
  const PayloadEstimate& estimate() const noexcept { return est_; }

 private:
  std::array<GraspOffset, hal::kMaxRobots> grasp_{};
  PayloadEstimate est_{};
  bool have_yaw_ = false;
};

}  // namespace aclm::control::estimation

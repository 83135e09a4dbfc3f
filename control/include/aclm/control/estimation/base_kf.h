#pragma once
// Linear Kalman filter of the floating base with contact-aware leg odometry (docs/estimation.md),
// in the style of the MIT Cheetah 3 / legged_control linear estimators:
//
//   state    x = [p_WB (3), v_WB (3), p_WF foot 0..3 (3 each)]          (18), world frame
//   input    a_W = R_WB f_B + g                                          IMU specific force
//   process  p ← p + v dt + ½ a dt²,  v ← v + a dt,  p_WF ← p_WF + u_F dt  (stance feet roll)
// u_F = r (ω_calf × n̂) is the velocity of the centre of a foot sphere of radius r rolling
// without slipping on ground of normal n̂ (0 for a point foot): the foot positions are the sphere
// centres (the model's foot sites), and over a stance the sphere rolls by the calf's pitch
// change, a few centimetres per step that a fixed-foot model would turn into drift.
//
//   measure  p_WF − p_WB = r_F        (12) leg kinematics, r_F = R_WB p_BF
//            −v_WB       = ṙ_F − u_F  (12) foot-centre velocity relative to the trunk; a standing
//                                          foot's centre moves at its rolling velocity u_F
//            p_WF,z      = z_ground,F (4)  ground height under each stance foot (terrain map or
//                                          flat ground); anchors the height, which leg
//                                          odometry alone lets drift (soft-contact rebound)
//
// Contact awareness: each foot carries a stance weight w ∈ [0, 1] (1 = trusted stance, 0 = swing).
// A foot's process noise becomes σ²_stance + (1 − w) σ²_swing and its measurement variances are
// multiplied by 1 + (1 − w) · swing_inflation, so a swing foot's state is free and its rows carry no
// information; at touchdown its large covariance lets the first stance measurement place it.
//
// Orientation is not a state: the IMU's orientation is used as is (it is the attitude estimate of
// the IMU's own filter; on the sim HAL it is exact). The filter takes R_WB from the caller.
//
// Model/data split: BaseKfParams is the constant description, BaseKf holds the mutable state and
// every scratch matrix (fixed size, ≈ 21 KB: hold it on the heap, created once). Predict/Correct
// never allocate, throw or lock.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "aclm/hal/types.h"

namespace aclm::control::estimation {

inline constexpr int kKfStates = 6 + 3 * hal::kFeet;            // 18
inline constexpr int kKfMeasurements = 6 * hal::kFeet + hal::kFeet;  // 28

using KfState = Eigen::Matrix<double, kKfStates, 1>;
using KfCov = Eigen::Matrix<double, kKfStates, kKfStates>;

// Status of every estimator entry point. Stable values (logged, published).
enum class [[nodiscard]] EstimatorStatus : std::int32_t {
  kOk = 0,
  kInvalidInput = 1,    // non-finite input, invalid IMU or dt out of range: estimate unchanged
  kNonFinite = 2,       // the filter produced a non-finite value: previous estimate restored
  kNotInitialized = 3,  // Update() before Initialize()
  kModelFault = 4,      // kinematics failed (non-finite): estimate unchanged
  kStaleInput = 5,      // same time stamp as the previous update: estimate unchanged
};

constexpr const char* ToString(EstimatorStatus s) noexcept {
  switch (s) {
    case EstimatorStatus::kOk: return "ok";
    case EstimatorStatus::kInvalidInput: return "invalid input";
    case EstimatorStatus::kNonFinite: return "non-finite estimate";
    case EstimatorStatus::kNotInitialized: return "not initialized";
    case EstimatorStatus::kModelFault: return "model fault";
    case EstimatorStatus::kStaleInput: return "stale input";
  }
  return "unknown";
}

// Noise values are standard deviations. Defaults and why: docs/estimation.md "Noise values".
struct BaseKfParams {
  double gravity = 9.81;  // m/s², along −z of the world
  // Process noise, continuous-time densities (variance per second = σ²).
  double accel_noise = 0.3;         // m/s² /√Hz on v: IMU accelerometer noise + bias + vibration
  double position_noise = 0.002;    // m /√s on p: integration/model error of p ← v
  double foot_stance_noise = 0.002; // m /√s: stance-foot slip and rolling of the foot sphere
  double foot_swing_noise = 2.0;    // m /√s: a swing foot moves freely
  // Measurement noise.
  double foot_position_noise = 0.003;  // m: encoders, link lengths, foot-sphere rolling
  double foot_velocity_noise = 0.3;    // m/s: encoder-rate noise, impacts, micro-slip (tuned)
  double swing_inflation = 1e4;        // variance multiplier of a swing foot's rows (1 + (1 − w)·this)
  // Slip gate: a standing foot whose implied base velocity −(ṙ_F − u_F) differs from the
  // predicted v_WB by more than this is treated as swinging for the cycle (a foot dragged at
  // lift-off, an impact, a slip). If every standing foot fails, none is gated. 0: off.
  double slip_gate = 0.25;             // m/s
  bool ground_height_measurement = true;  // stance feet at the ground height (LegOdometry)
  double ground_z = 0.04;                 // m: default foot-sphere centre height (flat ground at
                                          // z = 0, foot radius 0.04) when no terrain is given
  double ground_height_noise = 0.01;      // m: terrain map error, contact penetration
  // Initial standard deviations.
  double initial_position_std = 0.01;  // m
  double initial_velocity_std = 0.1;   // m/s
  double initial_foot_std = 0.01;      // m
};

// One cycle's leg-kinematics measurement, world-frame directions (rotated by the IMU's R_WB).
struct LegOdometry {
  LegOdometry() noexcept {  // Eigen vectors are not zeroed by {}: do it here
    for (std::size_t f = 0; f < hal::kFeet; ++f) {
      r_F[f].setZero();
      rdot_F[f].setZero();
      u_F[f].setZero();
    }
  }
  std::array<Eigen::Vector3d, hal::kFeet> r_F{};     // p_WF − p_WB from kinematics, m
  std::array<Eigen::Vector3d, hal::kFeet> rdot_F{};  // d/dt (p_WF − p_WB) if the foot is fixed:
                                                     // ω × r_F + R_WB J_leg q̇_leg, m/s
  std::array<Eigen::Vector3d, hal::kFeet> u_F{};     // rolling velocity of a standing foot's
                                                     // centre, world, m/s (0: point foot)
  std::array<double, hal::kFeet> stance_weight{};    // 0 swing … 1 trusted stance
  // Foot-sphere centre height of a standing foot (ground + foot radius) under each foot, m;
  // NaN: unknown (that foot's height row is not used).
  std::array<double, hal::kFeet> ground_z{0.04, 0.04, 0.04, 0.04};
};

struct BaseKf {
  KfState x = KfState::Zero();  // (18) [p, v, p_F0..3]
  KfCov P = KfCov::Identity();  // (18 × 18)
  bool initialized = false;
  std::array<bool, hal::kFeet> gated{};  // feet the slip gate dropped in the last step
  std::int64_t gated_count = 0;          // foot-cycles dropped by the slip gate, total
  // Scratch (fixed size; never stack temporaries on the hot path).
  Eigen::Matrix<double, kKfMeasurements, 1> innov;       // (28) y − C x
  Eigen::Matrix<double, kKfMeasurements, 1> r_var;       // (28) measurement variances
  Eigen::Matrix<double, kKfMeasurements, kKfMeasurements> S;  // (28 × 28) innovation cov.
  Eigen::Matrix<double, kKfMeasurements, kKfStates> CP;  // (28 × 18) C P, then S⁻¹ C P
  KfCov A, Ptmp;  // (18 × 18) scratch: the covariance reduction Xᵀ X, the transpose of P
  KfState x_saved;
  KfCov P_saved;
};

// Sets x = [p, v, p + r_F] and P from the initial standard deviations.
void InitializeBaseKf(const BaseKfParams& params, const Eigen::Vector3d& p_WB,
                      const Eigen::Vector3d& v_WB, const LegOdometry& legs, BaseKf* kf) noexcept;

// RT: one predict + correct step with world acceleration a_W (gravity included, i.e. R f + g) and
// the leg odometry. On a non-finite result the previous x, P are restored (kNonFinite).
EstimatorStatus StepBaseKf(const BaseKfParams& params, double dt, const Eigen::Vector3d& a_W,
                           const LegOdometry& legs, BaseKf* kf) noexcept;

}  // namespace aclm::control::estimation

#pragma once
// Online identification of the payload's inertial parameters — mass, CoM offset and inertia —
// from the wrenches the robots' hands apply to it and its estimated motion (issue 12 part 4,
// docs/estimation.md "Payload identification").
//
// The payload is one rigid body. In its frame O (the planner's payload frame, whose origin
// the model takes as the CoM) with c the CoM offset, I_O the inertia about O, a' = Rᵀ(a_O − g),
// ω and ω̇ in the body frame, the Newton–Euler equations are linear in
// π = [m, m c (3), I_O (xx, xy, xz, yy, yz, zz)]:
//   f   = m a' + (ω̇× + ω×ω×) m c
//   n_O = −a'× m c + (L(ω̇) + ω× L(ω)) I_O          (L(w) I_O = I_O w)
// with f and n_O the sum of every hand's wrench ON the payload about O, body frame. Each
// sample is one row block Y(a', ω, ω̇) π = w.
//
// Signals: the payload pose (100 Hz, from the grasp) and the hands' wrenches go through the
// same critically damped second-order state-variable filter H(s) = ω_c²/(s + ω_c)², which
// gives a' and ω̇ without differentiating noise twice and keeps regressor and measurement in
// phase. Estimation: recursive least squares in information form with exponential
// forgetting (time constant `forgetting_s`) and a Gaussian prior at the modelled payload that
// never decays, so a direction the motion does not excite (e.g. the inertia about x while the
// team walks straight) stays at the model instead of winding up. Excitation check: a
// parameter is "identified" when its posterior standard deviation is below its threshold;
// the bounds (mass and inertia ratios to the model, CoM radius) are applied to what is
// handed on.
//
// Settings + state; Update() is allocation-free, no exceptions (it runs on the runtime's
// payload-id thread, not an RT loop, but costs ≈ 10 µs and is kept as clean as one).

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "aclm/hal/types.h"

namespace aclm::control::estimation {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// The payload's inertial parameters in its own frame: the CoM offset from the frame's origin
// and the inertia about the CoM.
struct PayloadInertia {
  double mass = 0.0;                                    // kg
  Eigen::Vector3d com_B{0, 0, 0};                       // m
  Eigen::Matrix3d inertia_B = Eigen::Matrix3d::Zero();  // kg·m², about the CoM
};

struct PayloadIdSettings {
  double cutoff_hz = 4.0;          // the state-variable filter's corner (both poles)
  double forgetting_s = 20.0;      // information decays as exp(−t / forgetting_s)
  double force_std = 5.0;          // N, measurement noise per axis (filtered)
  double torque_std = 2.0;         // N·m
  double mass_prior_std = 1.0;     // relative to the modelled mass
  double com_prior_std = 0.05;     // m
  double inertia_prior_std = 1.0;  // relative to the modelled diagonal (off-diagonal: to its mean)
  double mass_ratio_min = 0.25;    // bounds of what is handed on, × the modelled value
  double mass_ratio_max = 4.0;
  double inertia_ratio_min = 0.25;
  double inertia_ratio_max = 4.0;
  double com_max = 0.3;            // m, the CoM offset's radius
  double settle_s = 0.3;           // filter warm-up: samples before this much held time don't count
  double mass_identified_std = 0.02;     // relative posterior σ at which the mass counts as identified
  double inertia_identified_std = 0.2;   // relative posterior σ per diagonal entry
};

// One sample: the payload's estimated pose and every holding robot's hand wrench.
struct PayloadIdSample {
  double t = 0.0;  // s
  int robots = 0;
  // Every robot holds the payload and has a valid wrench estimate. False breaks the filter
  // chain (the next valid sample starts the warm-up again).
  bool valid = false;
  Eigen::Vector3d p_W0{0, 0, 0};
  Eigen::Matrix3d R_W0 = Eigen::Matrix3d::Identity();
  std::array<Eigen::Vector3d, hal::kMaxRobots> p_WHand{};  // the point the wrench is taken about
  std::array<Vector6d, hal::kMaxRobots> wrench_on_robot_W{};  // [f; τ] ON robot i (the payload's reaction), world
};

struct PayloadIdEstimate {
  double t = 0.0;                 // time of the newest sample used
  std::int64_t samples = 0;       // samples in the information so far
  double held_s = 0.0;            // time with valid samples since the last break
  PayloadInertia raw{};           // the least-squares solution, unbounded
  PayloadInertia bounded{};       // what is handed on: bounds applied, unidentified entries at the model
  double mass_std = 0.0;          // kg, posterior
  Eigen::Vector3d inertia_std{0, 0, 0};  // kg·m², posterior, diagonal
  bool mass_identified = false;
  std::array<bool, 3> inertia_identified{false, false, false};
  bool bounded_hit = false;       // a bound changed the raw value
};

enum class [[nodiscard]] PayloadIdStatus : std::int32_t {
  kOk = 0,        // the sample was used
  kWarmingUp = 1, // the filters are settling (the sample fed them only)
  kInvalid = 2,   // not valid: nobody holds, a wrench is missing (the filter chain restarts)
  kNonFinite = 3, // a non-finite number: refused, state unchanged
};

constexpr const char* ToString(PayloadIdStatus s) noexcept {
  switch (s) {
    case PayloadIdStatus::kOk: return "ok";
    case PayloadIdStatus::kWarmingUp: return "warming up";
    case PayloadIdStatus::kInvalid: return "invalid";
    case PayloadIdStatus::kNonFinite: return "non-finite";
  }
  return "unknown";
}

// The regressor row block of one sample (body-frame a' = Rᵀ(a − g), ω, ω̇): Y π = [f; n_O].
Eigen::Matrix<double, 6, 10> PayloadRegressor(const Eigen::Vector3d& a_minus_g_B, const Eigen::Vector3d& w_B,
                                              const Eigen::Vector3d& dw_B) noexcept;
// π of a body (m, CoM offset, inertia about the CoM) and back (parallel axes).
Eigen::Matrix<double, 10, 1> PayloadParameterVector(const PayloadInertia& p) noexcept;
PayloadInertia PayloadInertiaFromVector(const Eigen::Matrix<double, 10, 1>& pi) noexcept;

class PayloadIdentifier {
 public:
  // Setup: `model` is the planner's payload (the prior and the reference of the bounds).
  PayloadIdentifier(const PayloadIdSettings& settings, const PayloadInertia& model);
  void Reset() noexcept;
  PayloadIdStatus Update(const PayloadIdSample& s, PayloadIdEstimate* out) noexcept;
  const PayloadIdEstimate& estimate() const noexcept { return est_; }
  const PayloadIdSettings& settings() const noexcept { return s_; }
  const PayloadInertia& model() const noexcept { return model_; }

 private:
  // One critically damped second-order filter per channel: state (y, ẏ), the last input u.
  template <int K>
  struct Svf {
    Eigen::Matrix<double, K, 1> y = Eigen::Matrix<double, K, 1>::Zero();
    Eigen::Matrix<double, K, 1> dy = Eigen::Matrix<double, K, 1>::Zero();
    Eigen::Matrix<double, K, 1> u = Eigen::Matrix<double, K, 1>::Zero();
  };
  void Solve() noexcept;

  PayloadIdSettings s_;
  PayloadInertia model_;
  Eigen::Matrix<double, 10, 1> prior_;
  Eigen::Matrix<double, 10, 1> prior_info_;  // diagonal of the prior's information
  Eigen::Matrix<double, 10, 10> info_ = Eigen::Matrix<double, 10, 10>::Zero();
  Eigen::Matrix<double, 10, 1> rhs_ = Eigen::Matrix<double, 10, 1>::Zero();
  Svf<3> pos_;
  Svf<3> omega_;
  Svf<6> wrench_;
  bool chain_ = false;  // the filters hold a valid history
  double t_prev_ = 0.0;
  Eigen::Matrix3d R_prev_ = Eigen::Matrix3d::Identity();
  PayloadIdEstimate est_{};
};

}  // namespace aclm::control::estimation

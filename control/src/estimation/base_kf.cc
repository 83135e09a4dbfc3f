#include "aclm/control/estimation/base_kf.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace aclm::control::estimation {

namespace {

constexpr int kP = 0;   // p_WB
constexpr int kV = 3;   // v_WB
constexpr int kF = 6;   // p_WF0 (foot f at kF + 3 f)
constexpr int kRowPos = 0;                   // 3 f: p_WF − p_WB
constexpr int kRowVel = 3 * hal::kFeet;      // 12 + 3 f: −v_WB
constexpr int kRowHeight = 6 * hal::kFeet;   // 24 + f: p_WF,z

// C is sparse (one or two ±1 per row) and data-independent except for which height rows are
// used: it is applied by rows instead of being stored. out = C · M for an (18 × n) M.
template <typename In, typename Out>
void ApplyC(const std::array<bool, hal::kFeet>& height_row, const In& M, Out* out) noexcept {
  for (int f = 0; f < hal::kFeet; ++f) {
    for (int i = 0; i < 3; ++i) {
      out->row(kRowPos + 3 * f + i) = M.row(kF + 3 * f + i) - M.row(kP + i);
      out->row(kRowVel + 3 * f + i) = -M.row(kV + i);
    }
    if (height_row[static_cast<std::size_t>(f)]) {
      out->row(kRowHeight + f) = M.row(kF + 3 * f + 2);
    } else {
      out->row(kRowHeight + f).setZero();
    }
  }
}

// Cholesky factorization S = L Lᵀ in place (L in the lower triangle of S): no copy, no heap.
bool CholeskyInPlace(Eigen::Matrix<double, kKfMeasurements, kKfMeasurements>* S) noexcept {
  Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, kKfMeasurements, kKfMeasurements>>> llt(*S);
  return llt.info() == Eigen::Success;
}

}  // namespace

void InitializeBaseKf(const BaseKfParams& params, const Eigen::Vector3d& p_WB,
                      const Eigen::Vector3d& v_WB, const LegOdometry& legs, BaseKf* kf) noexcept {
  kf->x.segment<3>(kP) = p_WB;
  kf->x.segment<3>(kV) = v_WB;
  for (int f = 0; f < hal::kFeet; ++f) {
    kf->x.segment<3>(kF + 3 * f) = p_WB + legs.r_F[static_cast<std::size_t>(f)];
  }
  kf->P.setZero();
  const double sp = params.initial_position_std, sv = params.initial_velocity_std,
               sf = params.initial_foot_std;
  for (int i = 0; i < 3; ++i) {
    kf->P(kP + i, kP + i) = sp * sp;
    kf->P(kV + i, kV + i) = sv * sv;
  }
  for (int i = kF; i < kKfStates; ++i) kf->P(i, i) = sf * sf + sp * sp;
  // Feet and base share the initial position uncertainty (the feet were placed from p_WB).
  for (int f = 0; f < hal::kFeet; ++f) {
    for (int i = 0; i < 3; ++i) {
      kf->P(kP + i, kF + 3 * f + i) = sp * sp;
      kf->P(kF + 3 * f + i, kP + i) = sp * sp;
      for (int g = 0; g < hal::kFeet; ++g) {
        if (g != f) kf->P(kF + 3 * f + i, kF + 3 * g + i) = sp * sp;
      }
    }
  }
  kf->initialized = true;
}

EstimatorStatus StepBaseKf(const BaseKfParams& params, double dt, const Eigen::Vector3d& a_W,
                           const LegOdometry& legs, BaseKf* kf) noexcept {
  if (!kf->initialized) return EstimatorStatus::kNotInitialized;
  if (!(dt > 0.0) || !std::isfinite(dt) || !a_W.allFinite()) return EstimatorStatus::kInvalidInput;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    if (!legs.r_F[fi].allFinite() || !legs.rdot_F[fi].allFinite() ||
        !std::isfinite(legs.stance_weight[fi]) || std::isinf(legs.ground_z[fi]) ||
        !legs.u_F[fi].allFinite()) {
      return EstimatorStatus::kInvalidInput;
    }
  }
  kf->x_saved = kf->x;
  kf->P_saved = kf->P;

  // ---- predict: x ← A x + B a,  P ← A P Aᵀ + Q -------------------------------------------
  kf->x.segment<3>(kP) += dt * kf->x.segment<3>(kV) + (0.5 * dt * dt) * a_W;
  kf->x.segment<3>(kV) += dt * a_W;
  for (int f = 0; f < hal::kFeet; ++f) {
    if (legs.stance_weight[static_cast<std::size_t>(f)] > 0.0) {
      kf->x.segment<3>(kF + 3 * f) += dt * legs.u_F[static_cast<std::size_t>(f)];
    }
  }
  // A = I + dt E (E maps v into p): A P Aᵀ = P + dt (E P + P Eᵀ) + dt² E P Eᵀ, done by blocks.
  kf->Ptmp = kf->P;
  kf->P.middleRows<3>(kP) += dt * kf->Ptmp.middleRows<3>(kV);
  kf->Ptmp = kf->P;
  kf->P.middleCols<3>(kP) += dt * kf->Ptmp.middleCols<3>(kV);
  const double q_a = params.accel_noise * params.accel_noise * dt;
  const double q_p = params.position_noise * params.position_noise * dt;
  for (int i = 0; i < 3; ++i) {
    kf->P(kP + i, kP + i) += q_p + q_a * dt * dt / 3.0;
    kf->P(kP + i, kV + i) += q_a * dt / 2.0;
    kf->P(kV + i, kP + i) += q_a * dt / 2.0;
    kf->P(kV + i, kV + i) += q_a;
  }
  for (int f = 0; f < hal::kFeet; ++f) {
    const double w = std::clamp(legs.stance_weight[static_cast<std::size_t>(f)], 0.0, 1.0);
    const double q_f = (params.foot_stance_noise * params.foot_stance_noise +
                        (1.0 - w) * params.foot_swing_noise * params.foot_swing_noise) *
                       dt;
    for (int i = 0; i < 3; ++i) kf->P(kF + 3 * f + i, kF + 3 * f + i) += q_f;
  }

  // ---- slip gate ----------------------------------------------------------------------------
  std::array<double, hal::kFeet> weight{};
  int standing = 0, passing = 0;
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    weight[fi] = std::clamp(legs.stance_weight[fi], 0.0, 1.0);
    kf->gated[fi] = false;
    if (weight[fi] <= 0.0 || params.slip_gate <= 0.0) continue;
    ++standing;
    const double mismatch = (legs.rdot_F[fi] - legs.u_F[fi] + kf->x.segment<3>(kV)).norm();
    kf->gated[fi] = mismatch > params.slip_gate;
    if (!kf->gated[fi]) ++passing;
  }
  if (passing == 0 && standing > 0) kf->gated.fill(false);
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    if (kf->gated[f]) {
      weight[f] = 0.0;
      ++kf->gated_count;
    }
  }

  // ---- correct ----------------------------------------------------------------------------
  const double vp = params.foot_position_noise * params.foot_position_noise;
  const double vv = params.foot_velocity_noise * params.foot_velocity_noise;
  const double vh = params.ground_height_noise * params.ground_height_noise;
  std::array<bool, hal::kFeet> height_row{};
  for (int f = 0; f < hal::kFeet; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    const double w = weight[fi];
    const double inflate = 1.0 + (1.0 - w) * params.swing_inflation;
    // Innovations y − C x, row block by row block.
    kf->innov.segment<3>(kRowPos + 3 * f) =
        legs.r_F[fi] - (kf->x.segment<3>(kF + 3 * f) - kf->x.segment<3>(kP));
    kf->innov.segment<3>(kRowVel + 3 * f) = legs.rdot_F[fi] - legs.u_F[fi] + kf->x.segment<3>(kV);
    kf->r_var.segment<3>(kRowPos + 3 * f).setConstant(vp * inflate);
    kf->r_var.segment<3>(kRowVel + 3 * f).setConstant(vv * inflate);
    // Only feet that stand are at the ground height (a swing foot's row is dropped entirely).
    height_row[fi] = params.ground_height_measurement && w > 0.0 && !std::isnan(legs.ground_z[fi]);
    kf->innov(kRowHeight + f) = height_row[fi] ? legs.ground_z[fi] - kf->x(kF + 3 * f + 2) : 0.0;
    kf->r_var(kRowHeight + f) = height_row[fi] ? vh * inflate : 1.0;
  }
  ApplyC(height_row, kf->P, &kf->CP);                 // C P
  ApplyC(height_row, kf->CP.transpose(), &kf->S);     // C (C P)ᵀ = C P Cᵀ
  kf->S.diagonal() += kf->r_var;
  // S = L Lᵀ in place. With X = L⁻¹ C P and e = L⁻¹ innov:
  //   P ← P − (C P)ᵀ S⁻¹ (C P) = P − Xᵀ X,   x ← x + (C P)ᵀ S⁻¹ innov = x + Xᵀ e.
  if (!CholeskyInPlace(&kf->S)) {
    kf->x = kf->x_saved;
    kf->P = kf->P_saved;
    return EstimatorStatus::kNonFinite;
  }
  Eigen::Matrix<double, kKfMeasurements, kKfStates>& X = kf->CP;  // C P, overwritten by L⁻¹ C P
  kf->S.triangularView<Eigen::Lower>().solveInPlace(X);
  kf->A.noalias() = X.transpose() * X;
  kf->S.triangularView<Eigen::Lower>().solveInPlace(kf->innov);
  kf->x.noalias() += X.transpose() * kf->innov;
  kf->P -= kf->A;
  kf->Ptmp = kf->P.transpose();
  kf->P = 0.5 * (kf->P + kf->Ptmp);

  if (!kf->x.allFinite() || !kf->P.allFinite()) {
    kf->x = kf->x_saved;
    kf->P = kf->P_saved;
    return EstimatorStatus::kNonFinite;
  }
  return EstimatorStatus::kOk;
}

}  // namespace aclm::control::estimation

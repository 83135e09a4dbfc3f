#include "aclm/control/estimation/contact_detector.h"

#include <algorithm>
#include <cmath>

namespace aclm::control::estimation {

namespace {
constexpr double kInvSqrt2 = 0.70710678118654752440;

double Clamp(double p, double floor) noexcept { return std::clamp(p, floor, 1.0 - floor); }
double LogOdds(double p) noexcept { return std::log(p / (1.0 - p)); }
}  // namespace

double ContactDetector::GaitProbability(bool planned_contact, double phase, double sigma) noexcept {
  const double ph = std::clamp(phase, 0.0, 1.0);
  const double s = std::max(sigma, 1e-6);
  // Mass of a stance segment seen through Gaussian edges at both ends: 1 in the middle, ½ at
  // the ends (where the schedule's touchdown/lift-off instant may be early or late).
  const double in_segment =
      0.5 * (std::erf(ph * kInvSqrt2 / s) + std::erf((1.0 - ph) * kInvSqrt2 / s));
  return planned_contact ? in_segment : 1.0 - in_segment;
}

double ContactDetector::HeightProbability(double height, double mu, double sigma) noexcept {
  return std::min(0.5, 0.5 * std::erfc((height - mu) * kInvSqrt2 / std::max(sigma, 1e-9)));
}

double ContactDetector::ForceProbability(double force_n, double mu, double sigma) noexcept {
  return 0.5 * std::erfc((mu - force_n) * kInvSqrt2 / std::max(sigma, 1e-9));
}

void ContactDetector::Reset(const std::array<double, hal::kFeet>& foot_z, double force_n0) noexcept {
  est_ = ContactEstimate{};
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    est_.contact[f] = true;
    est_.probability[f] = 1.0;
    est_.ground_z[f] = foot_z[f];
    est_.force_n[f] = force_n0;
  }
  pending_.fill(0);
  have_filter_ = true;
}

bool ContactDetector::Update(const ContactCues& cues, const GaitHint& gait, double dt,
                             ContactEstimate* out) noexcept {
  if (!(dt > 0.0) || !std::isfinite(dt)) return false;
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    if (!std::isfinite(cues.foot_z[f]) || !std::isfinite(cues.force_n[f]) || std::isinf(cues.ground_z[f]) ||
        (gait.valid && !std::isfinite(gait.phase[f]))) {
      return false;
    }
  }
  if (!have_filter_) Reset(cues.foot_z, cues.force_n[0]);
  const ContactParams& p = params_;
  const double alpha = p.force_filter_tau > 0.0 ? dt / (dt + p.force_filter_tau) : 1.0;
  for (std::size_t f = 0; f < hal::kFeet; ++f) {
    est_.force_n[f] += alpha * (cues.force_n[f] - est_.force_n[f]);
    // The height cue against the map's ground where it is known: the memory of the last stance
    // is wrong for a foot that steps up (a slope, a step), and it is only refreshed while in
    // contact — a foot that stepped 5 cm up was "in the air" for good (docs/terrain-physics.md).
    if (!std::isnan(cues.ground_z[f])) est_.ground_z[f] = cues.ground_z[f];
    est_.height[f] = cues.foot_z[f] - est_.ground_z[f];
    double log_odds = 0.0;
    est_.p_gait[f] = 0.5;
    if (p.use_gait && gait.valid) {
      est_.p_gait[f] =
          Clamp(GaitProbability(gait.planned_contact[f], gait.phase[f], p.gait_sigma), p.gait_floor);
      log_odds += LogOdds(est_.p_gait[f]);
    }
    est_.p_height[f] = Clamp(HeightProbability(est_.height[f], p.height_mu, p.height_sigma), p.height_floor);
    if (p.use_height) log_odds += LogOdds(est_.p_height[f]);
    est_.p_force[f] = Clamp(ForceProbability(est_.force_n[f], p.force_mu, p.force_sigma), p.force_floor);
    if (p.use_force) log_odds += LogOdds(est_.p_force[f]);
    est_.probability[f] = 1.0 / (1.0 + std::exp(-log_odds));

    // Hysteresis with dwell: the flag flips only after min_dwell cycles beyond the threshold.
    const bool want_flip = est_.contact[f] ? est_.probability[f] < p.off_threshold
                                           : est_.probability[f] > p.on_threshold;
    pending_[f] = want_flip ? pending_[f] + 1 : 0;
    if (pending_[f] >= std::max(p.min_dwell, 1)) {
      est_.contact[f] = !est_.contact[f];
      pending_[f] = 0;
    }
    // The ground reference follows the foot while it confidently stands (not on a marginal
    // contact, which would let a lifting foot drag its own reference up).
    if (std::isnan(cues.ground_z[f]) && est_.contact[f] && est_.probability[f] > p.on_threshold) {
      est_.ground_z[f] = cues.foot_z[f];
    }
  }
  if (out != nullptr) *out = est_;
  return true;
}

}  // namespace aclm::control::estimation

#pragma once
// Probabilistic contact detection for a robot without foot contact sensors (the B1), in the
// spirit of Bledt et al., "Contact Model Fusion for Event-Based Locomotion" (IROS 2018):
// three independent cues per foot, each a probability of contact, fused as a naive-Bayes
// product of likelihood ratios (a sum of log-odds), then debounced by hysteresis.
//
//   gait     P(c | planned mode, phase): the schedule says stance or swing; near the ends of a
//            segment (early/late touchdown or lift-off) it is uncertain (Gaussian edges in phase)
//   height   P(c | foot height above that foot's ground reference): low when the foot is high,
//            neutral (½) near the ground, where a hovering foot and a standing one look alike
//   force    P(c | estimated normal ground force): from J_legᵀ f = M q̈ + h − τ on the leg rows
//
// Each cue is clamped away from 0 and 1 (its floor) so that no single cue is absolute. The fused
// probability switches the contact flag on above on_threshold and off below off_threshold, each
// only after it has held for min_dwell cycles. The ground reference of a foot follows the
// foot's height while it is in contact (so steps and slopes re-reference at each touchdown).
// The fused probability also gives the Kalman filter its stance weight.
//
// Allocation-free, no exceptions. Config + State (STYLE.md): ContactParams / ContactDetector.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>

#include "aclm/hal/types.h"

namespace aclm::control::estimation {

struct ContactParams {
  // Gait cue: Gaussian edges of width gait_sigma (in phase units) at both ends of a segment.
  // The schedule is a prior, never certain: kept within [gait_floor, 1 − gait_floor].
  double gait_sigma = 0.05;
  double gait_floor = 0.1;
  // Height cue, one-sided: a foot well above its ground reference is not in contact, but a
  // foot at ground height may be hovering or touching lightly (the cue is then neutral):
  // P = min(½, ½ erfc((h − height_mu) / (√2 height_sigma))), at least height_floor.
  double height_mu = 0.015;
  double height_sigma = 0.01;
  double height_floor = 0.02;
  // Force cue: P = ½ erfc((force_mu − f_n) / (√2 force_sigma)); f_n the normal force, N.
  double force_mu = 30.0;
  double force_sigma = 15.0;
  double force_floor = 0.02;
  double force_filter_tau = 0.002;  // s, first-order low-pass on the estimated force
  // Hysteresis.
  double on_threshold = 0.6;
  double off_threshold = 0.4;
  int min_dwell = 2;  // cycles a crossing must hold before the flag flips
  // Which cues are fused (for ablation and for robots with fewer signals).
  bool use_gait = true;
  bool use_height = true;
  bool use_force = true;
};

// Planned contact schedule for this instant (from the plan's mode sequence and gait clock).
// phase: progress in [0, 1] through the current planned stance or swing segment of the foot.
struct GaitHint {
  bool valid = false;  // false: no schedule (standing, recovery): the gait cue is not used
  std::array<bool, hal::kFeet> planned_contact{true, true, true, true};
  std::array<double, hal::kFeet> phase{};
  // Terrain height under each foot (the planner's height map at the foothold), m; NaN: not
  // known, the estimator's flat-ground default is used. Independent of `valid`.
  std::array<double, hal::kFeet> terrain_z{kNoTerrain, kNoTerrain, kNoTerrain, kNoTerrain};
  static constexpr double kNoTerrain = std::numeric_limits<double>::quiet_NaN();
};

struct ContactCues {
  std::array<double, hal::kFeet> foot_z{};   // foot (sphere centre) height, world, m
  std::array<double, hal::kFeet> force_n{};  // estimated normal ground force on the foot, N
  // Foot-centre height when standing on the terrain under the foot (map height + foot radius),
  // m; NaN: no map, the detector's own memory (the foot's height at its last stance) is used.
  std::array<double, hal::kFeet> ground_z{kNoGround, kNoGround, kNoGround, kNoGround};
  static constexpr double kNoGround = std::numeric_limits<double>::quiet_NaN();
};

struct ContactEstimate {
  std::array<bool, hal::kFeet> contact{};
  std::array<double, hal::kFeet> probability{};  // fused
  std::array<double, hal::kFeet> p_gait{}, p_height{}, p_force{};
  std::array<double, hal::kFeet> height{};    // above the foot's ground reference, m
  std::array<double, hal::kFeet> force_n{};   // filtered normal force, N
  std::array<double, hal::kFeet> ground_z{};  // ground references, m
};

class ContactDetector {
 public:
  explicit ContactDetector(const ContactParams& params) noexcept : params_(params) {}

  // All feet in contact at the given heights (their ground references), force filter at f0.
  void Reset(const std::array<double, hal::kFeet>& foot_z, double force_n0) noexcept;

  // RT: one cycle. dt > 0 in s. Non-finite cues leave the state unchanged and return false.
  [[nodiscard]] bool Update(const ContactCues& cues, const GaitHint& gait, double dt,
                            ContactEstimate* out) noexcept;

  const ContactParams& params() const noexcept { return params_; }
  ContactParams& mutable_params() noexcept { return params_; }
  const ContactEstimate& estimate() const noexcept { return est_; }

  // The single cues (public for tests and plots).
  static double GaitProbability(bool planned_contact, double phase, double sigma) noexcept;
  static double HeightProbability(double height, double mu, double sigma) noexcept;
  static double ForceProbability(double force_n, double mu, double sigma) noexcept;

 private:
  ContactParams params_;
  ContactEstimate est_{};
  std::array<int, hal::kFeet> pending_{};  // cycles the fused value has disagreed with the flag
  bool have_filter_ = false;
};

// Binary classification score of contact flags against ground truth (tests, logs).
struct ContactScore {
  std::int64_t tp = 0, fp = 0, fn = 0, tn = 0;
  void Add(bool estimated, bool truth) noexcept {
    if (estimated && truth) ++tp;
    else if (estimated && !truth) ++fp;
    else if (!estimated && truth) ++fn;
    else ++tn;
  }
  double Precision() const noexcept { return tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 1.0; }
  double Recall() const noexcept { return tp + fn > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 1.0; }
  double F1() const noexcept {
    const double p = Precision(), r = Recall();
    return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
  }
};

}  // namespace aclm::control::estimation

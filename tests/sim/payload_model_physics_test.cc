// The paper's robustness and ablation study in MuJoCo (issue 12 parts 2 and 3), short
// lockstep runs of the team runtime (distributed MPC, WBC, estimator in the loop, the
// documented sensor noise) on the robustness task two-robots-turn-box (6.5 m with a sharp 90°
// turn): the cargo box at 9 kg with the planner's and WBC's payload model 30 % too heavy
// survives, and 100 % too heavy faults (the negative control: the error reaches the
// controllers); with the handle torques disabled ([wrench] mode force) the payload tilts about
// its alignment axis at the corner by several times what the full wrench allows. The whole
// studies run in `aclm experiment robustness` / `aclm experiment ablation`
// (docs/results/robustness.md, ablation.md). Each case stays under two minutes on the 2-core
// CI machine.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

const char* kScenario = "two-robots-turn-box";

std::string SourceDir() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? s : ".";
}

RunOptions Options(double duration) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.scenario = kScenario;
  o.duration = duration;
  o.config_dirs = {SourceDir() + "/firmware/config"};
  o.telemetry = false;
  o.quiet = true;
  o.noise = 1.0;  // the documented sensor noise (docs/simulation.md)
  o.seed = 1;
  return o;
}

bool Faulted(const RunResult& r, std::string* why) {
  for (const Transition& t : r.transitions) {
    if (t.to == Mode::kFault) {
      *why = "robot " + std::to_string(int(t.robot)) + " at " + std::to_string(t.t_ns * 1e-9) + " s: " + ToString(t.why);
      return true;
    }
  }
  return false;
}

// Bounds of the terrain tests (payload vs plan) and the progress of the first leg.
constexpr double kTrackPosMax = 0.03;              // m
constexpr double kTrackAngMax = 2.0 * M_PI / 180;  // rad
constexpr double kMass = 9.0;                      // kg: the heaviest of the study that the team carries

// A 14 s run of the task carried through the first leg and the corner: no fault, every robot
// still carrying without a WBC fallback, the payload most of the way to the corner (3.25, 0),
// which the reference reaches at about 13 s, and tracking inside the terrain tests' bounds.
void ExpectCarriedThroughTheCorner(const RunResult& r) {
  std::string why;
  EXPECT_FALSE(Faulted(r, &why)) << why;
  for (int i = 0; i < r.robots; ++i) {
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << "robot " << i;
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].wbc_fallbacks, 0) << "robot " << i;
  }
  EXPECT_GE(r.payload_final[0], 2.8) << "payload at (" << r.payload_final[0] << ", " << r.payload_final[1] << ")";
  EXPECT_LE(r.payload_track_pos_max, kTrackPosMax);
  EXPECT_LE(r.payload_track_ang_max, kTrackAngMax);
}

// 9 kg, model 30 % heavy, through the first leg and the corner (14 s). Measured (seed 1, the
// whole 30 s run in aclm experiment robustness): no fault, tracking well inside the bounds.
TEST(PayloadModelError, ThirtyPercentMassErrorIsSurvived) {
  RunOptions o = Options(14.0);
  o.payload_mass = kMass;
  o.model_error_mass = 0.3;
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ExpectCarriedThroughTheCorner(r);
}

// The negative control: the same payload with the model 100 % heavy faults within 3 s
// (measured: robot 1's wrist arm_4 past its limit at 1.02 s, the arms pushed up by the
// double weight feed-forward). A model error that did not reach the controllers would pass.
TEST(PayloadModelError, HundredPercentMassErrorFaults) {
  RunOptions o = Options(3.0);
  o.payload_mass = kMass;
  o.model_error_mass = 1.0;
  RunResult r;
  (void)RunTeam(o, &r);
  std::string why;
  EXPECT_TRUE(Faulted(r, &why)) << "no fault with the model 100 % heavy";
}

// Payload identification (issue 12 part 4, docs/estimation.md "Payload identification"):
// 9 kg with the model 50 % heavy faults without it (measured: robot 1 lf_calf past its limit
// at 2.37 s, seed 1) and is carried through the corner with it, the mass estimate from the
// hands' wrenches within 5 % of the true 9 kg 5 s after its first sample. The negative control
// comes first: if the error stopped reaching the controllers, the positive test alone would
// prove nothing.
TEST(PayloadIdentification, FiftyPercentMassErrorFaultsWithoutIt) {
  RunOptions o = Options(4.0);
  o.payload_mass = kMass;
  o.model_error_mass = 0.5;
  RunResult r;
  (void)RunTeam(o, &r);
  std::string why;
  EXPECT_TRUE(Faulted(r, &why)) << "no fault with the model 50 % heavy and no identification";
  EXPECT_FALSE(r.identification.enabled);
}

TEST(PayloadIdentification, FiftyPercentMassErrorIsSurvivedWithItAndTheMassConverges) {
  RunOptions o = Options(14.0);
  o.payload_mass = kMass;
  o.model_error_mass = 0.5;
  o.identify_payload = true;
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ExpectCarriedThroughTheCorner(r);
  const PayloadIdReport& q = r.identification;
  ASSERT_TRUE(q.enabled);
  EXPECT_DOUBLE_EQ(q.model_mass, 1.5 * kMass);
  EXPECT_DOUBLE_EQ(q.true_mass, kMass);
  ASSERT_TRUE(q.have_report) << "no estimate 5 s after the first sample";
  EXPECT_NEAR(q.mass_at_report, kMass, 0.05 * kMass);
  EXPECT_TRUE(q.mass_identified);
  EXPECT_NEAR(q.mass, kMass, 0.05 * kMass);
  // Identified before the team starts to walk (the carry begins at 0.51 s): the planner never
  // walks with the wrong mass for long.
  EXPECT_GE(q.identified_t, 0.0);
  EXPECT_LT(q.identified_t, 1.0);
  EXPECT_GT(q.applied, 0);
  EXPECT_EQ(q.refused, 0);
  // The input itself: each hand's force from its arm's joint torques against the force the
  // grasp weld transmits in MuJoCo (measured on the 30 s run at +100 %: mean 0.75-0.85 N on a
  // 44 N share, transients to 14 N).
  for (int i = 0; i < r.robots; ++i) {
    const RobotSummary& s = r.robot[static_cast<std::size_t>(i)];
    EXPECT_GT(s.hand_force_samples, 5000) << "robot " << i;
    EXPECT_LT(s.hand_force_err_mean, 2.0) << "robot " << i;
  }
}

// The payload's largest tilt sqrt(roll² + pitch²) (rad) in the run's CSV log.
double MaxTilt(const std::string& log) {
  std::ifstream in(log);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) head.push_back(c);
  int c_roll = -1, c_pitch = -1;
  for (std::size_t k = 0; k < head.size(); ++k) {
    if (head[k] == "payload_roll") c_roll = static_cast<int>(k);
    if (head[k] == "payload_pitch") c_pitch = static_cast<int>(k);
  }
  EXPECT_GE(c_roll, 0) << log;
  EXPECT_GE(c_pitch, 0) << log;
  double max = 0.0;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    double roll = NAN, pitch = NAN;
    int k = 0;
    for (std::string c; std::getline(ls, c, ','); ++k) {
      if (k == c_roll) roll = std::strtod(c.c_str(), nullptr);
      if (k == c_pitch) pitch = std::strtod(c.c_str(), nullptr);
    }
    if (std::isfinite(roll) && std::isfinite(pitch)) max = std::max(max, std::hypot(roll, pitch));
  }
  return max;
}

double RunMode(const std::string& mode, const std::string& log) {
  RunOptions o = Options(14.0);
  o.wrench_mode = mode;
  o.log = log;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitOk) << mode;
  std::string why;
  EXPECT_FALSE(Faulted(r, &why)) << mode << ": " << why;
  return MaxTilt(log);
}

// Force only vs full wrench, the cargo box (3 kg) through the corner at about 12 s, where
// the reference comes to rest and turns: measured on seed 1 (aclm experiment ablation, the
// whole 30 s run) full 0.25°, force 2.0° (at 12.3 s, a roll about the box's x axis, the
// axis through both handles, which handle forces cannot turn), torque_x 0.24°. The test asks
// for force ≥ 4 × full (measured 7.9 ×) and full ≤ 0.5°.
TEST(WrenchAblation, ForceOnlyTiltsThePayloadFarMoreThanTheFullWrench) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "aclm_wrench_ablation_test";
  std::filesystem::create_directories(dir);
  const double full = RunMode("full", (dir / "full.csv").string());
  const double force = RunMode("force", (dir / "force.csv").string());
  std::printf("max payload tilt: full %.3f deg, force %.3f deg\n", full * 180 / M_PI, force * 180 / M_PI);
  EXPECT_LE(full, 0.5 * M_PI / 180);
  EXPECT_GE(force, 4.0 * full);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace aclm::firmware

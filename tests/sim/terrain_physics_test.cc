// The team carries its payload over the paper's terrains in MuJoCo (issue: terrains in
// physics): short lockstep runs of `aclm run` (distributed MPC, WBC, estimator in the loop,
// the documented sensor noise) on the gap, the slope, the steps with four robots and the
// annular platform and the narrow turn. Each asserts that no robot faults or is damped, that the payload makes
// progress along its reference at the planned speed, the payload tracking error against the
// plan, the joint-limit margin, and zero WBC fallbacks. Each run is sized to stay under two
// minutes on the 2-core CI machine; the whole scenarios run in `aclm experiment terrains`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? s : ".";
}

struct TerrainCase {
  const char* scenario;
  double duration;      // s of run time
  double min_progress;  // m the payload must have moved from its start by then (chord)
  int seed = 1;
};

// Bounds: the payload tracking targets against the plan, 0.03 m and 2° (the whole
// rotation between planned and simulated orientation), and the estimator's position error
// (its drift on the slope was the cause of the slope's fault: docs/terrain-physics.md).
constexpr double kTrackPosMax = 0.03;              // m, payload vs plan
constexpr double kTrackAngMax = 2.0 * M_PI / 180;  // rad
constexpr double kEstimateErrMax = 0.05;           // m, each robot's trunk estimate vs truth
constexpr double kJointMarginMin = 0.0;            // rad: never past a joint limit while carrying

void RunCase(const TerrainCase& c) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.scenario = c.scenario;
  o.duration = c.duration;
  o.config_dirs = {SourceDir() + "/firmware/config"};
  o.telemetry = false;
  o.quiet = true;
  o.noise = 1.0;  // the documented sensor noise (docs/simulation.md)
  o.seed = c.seed;
  RunResult r;
  const int rc = RunTeam(o, &r);
  ASSERT_EQ(rc, kExitOk) << c.scenario;
  for (const Transition& t : r.transitions) {
    EXPECT_NE(t.to, Mode::kFault) << c.scenario << ": robot " << int(t.robot) << " at " << t.t_ns * 1e-9 << " s: "
                                  << ToString(t.why);
    if (t.from == Mode::kCarry) {
      EXPECT_NE(t.to, Mode::kDamping) << c.scenario << ": robot " << int(t.robot) << " damped at " << t.t_ns * 1e-9
                                      << " s: " << ToString(t.why);
    }
  }
  for (int i = 0; i < r.robots; ++i) {
    const RobotSummary& s = r.robot[static_cast<std::size_t>(i)];
    EXPECT_EQ(s.final_mode, Mode::kCarry) << c.scenario << ": robot " << i;
    EXPECT_EQ(s.wbc_fallbacks, 0) << c.scenario << ": robot " << i;
    EXPECT_EQ(s.nan_commands, 0) << c.scenario << ": robot " << i;
    EXPECT_LE(s.est_pos_err_max, kEstimateErrMax) << c.scenario << ": robot " << i;
  }
  // Progress: the payload moved at least min_progress (straight line) from its start.
  ResolvedScenario sc = ResolveScenario(ConfigSearchPath::ForThisProcess(o.config_dirs), c.scenario);
  const auto& p0 = sc.scenario.start_position;
  const double moved = std::hypot(r.payload_final[0] - p0[0], r.payload_final[1] - p0[1]);
  EXPECT_GE(moved, c.min_progress) << c.scenario << ": payload ended at (" << r.payload_final[0] << ", "
                                   << r.payload_final[1] << ")";
  EXPECT_LE(r.payload_track_pos_max, kTrackPosMax) << c.scenario;
  EXPECT_LE(r.payload_track_ang_max, kTrackAngMax) << c.scenario;
  EXPECT_GE(r.joint_margin_min, kJointMarginMin) << c.scenario;
  EXPECT_GT(r.payload_track_pos_max, 0.0) << c.scenario << ": no tracking samples";  // the statistic ran
}

// The reference leaves its start pose about 1.5 s into a run (stand-up, one trot cycle in
// place) and moves at the scenario's 0.3 m/s (ramped): min_progress ≈ 0.8 × 0.3 m/s × the
// walking time.
TEST(TerrainPhysics, TwoRobotsCrossTheGap) { RunCase({"two-robots-gap-box", 12.0, 2.2}); }
// Around the ring (radius 4 m): 2.5 m of arc is a 2.4 m chord. (Faulted at 0.57 s until the
// MPC source put the measured yaw on the reference's branch: docs/terrain-physics.md.)
TEST(TerrainPhysics, TwoRobotsCircleTheAnnularPlatform) { RunCase({"two-robots-annular-circle-box", 12.0, 2.0}); }
// Up the 10° ramp to the plateau (failed with a joint-limit fault at ≈ 6.5 s until the
// estimator's contact detector used the map's ground and the scene stopped soft-contact
// creep; then the rear elbow at the ramp's foot, until the payload followed its tilt
// reference: docs/terrain-physics.md causes 9–10). 14 s: past the ramp's foot at ≈ 11.8 s.
TEST(TerrainPhysics, TwoRobotsClimbTheSlope) { RunCase({"two-robots-slope-box", 14.0, 2.6}); }
// Four robots and the stretcher up the steps (faulted at 10.4 s, robot 1's arm_4, before;
// then 1–7 WBC fallbacks at touchdowns on the steps: the HQP's active set cycled at a
// degenerate vertex until the ratio test skipped rows the QR had found dependent,
// docs/wbc.md "HQP degeneracy").
TEST(TerrainPhysics, FourRobotsClimbTheSteps) { RunCase({"four-robots-steps-stretcher", 12.0, 2.2}); }
// Two robots and the box through the 90° turn (paper scenario C), to the goal (5.19 m chord
// from the start, reached at 25.5 s). Seed 3 was the worst: robot 0's wrist yaw (arm_5) went
// 0.091 rad past its range until the WBC held the joint limits in its task level
// (docs/wbc.md "Joint limits").
TEST(TerrainPhysics, TwoRobotsTakeTheNarrowTurn) { RunCase({"two-robots-narrow-turn-box", 26.0, 5.0, 3}); }
// Three robots and the table over the gap and up the slope (paper scenario F).
TEST(TerrainPhysics, ThreeRobotsCrossTheGapAndClimbTheSlope) { RunCase({"three-robots-gap-slope-table", 12.0, 2.2}); }

}  // namespace
}  // namespace aclm::firmware

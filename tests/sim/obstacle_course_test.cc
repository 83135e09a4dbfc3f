// The team carries the box into the authors' obstacle course in MuJoCo (issue 12 part 1):
// a lockstep run of the team runtime (distributed MPC, WBC, estimator in the loop, the
// documented sensor noise) with the obstacle monitor on, through the 1.3 m passage between the
// two walls, on a straight reference that runs 0.1 m inside the first wall. It asserts no
// fault, no obstacle contact, positive clearance of every robot and the payload to every
// obstacle (MuJoCo geometry), CBF constraints active in a share of the solves, the payload
// past the walls, and the tracking bounds of the terrain tests. A second case turns the CBF
// barriers off (μ = 1e-6) and asserts the contact the first case must not see: the monitor
// sees it, and the first case fails without the CBFs. The whole course runs in `aclm
// experiment obstacles` (docs/results/obstacles.md); a third runs it to the goal. Each case
// stays under two minutes on the 2-core CI machine.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

const char* kScenario = "two-robots-obstacle-course-box";

std::string SourceDir() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? s : ".";
}

RunOptions Options(const std::string& scenario, double duration, const std::vector<std::string>& dirs) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.scenario = scenario;
  o.duration = duration;
  o.config_dirs = dirs;
  o.telemetry = false;
  o.quiet = true;
  o.noise = 1.0;  // the documented sensor noise (docs/simulation.md)
  o.seed = 1;
  o.monitor_obstacles = true;
  return o;
}

// No robot faulted, and every robot still carries at the end.
void ExpectNoFaultAndStillCarrying(const RunResult& r) {
  for (const Transition& t : r.transitions) {
    EXPECT_NE(t.to, Mode::kFault) << "robot " << int(t.robot) << " at " << t.t_ns * 1e-9 << " s: " << ToString(t.why);
  }
  for (int i = 0; i < r.robots; ++i) EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << i;
}

// No MuJoCo contact of any monitored body with an obstacle, and every body's clearance to
// every obstacle positive.
void ExpectNoObstacleContact(const ObstacleReport& q) {
  for (std::size_t b = 0; b < q.clearance.size(); ++b) {
    EXPECT_EQ(q.contact_steps[b], 0) << "body " << b << " first contact at " << q.first_contact_t[b] << " s";
    for (std::size_t k = 0; k < q.clearance[b].size(); ++k) {
      EXPECT_GT(q.clearance[b][k], 0.0) << "body " << b << " obstacle " << k << " at " << q.clearance_t[b][k]
                                        << " s (" << q.clearance_geom[b][k] << ")";
    }
  }
}

// Bounds (numbers of this test): the terrain tests' tracking bounds against the plan; the
// CBF shares are half of what this run showed (robots 0.80, payload 0.44 of 2400 solves by
// 24 s, seed 1), so that a course the CBFs no longer shape fails.
constexpr double kTrackPosMax = 0.03;              // m, payload vs plan
constexpr double kTrackAngMax = 2.0 * M_PI / 180;  // rad
constexpr double kRobotCbfShareMin = 0.4;
constexpr double kPayloadCbfShareMin = 0.2;
// The walls' centres are at y = 2; at 24 s the payload must be 1.5 m past them (the rear
// robot, 1.3 m behind it, is then past their centre line too).
constexpr double kPayloadPastY = 3.5;  // m

TEST(ObstacleCourse, TwoRobotsPassTheWallsWithoutContact) {
  const RunOptions o = Options(kScenario, 24.0, {SourceDir() + "/firmware/config"});
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ExpectNoFaultAndStillCarrying(r);
  const ObstacleReport& q = r.obstacles;
  ASSERT_TRUE(q.monitored);
  ASSERT_EQ(q.obstacles.size(), 5u);
  ASSERT_EQ(q.clearance.size(), static_cast<std::size_t>(r.robots) + 1);  // robots and the payload
  EXPECT_GT(q.physics_steps, 20000);  // the monitor ran every physics step
  ExpectNoObstacleContact(q);
  // Every body went through the passage, not around a wall: its clearances to the two walls
  // add up to less than the passage's 1.3 m (around a wall, the other is > 2.6 m away).
  constexpr double kPassageWidth = 1.3;  // m, between the walls' surfaces at y = 2
  for (std::size_t b = 0; b < q.clearance.size(); ++b) {
    EXPECT_LT(q.clearance[b][0] + q.clearance[b][1], kPassageWidth) << "body " << b;
  }
  std::printf("clearance (m) robot 0 %.3f %.3f, robot 1 %.3f %.3f, payload %.3f %.3f (walls 0, 1); CBF active: "
              "robots %.3f, payload %.3f of %lld solves; tracking max %.4f m, %.3f deg\n",
              q.clearance[0][0], q.clearance[0][1], q.clearance[1][0], q.clearance[1][1], q.clearance[2][0],
              q.clearance[2][1], static_cast<double>(q.cbf_active_robot) / static_cast<double>(q.cbf_solves),
              static_cast<double>(q.cbf_active_payload) / static_cast<double>(q.cbf_solves),
              static_cast<long long>(q.cbf_solves), r.payload_track_pos_max, r.payload_track_ang_max * 180 / M_PI);
  EXPECT_GE(r.payload_final[1], kPayloadPastY);
  ASSERT_GT(q.cbf_solves, 1000);
  EXPECT_GE(static_cast<double>(q.cbf_active_robot) / static_cast<double>(q.cbf_solves), kRobotCbfShareMin);
  EXPECT_GE(static_cast<double>(q.cbf_active_payload) / static_cast<double>(q.cbf_solves), kPayloadCbfShareMin);
  EXPECT_LE(r.payload_track_pos_max, kTrackPosMax);
  EXPECT_LE(r.payload_track_ang_max, kTrackAngMax);
  EXPECT_GT(r.payload_track_pos_max, 0.0) << "no tracking samples";
}

// The whole course to the goal, 2.5 m past the last cylinder: the team leaves the pocket
// behind the diagonal gap through the 0.9 m exit only because the reference waits for it
// (reference_lag, docs/planning.md "Reference"); with a reference that runs on, every seed
// faulted there. And it rounds the last cylinder without touching it only with bodies whose
// CBF spheres cover them with margin (three per robot and per box, docs/results/obstacles.md
// cause 3): with two, the rear robot's knee grazed the cylinder. Asserted: no fault, the goal
// reached, no obstacle contact and positive clearance of every body to every obstacle.
constexpr double kGoalPosTol = 0.05;  // m, as the terrain experiment's success
constexpr double kGoalYawTol = 2.0 * M_PI / 180;
// The paper's maxima on its course. Against the plan in the plan's own frame (the estimator's
// drift left out, RunResult::payload_track_pos_est_frame_max; the truth-vs-plan error carries
// ≈ 0.02 m of drift by the end of the course, docs/results/obstacles.md).
constexpr double kPaperTrackPosMax = 0.018;              // m
constexpr double kPaperTrackAngMax = 1.64 * M_PI / 180;  // rad

TEST(ObstacleCourse, TwoRobotsFinishTheWholeCourseWithoutContact) {
  const RunOptions o = Options(kScenario, 65.0, {SourceDir() + "/firmware/config"});
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  ExpectNoFaultAndStillCarrying(r);
  EXPECT_LE(r.goal_pos_err, kGoalPosTol);
  EXPECT_LE(r.goal_yaw_err, kGoalYawTol);
  const ObstacleReport& q = r.obstacles;
  ASSERT_TRUE(q.monitored);
  ExpectNoObstacleContact(q);
  EXPECT_LE(r.payload_track_pos_est_frame_max, kPaperTrackPosMax);
  EXPECT_GT(r.payload_track_pos_est_frame_max, 0.0) << "no tracking samples";
  EXPECT_LE(r.payload_track_ang_max, kPaperTrackAngMax);
  std::printf("goal error %.3f m, %.2f deg; tracking max %.4f m (%.4f m without the estimator's drift), %.3f deg\n",
              r.goal_pos_err, r.goal_yaw_err * 180 / M_PI, r.payload_track_pos_max, r.payload_track_pos_est_frame_max,
              r.payload_track_ang_max * 180 / M_PI);
}

// The negative control: the same course with the CBF barriers' μ at 1e-6 (off in effect). The
// straight reference runs into the first wall: the monitor must see the contact.
TEST(ObstacleCourse, WithoutTheCbfsTheTeamHitsTheWall) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "aclm-obstacle-course-no-cbf";
  std::filesystem::create_directories(dir / "scenarios");
  std::ifstream in(SourceDir() + "/firmware/config/scenarios/" + kScenario + ".toml");
  ASSERT_TRUE(in) << "scenario file";
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const std::string from = std::string("name = \"") + kScenario + "\"";
  const std::size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos);
  s.replace(at, from.size(), "name = \"obstacle-course-no-cbf\"");
  s += "\n[barrier.cbf]\nmu = 1e-6\n";
  std::ofstream(dir / "scenarios" / "obstacle-course-no-cbf.toml") << s;
  const RunOptions o = Options("obstacle-course-no-cbf", 12.0, {dir.string(), SourceDir() + "/firmware/config"});
  RunResult r;
  (void)RunTeam(o, &r);  // may end in a fault: the wall stops the team
  ASSERT_TRUE(r.obstacles.monitored);
  std::int64_t contact = 0;
  double clearance = 1e9;
  for (std::size_t b = 0; b < r.obstacles.clearance.size(); ++b) {
    contact += r.obstacles.contact_steps[b];
    for (double c : r.obstacles.clearance[b]) clearance = std::min(clearance, c);
  }
  EXPECT_GT(contact, 0);
  EXPECT_LT(clearance, 0.0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace aclm::firmware

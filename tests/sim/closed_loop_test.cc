// Closed loop on MuJoCo through `aclm run --planner reference --motion walk --ground-truth`
// (the team runtime with the simple reference source; the simulator's base state, so that the
// test sees the WBC and not the estimator): one robot runs the reference program (stand-up,
// stand, trot in place 2 s, walk 2 m) and must trot ≥ 10 s without falling (trunk below
// 0.25 m or |roll|, |pitch| > 0.8 rad), lift every swing foot ≥ 5 cm and track the commanded
// walking speed (the reference's CoM velocity) within 20 %; two robots carry the box to the
// scenario's goal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Csv {
  std::vector<std::string> header;
  std::map<std::string, int> col;
  std::vector<std::vector<double>> rows;
  double at(std::size_t r, const std::string& name) const {
    auto it = col.find(name);
    if (it == col.end()) {
      ADD_FAILURE() << "no column " << name;
      return 0.0;
    }
    return rows[r][static_cast<std::size_t>(it->second)];
  }
};

Csv ReadCsv(const std::string& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return csv;
  std::stringstream hs(line);
  std::string name;
  while (std::getline(hs, name, ',')) {
    csv.col[name] = static_cast<int>(csv.header.size());
    csv.header.push_back(name);
  }
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    if (row.size() == csv.header.size()) csv.rows.push_back(std::move(row));
  }
  return csv;
}

std::string BinaryDir() {
  const char* b = std::getenv("ACLM_BINARY_DIR");
  return b ? b : ".";
}

// The scenarios of the source tree (ctest sets ACLM_SOURCE_DIR); else the binary's own.
std::string ConfigDirOption() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? std::string(" --config-dir ") + s + "/firmware/config" : std::string();
}

int RunAclm(const std::string& args) {
  const std::string cmd = BinaryDir() + "/aclm run --hal sim --clock sim --planner reference --motion walk" +
                          " --ground-truth --no-telemetry --quiet" + ConfigDirOption() + " " + args;
  return std::system(cmd.c_str());
}

constexpr double kFootRadius = 0.04;  // foot sphere (sim_hal/models/b1_z1.xml)

TEST(ClosedLoop, OneRobotTrotsAndWalksTwoMeters) {
  const std::string log = BinaryDir() + "/sim_one_robot.csv";
  // 13.5 s: the program's end (walk done at 11.2 s, one more trot cycle, 1 s of stand).
  ASSERT_EQ(RunAclm("--scenario one-robot-flat --duration 13.5 --log " + log), 0) << "the run failed or the robot faulted";
  const Csv csv = ReadCsv(log);
  ASSERT_GT(csv.rows.size(), 5000u);
  // No fall anywhere.
  double trot_time = 0.0;
  const double dt = csv.at(1, "t") - csv.at(0, "t");
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    ASSERT_GT(csv.at(r, "r0_true_z"), 0.25) << "t = " << csv.at(r, "t");
    ASSERT_LT(std::abs(csv.at(r, "r0_true_roll")), 0.8) << "t = " << csv.at(r, "t");
    ASSERT_LT(std::abs(csv.at(r, "r0_true_pitch")), 0.8) << "t = " << csv.at(r, "t");
    bool any_swing = false;
    for (int f = 0; f < 4; ++f) any_swing = any_swing || csv.at(r, "r0_foot" + std::to_string(f) + "_stance") == 0.0;
    if (any_swing) trot_time += dt;
  }
  EXPECT_GE(trot_time, 10.0 * 0.8);  // swing phases are 80 % of a trot cycle
  // Swing clearance: the highest point of every swing, sphere bottom above the floor.
  int swings = 0;
  for (int f = 0; f < 4; ++f) {
    const std::string st = "r0_foot" + std::to_string(f) + "_stance";
    const std::string z = "r0_foot" + std::to_string(f) + "_z";
    double apex = -1.0;
    for (std::size_t r = 0; r < csv.rows.size(); ++r) {
      if (csv.at(r, st) == 0.0) {
        apex = std::max(apex, csv.at(r, z) - kFootRadius);
      } else if (apex >= 0.0) {
        EXPECT_GE(apex, 0.05) << "foot " << f << " swing ending at t = " << csv.at(r, "t");
        ++swings;
        apex = -1.0;
      }
    }
  }
  EXPECT_GE(swings, 40);
  // Velocity: mean trunk speed over the cruise phase (the reference's CoM velocity at its
  // maximum, printed to 1e-5 m/s) within 20 % of the command.
  double cmd_max = 0.0;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) cmd_max = std::max(cmd_max, csv.at(r, "r0_ref_vx"));
  ASSERT_GT(cmd_max, 0.1);
  double sum = 0.0;
  int n = 0;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    if (csv.at(r, "r0_ref_vx") >= cmd_max - 1e-9) {
      sum += csv.at(r, "r0_true_vx");
      ++n;
    }
  }
  ASSERT_GT(n, 500);
  EXPECT_NEAR(sum / n, cmd_max, 0.2 * cmd_max);
  // Distance: 2 m commanded.
  const double dx = csv.at(csv.rows.size() - 1, "r0_true_x") - csv.at(0, "r0_true_x");
  EXPECT_NEAR(dx, 2.0, 0.4);
}

// Two robots carry the box to the scenario's goal, 5 m ahead, on the simple reference. This
// test was disabled while it ran on the single-loop runner (a separate command, now gone) and its
// built-in two-robot scene: there, with the HQP's anti-cycling fix, the team swayed sideways
// (vy RMS 0.18 m/s, roll RMS 0.034 rad) and fell 0.5 s after standing. In the runtime — the
// scenario's formation and payload model, the stand-up and ready modes before carry — the
// same program carries it: trunks above 0.46 m, |roll| ≤ 0.14 rad, the box 5.00 m on. Three
// and four robots on the reference still fall (docs/wbc.md "Known issues"); teams of any
// size carry on the distributed MPC (tests/sim/terrain_physics_test.cc).
TEST(ClosedLoop, TwoRobotsCarryTheBoxToTheGoal) {
  const std::string log = BinaryDir() + "/sim_two_robots.csv";
  ASSERT_EQ(RunAclm("--scenario two-robots-flat-box --log " + log), 0) << "the run failed or a robot faulted";
  const Csv csv = ReadCsv(log);
  ASSERT_GT(csv.rows.size(), 3000u);
  const std::size_t last = csv.rows.size() - 1;
  for (std::size_t r = 0; r < csv.rows.size(); ++r) {
    for (int i = 0; i < 2; ++i) ASSERT_GT(csv.at(r, "r" + std::to_string(i) + "_true_z"), 0.25);
    ASSERT_GT(csv.at(r, "payload_z"), 0.4) << "the box dropped at t = " << csv.at(r, "t");
  }
  constexpr double kGoalDistance = 5.0;  // firmware/config/scenarios/two-robots-flat-box.toml
  EXPECT_NEAR(csv.at(last, "payload_x") - csv.at(0, "payload_x"), kGoalDistance, 0.4);
  for (int i = 0; i < 2; ++i) {
    const std::string x = "r" + std::to_string(i) + "_true_x";
    EXPECT_NEAR(csv.at(last, x) - csv.at(0, x), kGoalDistance, 0.4) << "robot " << i;
  }
}

}  // namespace

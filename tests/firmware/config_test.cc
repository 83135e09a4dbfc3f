#include "aclm/firmware/config/config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include "minimal_scenario.h"

namespace aclm::firmware {
namespace {

// Expects parsing `text` with `parse` to fail with a message containing every `needle`.
template <typename F>
void ExpectError(const std::string& text, F parse, std::initializer_list<const char*> needles) {
  try {
    TomlDocument doc = TomlDocument::Parse(text, "test.toml");
    parse(doc.Root());
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    for (const char* n : needles) {
      EXPECT_NE(msg.find(n), std::string::npos) << "message '" << msg << "' lacks '" << n << "'";
    }
  }
}

const char* kRobot = R"(
name = "r"
[body]
mass = 60.91
inertia = [[1.8, 0.0, -0.5], [0.0, 5.9, 0.0], [-0.5, 0.0, 5.7]]
com_height = 0.49
[legs]
hip_offsets = [[0.3, 0.07, 0.0], [0.3, -0.07, 0.0], [-0.3, 0.07, 0.0], [-0.3, -0.07, 0.0]]
nominal_feet = [[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2], [-0.3, -0.2]]
[arm]
base = [0.35, 0.0, 0.085]
reach = 0.74
)";

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  if (pos == std::string::npos) {
    ADD_FAILURE() << "test bug: '" << from << "' not in text";
    return s;
  }
  return s.replace(pos, from.size(), to);
}

TEST(Config, ValidRobotParses) {
  TomlDocument doc = TomlDocument::Parse(kRobot, "robot.toml");
  const RobotConfig r = ParseRobot(doc.Root());
  EXPECT_EQ(r.name, "r");
  EXPECT_DOUBLE_EQ(r.mass, 60.91);
  EXPECT_DOUBLE_EQ(r.inertia[0][2], -0.5);
  EXPECT_DOUBLE_EQ(r.hip_offsets[3][1], -0.07);
  EXPECT_DOUBLE_EQ(r.friction_coeff, 0.5);  // default
  EXPECT_EQ(r.mjcf, "b1_z1.xml");           // default
}

TEST(Config, MissingKeyNamesTableKeyAndRange) {
  ExpectError(Replace(kRobot, "mass = 60.91\n", ""), ParseRobot,
              {"test.toml:", "[body]", "missing required key 'mass'", "[1, 500]"});
}

TEST(Config, WrongTypeNamesKeyAndLine) {
  ExpectError(Replace(kRobot, "mass = 60.91", "mass = \"heavy\""), ParseRobot,
              {"test.toml:4:", "body.mass", "expected number", "got a string"});
}

TEST(Config, OutOfRangeNamesValueAndRange) {
  ExpectError(Replace(kRobot, "mass = 60.91", "mass = 0.0"), ParseRobot,
              {"test.toml:4:", "body.mass", "0 is out of range [1, 500]"});
}

TEST(Config, UnknownKeyIsRejectedWithKnownKeys) {
  ExpectError(Replace(kRobot, "mass = 60.91", "mass = 60.91\nmasss = 1.0"), ParseRobot,
              {"test.toml:5:", "unknown key 'body.masss'", "known here:", "mass"});
}

TEST(Config, WrongArrayLengthAndElement) {
  ExpectError(Replace(kRobot, "base = [0.35, 0.0, 0.085]", "base = [0.35, 0.0]"), ParseRobot,
              {"arm.base", "has 2 elements, expected 3"});
  ExpectError(Replace(kRobot, "base = [0.35, 0.0, 0.085]", "base = [0.35, \"x\", 0.085]"),
              ParseRobot, {"arm.base", "element 1", "expected a number"});
  ExpectError(Replace(kRobot, "[[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2], [-0.3, -0.2]]",
                      "[[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2]]"),
              ParseRobot, {"legs.nominal_feet", "has 3 rows"});
}

TEST(Config, PhysicalChecks) {
  ExpectError(Replace(kRobot, "[[1.8, 0.0, -0.5]", "[[1.8, 0.1, -0.5]"), ParseRobot,
              {"body.inertia", "symmetric"});
  ExpectError(Replace(kRobot, "[[0.3, 0.07, 0.0], [0.3, -0.07, 0.0]",
                      "[[0.3, -0.07, 0.0], [0.3, 0.07, 0.0]"),
              ParseRobot, {"legs.hip_offsets", "LF, RF, LH, RH"});
}

TEST(Config, SyntaxErrorHasLineAndColumn) {
  try {
    TomlDocument::Parse("name = \"x\"\nmass = = 3\n", "bad.toml");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:2:"), std::string::npos) << e.what();
  }
}

TEST(Config, EnumStringsAreChecked) {
  const char* payload = R"(
name = "p"
shape = "sphere"
size = [1, 1, 1]
mass = 3
inertia = [[0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.5]]
[[handles]]
offset = [0.6, 0, 0.35]
)";
  ExpectError(payload, ParsePayload, {"shape", "'sphere' is not one of", "'box'"});
}

TEST(Config, ScenarioTeamMustMatchFormation) {
  const char* scenario = R"(
name = "s"
robots = 3
payload = "cargo-box"
duration = 5
[start]
position = [0, 0, 0.8]
formation = [[1.4, 0, -0.3, 3.14], [-1.4, 0, -0.3, 0]]
[[waypoints]]
position = [1, 0, 0.8]
)";
  ExpectError(scenario, ParseScenario, {"robots", "3 robots but start.formation has 2"});
}

TEST(Config, ScenarioHorizonMustBeWholeNodes) {
  const char* scenario = R"(
name = "s"
robots = 1
duration = 5
[start]
position = [0, 0, 0.8]
formation = [[1.4, 0, -0.3, 3.14]]
[[waypoints]]
position = [1, 0, 0.8]
[mpc]
horizon = 1.0
dt = 0.03
)";
  ExpectError(scenario, ParseScenario, {"mpc.dt", "whole number of nodes"});
}

using testing::kMinimalScenario;

TEST(Config, SafetyAndTelemetryTablesParse) {
  TomlDocument doc0 = TomlDocument::Parse(kMinimalScenario, "s.toml");
  const ScenarioConfig d = ParseScenario(doc0.Root());
  EXPECT_DOUBLE_EQ(d.safety.max_tilt, 0.8);  // defaults without the tables
  EXPECT_DOUBLE_EQ(d.safety.plan_stale_after, 0.1);
  EXPECT_EQ(d.safety.mpc_overrun_limit, 5);
  EXPECT_EQ(d.telemetry.lcm_url, "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_DOUBLE_EQ(d.telemetry.rate_hz, 100.0);
  const std::string text = std::string(kMinimalScenario) + R"(
[safety]
max_tilt = 0.5
plan_stale_after = 0.05
mpc_overrun_limit = 3
[telemetry]
lcm_url = "memq://"
rate_hz = 25
)";
  TomlDocument doc = TomlDocument::Parse(text, "s.toml");
  const ScenarioConfig s = ParseScenario(doc.Root());
  EXPECT_DOUBLE_EQ(s.safety.max_tilt, 0.5);
  EXPECT_DOUBLE_EQ(s.safety.plan_stale_after, 0.05);
  EXPECT_EQ(s.safety.mpc_overrun_limit, 3);
  EXPECT_EQ(s.telemetry.lcm_url, "memq://");
  EXPECT_DOUBLE_EQ(s.telemetry.rate_hz, 25.0);
}

TEST(Config, BadSafetyAndTelemetryValuesNameFileLineKeyAndRange) {
  const std::string base = kMinimalScenario;
  // The bad key is on line 11 (the text opens with an empty line, its table header is line 10).
  ExpectError(base + "[safety]\nmax_tilt = 2.0\n", ParseScenario, {"test.toml:11", "safety.max_tilt", "1.5"});
  ExpectError(base + "[safety]\nmpc_overrun_limit = 0\n", ParseScenario, {"safety.mpc_overrun_limit", "1"});
  ExpectError(base + "[safety]\nplan_stale_after = 0.012\n", ParseScenario,
              {"test.toml:11", "safety.plan_stale_after", "must exceed 1/mpc.rate_hz + mpc.latency", "0.015"});
  ExpectError(base + "[safety]\nmax_tilt = 0.5\ntilt = 0.3\n", ParseScenario, {"safety.tilt"});
  ExpectError(base + "[telemetry]\nrate_hz = 0\n", ParseScenario, {"test.toml:11", "telemetry.rate_hz", "500"});
  ExpectError(base + "[telemetry]\nlcm_url = \"http://x\"\n", ParseScenario,
              {"test.toml:11", "telemetry.lcm_url", "'http://x' is not an LCM URL", "udpm://"});
  ExpectError(base + "[telemetry]\nrate = 10\n", ParseScenario, {"telemetry.rate"});
}

// [model_error] (issue 12 part 2): relative errors of the payload model, 0 by default,
// refused out of [−0.9, 4] naming file:line and the key; printed back by WriteScenario.
TEST(Config, ModelErrorTableParsesAndBadValuesNameFileLineKeyAndRange) {
  TomlDocument doc0 = TomlDocument::Parse(kMinimalScenario, "s.toml");
  const ScenarioConfig d = ParseScenario(doc0.Root());
  EXPECT_EQ(d.model_error.payload_mass, 0.0);
  EXPECT_EQ(d.model_error.payload_inertia, 0.0);
  const std::string text = std::string(kMinimalScenario) + "[model_error]\npayload_mass = 0.5\npayload_inertia = -0.3\n";
  TomlDocument doc = TomlDocument::Parse(text, "s.toml");
  const ScenarioConfig s = ParseScenario(doc.Root());
  EXPECT_DOUBLE_EQ(s.model_error.payload_mass, 0.5);
  EXPECT_DOUBLE_EQ(s.model_error.payload_inertia, -0.3);
  // The bad key is on line 11 (see minimal_scenario.h).
  const std::string base = kMinimalScenario;
  ExpectError(base + "[model_error]\npayload_mass = -1.0\n", ParseScenario,
              {"test.toml:11", "model_error.payload_mass", "-1 is out of range [-0.9, 4]"});
  ExpectError(base + "[model_error]\npayload_inertia = 5\n", ParseScenario,
              {"test.toml:11", "model_error.payload_inertia", "out of range [-0.9, 4]"});
  ExpectError(base + "[model_error]\npayload_mass = \"big\"\n", ParseScenario,
              {"test.toml:11", "model_error.payload_mass", "expected number"});
  ExpectError(base + "[model_error]\nmass = 0.5\n", ParseScenario,
              {"test.toml:11", "unknown key 'model_error.mass'", "payload_mass"});
  // WriteScenario (--print-config) writes the table, and it reads back to the same values.
  const std::string written = WriteScenario(s);
  EXPECT_NE(written.find("[model_error]"), std::string::npos) << written;
  TomlDocument back = TomlDocument::Parse(written, "printed.toml");
  const ScenarioConfig r = ParseScenario(back.Root());
  EXPECT_DOUBLE_EQ(r.model_error.payload_mass, 0.5);
  EXPECT_DOUBLE_EQ(r.model_error.payload_inertia, -0.3);
}

// [link] (issue 15 part 2): in place by default; the LCM transport and its faults read; a bad
// value or an inconsistent table names file:line and the key; printed back.
TEST(Config, LinkTableParsesAndBadTablesNameTheKey) {
  TomlDocument doc0 = TomlDocument::Parse(kMinimalScenario, "s.toml");
  const ScenarioConfig d = ParseScenario(doc0.Root());
  EXPECT_FALSE(d.link.lcm);
  EXPECT_DOUBLE_EQ(d.link.silence_after, d.safety.plan_stale_after);
  const std::string base = kMinimalScenario;
  TomlDocument doc = TomlDocument::Parse(
      base + "[link]\ntransport = \"lcm\"\nloss = 0.05\ndelay_max = 0.003\nseed = 9\npartition_robot = 0\n"
             "partition_from = 2\npartition_to = 3\n",
      "s.toml");
  const ScenarioConfig s = ParseScenario(doc.Root());
  EXPECT_TRUE(s.link.lcm);
  EXPECT_DOUBLE_EQ(s.link.loss, 0.05);
  EXPECT_DOUBLE_EQ(s.link.delay_max, 0.003);
  EXPECT_EQ(s.link.seed, 9u);
  EXPECT_EQ(s.link.partition_robot, 0);
  ExpectError(base + "[link]\ntransport = \"udp\"\n", ParseScenario, {"test.toml:11", "link.transport", "lcm"});
  ExpectError(base + "[link]\nloss = 1.5\n", ParseScenario, {"test.toml:11", "link.loss", "out of range [0, 1]"});
  ExpectError(base + "[link]\ntransport = \"lcm\"\ndelay_min = 0.004\ndelay_max = 0.001\n", ParseScenario,
              {"link.delay_min", "exceeds delay_max"});
  ExpectError(base + "[link]\ntransport = \"lcm\"\npartition_robot = 1\npartition_from = 1\npartition_to = 2\n",
              ParseScenario, {"link.partition_robot", "not a robot of this team of 1"});
  ExpectError(base + "[link]\nloss = 0.1\n", ParseScenario, {"link.transport", "faults need transport"});
  const std::string written = WriteScenario(s);
  TomlDocument back = TomlDocument::Parse(written, "printed.toml");
  const ScenarioConfig r = ParseScenario(back.Root());
  EXPECT_TRUE(r.link.lcm);
  EXPECT_DOUBLE_EQ(r.link.loss, 0.05);
  EXPECT_EQ(r.link.partition_robot, 0);
  EXPECT_DOUBLE_EQ(r.link.partition_to, 3.0);
}

// [identification] (issue 12 part 4): off by default with the identifier's defaults; enabled and
// its knobs read; a bad value names file:line, the key and its range; printed back.
TEST(Config, IdentificationTableParsesAndBadValuesNameFileLineKeyAndRange) {
  TomlDocument doc0 = TomlDocument::Parse(kMinimalScenario, "s.toml");
  const ScenarioConfig d = ParseScenario(doc0.Root());
  EXPECT_FALSE(d.identification.enabled);
  EXPECT_DOUBLE_EQ(d.identification.settings.cutoff_hz, control::estimation::PayloadIdSettings{}.cutoff_hz);
  const std::string text = std::string(kMinimalScenario) +
                           "[identification]\nenabled = true\ncutoff_hz = 3\nforgetting_s = 8\nmass_ratio_max = 2.5\n";
  TomlDocument doc = TomlDocument::Parse(text, "s.toml");
  const ScenarioConfig s = ParseScenario(doc.Root());
  EXPECT_TRUE(s.identification.enabled);
  EXPECT_DOUBLE_EQ(s.identification.settings.cutoff_hz, 3.0);
  EXPECT_DOUBLE_EQ(s.identification.settings.forgetting_s, 8.0);
  EXPECT_DOUBLE_EQ(s.identification.settings.mass_ratio_max, 2.5);
  const std::string base = kMinimalScenario;
  ExpectError(base + "[identification]\ncutoff_hz = 50\n", ParseScenario,
              {"test.toml:11", "identification.cutoff_hz", "out of range [0.1, 20]"});
  ExpectError(base + "[identification]\nmass_ratio_min = 2\n", ParseScenario,
              {"test.toml:11", "identification.mass_ratio_min", "out of range [0.01, 1]"});
  ExpectError(base + "[identification]\nenabled = 1\n", ParseScenario, {"test.toml:11", "identification.enabled"});
  ExpectError(base + "[identification]\nmass = 9\n", ParseScenario,
              {"test.toml:11", "unknown key 'identification.mass'"});
  const std::string written = WriteScenario(s);
  EXPECT_NE(written.find("[identification]"), std::string::npos) << written;
  TomlDocument back = TomlDocument::Parse(written, "printed.toml");
  const ScenarioConfig r = ParseScenario(back.Root());
  EXPECT_TRUE(r.identification.enabled);
  EXPECT_DOUBLE_EQ(r.identification.settings.cutoff_hz, 3.0);
  EXPECT_DOUBLE_EQ(r.identification.settings.forgetting_s, 8.0);
  EXPECT_DOUBLE_EQ(r.identification.settings.mass_ratio_max, 2.5);
}

// [wrench] mode (issue 12 part 3): full by default, force and torque_x accepted, anything
// else refused naming file:line, the key and the allowed values; printed back.
TEST(Config, WrenchModeParsesAndUnknownModesAreRefused) {
  TomlDocument doc0 = TomlDocument::Parse(kMinimalScenario, "s.toml");
  EXPECT_EQ(ParseScenario(doc0.Root()).wrench_mode, HandleWrenchMode::kFull);
  for (const char* m : {"full", "force", "torque_x"}) {
    TomlDocument doc = TomlDocument::Parse(std::string(kMinimalScenario) + "[wrench]\nmode = \"" + m + "\"\n", "s.toml");
    const ScenarioConfig s = ParseScenario(doc.Root());
    EXPECT_STREQ(ToString(s.wrench_mode), m);
    TomlDocument back = TomlDocument::Parse(WriteScenario(s), "printed.toml");
    EXPECT_EQ(ParseScenario(back.Root()).wrench_mode, s.wrench_mode) << m;
  }
  const std::string base = kMinimalScenario;
  ExpectError(base + "[wrench]\nmode = \"torque\"\n", ParseScenario, {"test.toml:11", "wrench.mode", "torque_x"});
  ExpectError(base + "[wrench]\nmodes = \"full\"\n", ParseScenario, {"test.toml:11", "wrench.modes"});
  HandleWrenchMode m = HandleWrenchMode::kForce;
  EXPECT_FALSE(ParseHandleWrenchMode("Full", &m));
  EXPECT_EQ(m, HandleWrenchMode::kForce);
}

// ModelledPayload is the payload × (1 + error) in mass and in every inertia entry; nothing
// else changes, and without an error it is the file's payload bit for bit.
TEST(Config, ModelledPayloadScalesMassAndInertiaOnly) {
  ResolvedScenario s;
  s.payload.name = "p";
  s.payload.mass = 3.0;
  s.payload.inertia = {Vec3{0.5, 0.01, 0.0}, Vec3{0.01, 0.4, 0.0}, Vec3{0.0, 0.0, 0.3}};
  s.payload.handles = {HandleConfig{{0.6, 0.0, 0.35}, 0.0}};
  const PayloadConfig same = ModelledPayload(s);
  EXPECT_EQ(same.mass, 3.0);
  EXPECT_EQ(same.inertia, s.payload.inertia);
  s.scenario.model_error.payload_mass = 0.5;
  const PayloadConfig heavy = ModelledPayload(s);
  EXPECT_DOUBLE_EQ(heavy.mass, 4.5);
  EXPECT_EQ(heavy.inertia, s.payload.inertia);
  s.scenario.model_error.payload_mass = 0.0;
  s.scenario.model_error.payload_inertia = -0.5;
  const PayloadConfig light = ModelledPayload(s);
  EXPECT_EQ(light.mass, 3.0);
  EXPECT_DOUBLE_EQ(light.inertia[0][0], 0.25);
  EXPECT_DOUBLE_EQ(light.inertia[0][1], 0.005);
  EXPECT_DOUBLE_EQ(light.inertia[2][2], 0.15);
  EXPECT_EQ(light.handles.size(), 1u);
  EXPECT_EQ(light.handles[0].offset, s.payload.handles[0].offset);
}

// Every shipped file loads, and every scenario resolves (team size = handles, names exist).
// Issue 13: a scenario `name` with MJCF/XML or path characters (it goes into the generated
// MJCF and file names) is refused naming the key; so is `speed = 0` (the team would never
// arrive).
TEST(Config, ScenarioNameMustBeAPlainIdentifierAndSpeedPositive) {
  const std::string base = kMinimalScenario;
  ExpectError(Replace(base, "name = \"s\"", "name = \"x\\\"/><geom name=\\\"y\""), ParseScenario,
              {"test.toml:2", "name", "letters, digits"});
  ExpectError(Replace(base, "name = \"s\"", "name = \"../s\""), ParseScenario, {"name", "not starting with '.'"});
  ExpectError(Replace(base, "name = \"s\"", "name = \"\""), ParseScenario, {"name", "1-64"});
  ExpectError(Replace(base, "duration = 5", "duration = 5\nspeed = 0.0"), ParseScenario, {"speed", "0.01"});
  ExpectError(Replace(base, "duration = 5", "duration = 5\nspeed_ramp = -0.5"), ParseScenario, {"speed_ramp", "0"});
  EXPECT_DOUBLE_EQ(ParseScenario(TomlDocument::Parse(Replace(base, "duration = 5", "duration = 5\nspeed_ramp = 2"),
                                                     "test.toml").Root()).speed_ramp, 2.0);
  // mpc.stopping_metric: both metrics by default, one of three names, a clear error otherwise.
  EXPECT_EQ(ParseScenario(TomlDocument::Parse(base, "test.toml").Root()).mpc.admm.stopping_metric,
            planning::ResidualMetric::kBoth);
  const std::string mpc = Replace(base, "duration = 5", "duration = 5\n[mpc]\nstopping_metric = \"paper\"");
  EXPECT_EQ(ParseScenario(TomlDocument::Parse(mpc, "test.toml").Root()).mpc.admm.stopping_metric,
            planning::ResidualMetric::kPaper);
  ExpectError(Replace(mpc, "\"paper\"", "\"strict\""), ParseScenario, {"stopping_metric", "strict", "root_sum_squares"});
  // mpc.dual_tail_hold: 8 nodes unless asked for (0: the paper's shift), at most the horizon's nodes.
  EXPECT_EQ(ParseScenario(TomlDocument::Parse(base, "test.toml").Root()).mpc.admm.dual_tail_hold, 8);
  const std::string hold = Replace(base, "duration = 5", "duration = 5\n[mpc]\ndual_tail_hold = 3");
  EXPECT_EQ(ParseScenario(TomlDocument::Parse(hold, "test.toml").Root()).mpc.admm.dual_tail_hold, 3);
  ExpectError(Replace(hold, "= 3", "= 101"), ParseScenario, {"dual_tail_hold", "horizon"});
  ExpectError(Replace(hold, "= 3", "= -1"), ParseScenario, {"dual_tail_hold"});
  // reference_lag: off unless asked for, metres, not negative.
  EXPECT_EQ(ParseScenario(TomlDocument::Parse(base, "test.toml").Root()).reference_lag, 0.0);
  ExpectError(Replace(base, "duration = 5", "duration = 5\nreference_lag = -0.1"), ParseScenario, {"reference_lag", "0"});
  EXPECT_DOUBLE_EQ(ParseScenario(TomlDocument::Parse(Replace(base, "duration = 5", "duration = 5\nreference_lag = 0.3"),
                                                     "test.toml").Root()).reference_lag, 0.3);
  TomlDocument ok = TomlDocument::Parse(Replace(base, "name = \"s\"", "name = \"two-robots_v1.2\""), "test.toml");
  EXPECT_EQ(ParseScenario(ok.Root()).name, "two-robots_v1.2");
}

// Issue 13, authenticated commands: the scenario's [commands] table names the key file.
TEST(Config, CommandsTableNamesTheKeyAndItsSequenceFile) {
  const std::string base = kMinimalScenario;
  TomlDocument none = TomlDocument::Parse(base, "test.toml");
  EXPECT_EQ(ParseScenario(none.Root()).commands.key_file, "");
  TomlDocument ok = TomlDocument::Parse(
      base + "\n[commands]\nkey_file = \"/etc/aclm/team.key\"\nwindow_s = 2.5\n", "test.toml");
  const ScenarioConfig s = ParseScenario(ok.Root());
  EXPECT_EQ(s.commands.key_file, "/etc/aclm/team.key");
  EXPECT_EQ(s.commands.sequence_file, "");
  EXPECT_DOUBLE_EQ(s.commands.window_s, 2.5);
  ExpectError(base + "\n[commands]\nsequence_file = \"/x.seq\"\n", ParseScenario, {"sequence_file", "without a key_file"});
  ExpectError(base + "\n[commands]\nkey_file = \"/k\"\nwindow_s = 0\n", ParseScenario, {"window_s"});
  ExpectError(base + "\n[commands]\nkey = \"/k\"\n", ParseScenario, {"key"});
}

// Issue 13: a robot's `mjcf` is a model file name found next to the binary, never a path.
TEST(Config, RobotMjcfIsAFileNameNotAPath) {
  ExpectError(Replace(kRobot, "name = \"r\"", "name = \"r\"\nmjcf = \"/etc/passwd\""), ParseRobot,
              {"mjcf", "letters, digits"});
  ExpectError(Replace(kRobot, "name = \"r\"", "name = \"r\"\nmjcf = \"../../x.xml\""), ParseRobot, {"mjcf"});
  ExpectError(Replace(kRobot, "name = \"r\"", "name = \"r\"\nmjcf = \"model.txt\""), ParseRobot,
              {"mjcf", "ending in .xml"});
  TomlDocument ok = TomlDocument::Parse(Replace(kRobot, "name = \"r\"", "name = \"r\"\nmjcf = \"b1_z1.xml\""),
                                        "test.toml");
  EXPECT_EQ(ParseRobot(ok.Root()).mjcf, "b1_z1.xml");
}

TEST(Config, EveryShippedScenarioResolves) {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  ASSERT_NE(src, nullptr) << "ACLM_SOURCE_DIR not set (run through ctest)";
  const ConfigSearchPath search({std::string(src) + "/firmware/config"}, "");
  const auto scenarios = search.List("scenarios");
  ASSERT_GE(scenarios.size(), 12u);
  for (const std::string& name : scenarios) {
    SCOPED_TRACE(name);
    const ResolvedScenario r = ResolveScenario(search, name);
    EXPECT_EQ(r.scenario.name, name);
    EXPECT_EQ(static_cast<int>(r.scenario.formation.size()), r.scenario.robots);
    if (!r.payload.name.empty()) {
      EXPECT_EQ(static_cast<int>(r.payload.handles.size()), r.scenario.robots);
    }
  }
  EXPECT_NO_THROW(ResolveScenario(search, "two-robots-flat-box"));
}

TEST(Config, UnknownScenarioListsSearchedPlacesAndAvailable) {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  ASSERT_NE(src, nullptr);
  const ConfigSearchPath search({std::string(src) + "/firmware/config"}, "");
  try {
    ResolveScenario(search, "no-such-scenario");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no scenarios named 'no-such-scenario'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("two-robots-flat-box"), std::string::npos) << msg;
  }
  EXPECT_THROW(search.Find("scenarios", "../etc/passwd"), ConfigError);
}

}  // namespace
}  // namespace aclm::firmware

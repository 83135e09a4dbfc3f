// The tuning tables of a scenario ([weights], [barrier], [wbc], [gait]: tuning.h) and the
// scenario writer of `aclm run --print-config` (scenario_writer.cc).
#include "aclm/firmware/config/tuning.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "aclm/firmware/config/config.h"
#include "minimal_scenario.h"

namespace aclm::firmware {
namespace {

// Tables appended to it open on line 10, their first key on line 11 (minimal_scenario.h).
const char* const kScenario = testing::kMinimalScenario;

ScenarioConfig Parse(const std::string& text) {
  TomlDocument doc = TomlDocument::Parse(text, "test.toml");
  return ParseScenario(doc.Root());
}

std::string ErrorOf(const std::string& text) {
  try {
    (void)Parse(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// A value inside [min, max] that differs from `fallback`.
double InRangeOther(const TuningKey& k, double fallback) {
  double v = k.min + 0.37 * (k.max - k.min);
  if (v == fallback) v = k.min + 0.61 * (k.max - k.min);
  return v;
}

// "[table]\nkey = value\n" setting key `k` to a value different from its default; `*want`
// receives the value(s) written.
std::string SetKey(const TuningKey& k, std::array<double, 3>* want) {
  ScenarioConfig defaults;
  std::string v;
  switch (k.kind) {
    case TuningKind::kNumber: {
      (*want)[0] = InRangeOther(k, *k.number(defaults));
      v = TomlNumber((*want)[0]);
      break;
    }
    case TuningKind::kVector3: {
      const double* d = k.number(defaults);
      for (int i = 0; i < 3; ++i) (*want)[static_cast<std::size_t>(i)] = InRangeOther(k, d[i]) * (1.0 - 0.1 * i);
      v = "[" + TomlNumber((*want)[0]) + ", " + TomlNumber((*want)[1]) + ", " + TomlNumber((*want)[2]) + "]";
      break;
    }
    case TuningKind::kInteger: {
      const int d = *k.integer(defaults);
      (*want)[0] = d == static_cast<int>(k.max) ? k.min : k.max;
      v = std::to_string(static_cast<long long>((*want)[0]));
      break;
    }
    case TuningKind::kBool:
      (*want)[0] = *k.flag(defaults) ? 0.0 : 1.0;
      v = (*want)[0] != 0.0 ? "true" : "false";
      break;
  }
  return "[" + std::string(k.table) + "]\n" + k.key + " = " + v + "\n";
}

TEST(Tuning, DefaultsAreTheCompiledStructs) {
  const ScenarioConfig s = Parse(kScenario);
  const planning::PayloadWeights pw;
  const control::WbcSettings wbc;
  const planning::ConstraintParams cp;
  EXPECT_EQ(s.tuning.payload_weights.q_theta, pw.q_theta);
  EXPECT_EQ(s.tuning.robot_weights.q_pos, planning::RobotWeights{}.q_pos);
  EXPECT_EQ(s.tuning.wbc.kp_leg, wbc.kp_leg);
  EXPECT_EQ(s.tuning.wbc.hqp.max_iterations, wbc.hqp.max_iterations);
  EXPECT_EQ(s.tuning.constraints.friction.delta, cp.friction.delta);
  EXPECT_EQ(s.gait.swing_feedback_kz, planning::GaitParams{}.swing_feedback_kz);
  EXPECT_EQ(s.gait.swing_duration, planning::GaitParams{}.swing_duration);
}

// Every key has its own field: two keys writing one field would make one of them a no-op.
TEST(Tuning, EveryKeyHasItsOwnSlot) {
  ScenarioConfig s;
  std::set<const void*> slots;
  std::set<std::string> names;
  for (const TuningKey& k : TuningKeys()) {
    const void* p = k.number != nullptr ? static_cast<const void*>(k.number(s))
                    : k.integer != nullptr ? static_cast<const void*>(k.integer(s))
                                           : static_cast<const void*>(k.flag(s));
    EXPECT_TRUE(slots.insert(p).second) << k.table << "." << k.key << " shares a field";
    EXPECT_TRUE(names.insert(std::string(k.table) + "." + k.key).second) << k.table << "." << k.key << " twice";
    EXPECT_LT(k.min, k.max) << k.key;
  }
  EXPECT_GE(TuningKeys().size(), 70u);
}

// Each key, set in its table, lands in its field; the others keep their defaults.
TEST(Tuning, EveryKeyIsReadIntoItsField) {
  for (const TuningKey& k : TuningKeys()) {
    SCOPED_TRACE(std::string(k.table) + "." + k.key);
    std::array<double, 3> want{};
    std::string text = std::string(kScenario) + SetKey(k, &want);
    // Keep the cross-checked pairs valid: a lower bound raised above the default upper one.
    if (std::string(k.table) == "wbc" && std::string(k.key) == "fz_min") text += "fz_max = 9000.0\n";
    if (std::string(k.table) == "barrier.payload_height" && std::string(k.key) == "min") text += "max = 4.9\n";
    if (std::string(k.table) == "gait" && std::string(k.key) == "swing") text += "cycle = 4.9\n";
    ScenarioConfig s;
    ASSERT_NO_THROW(s = Parse(text)) << text << ErrorOf(text);
    switch (k.kind) {
      case TuningKind::kNumber: EXPECT_EQ(*k.number(s), want[0]); break;
      case TuningKind::kVector3:
        for (int i = 0; i < 3; ++i) EXPECT_EQ(k.number(s)[i], want[static_cast<std::size_t>(i)]);
        break;
      case TuningKind::kInteger: EXPECT_EQ(*k.integer(s), static_cast<int>(want[0])); break;
      case TuningKind::kBool: EXPECT_EQ(*k.flag(s), want[0] != 0.0); break;
    }
  }
}

// Out of range: refused with file:line, the full key and the range.
TEST(Tuning, OutOfRangeNamesFileLineKeyAndRange) {
  for (const TuningKey& k : TuningKeys()) {
    if (k.kind == TuningKind::kBool) continue;
    SCOPED_TRACE(std::string(k.table) + "." + k.key);
    const double bad = k.max + 1.0 + std::abs(k.max);
    const std::string value = k.kind == TuningKind::kInteger ? std::to_string(static_cast<long long>(bad))
                              : k.kind == TuningKind::kVector3 ? "[0.0, 0.0, " + TomlNumber(bad) + "]"
                                                               : TomlNumber(bad);
    const std::string msg = ErrorOf(std::string(kScenario) + "[" + k.table + "]\n" + k.key + " = " + value + "\n");
    const std::string full = std::string(k.table) + "." + k.key;
    EXPECT_NE(msg.find("test.toml:11:"), std::string::npos) << msg;
    EXPECT_NE(msg.find(full + ": "), std::string::npos) << msg;
    EXPECT_NE(msg.find("is out of range"), std::string::npos) << msg;
  }
  const std::string neg = ErrorOf(std::string(kScenario) + "[weights.payload]\nq_theta = [300, -1, 3000]\n");
  EXPECT_NE(neg.find("test.toml:11:"), std::string::npos) << neg;
  EXPECT_NE(neg.find("weights.payload.q_theta: element 1: -1 is out of range [0, 1e+06]"), std::string::npos) << neg;
  const std::string type = ErrorOf(std::string(kScenario) + "[wbc]\nkp_leg = \"stiff\"\n");
  EXPECT_NE(type.find("wbc.kp_leg: expected number"), std::string::npos) << type;
}

TEST(Tuning, UnknownKeysAndTablesAreRefused) {
  const std::string base = kScenario;
  std::string msg = ErrorOf(base + "[wbc]\nkp_legs = 40.0\n");
  EXPECT_NE(msg.find("test.toml:11:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key 'wbc.kp_legs'"), std::string::npos) << msg;
  msg = ErrorOf(base + "[weights.robots]\nq_pos = [1, 1, 1]\n");
  EXPECT_NE(msg.find("unknown key 'weights.robots' (known here: payload, robot)"), std::string::npos) << msg;
  msg = ErrorOf(base + "[barrier.friction]\nmu = 0.1\nbarrier_mu = 0.2\n");
  EXPECT_NE(msg.find("unknown key 'barrier.friction.barrier_mu'"), std::string::npos) << msg;
  msg = ErrorOf(base + "[wbc.hqp]\nmax_iterations = 2.5\n");
  EXPECT_NE(msg.find("wbc.hqp.max_iterations: expected integer"), std::string::npos) << msg;
}

TEST(Tuning, CrossChecksNameTheSecondKey) {
  const std::string base = kScenario;
  std::string msg = ErrorOf(base + "[wbc]\nfz_min = 50.0\nfz_max = 40.0\n");
  EXPECT_NE(msg.find("test.toml:12:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("wbc.fz_max: fz_min 50.0 N must be below fz_max 40.0 N"), std::string::npos) << msg;
  msg = ErrorOf(base + "[barrier.payload_height]\nmin = 1.2\n");
  EXPECT_NE(msg.find("barrier.payload_height.max: min 1.2 m must be below max"), std::string::npos) << msg;
  msg = ErrorOf(base + "[gait]\ncycle = 0.6\nswing = 0.3\n");
  EXPECT_NE(msg.find("gait.swing: two swing phases must fit in one cycle"), std::string::npos) << msg;
}

TEST(Tuning, TomlNumberReadsBackExactly) {
  for (const double v : {500.0, 0.001, 1e-10, 50e-3, 0.1 + 0.2, -0.2, 3.141592653589793, 1e6, 0.0}) {
    const std::string text = TomlNumber(v);
    EXPECT_NE(text.find_first_of(".e"), std::string::npos) << text;  // a TOML float
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), v) << text;
  }
  EXPECT_EQ(TomlNumber(500.0), "500.0");
  EXPECT_EQ(TomlNumber(0.001), "0.001");
}

// print → load → print: identical text, for a scenario with changed tuning and the shipped ones.
TEST(Tuning, WrittenScenarioReadsBackToTheSameText) {
  std::string changed = std::string(kScenario) +
                        "[weights.payload]\nq_theta = [300.0, 2500.5, 2999.0]\n"
                        "[wbc]\nkp_leg = 42.5\n[wbc.hqp]\nwarm_start = false\n"
                        "[gait]\ntype = \"stand\"\nswing_feedback_kz = 15.0\n";
  changed.replace(changed.find("robots = 1"), 0, "description = \"a \\\"quoted\\\" \\\\ text\"\n");
  const ScenarioConfig s = Parse(changed);
  const std::string first = WriteScenario(s);
  const ScenarioConfig back = Parse(first);
  EXPECT_EQ(WriteScenario(back), first);
  EXPECT_EQ(back.description, "a \"quoted\" \\ text");
  EXPECT_EQ(back.tuning.payload_weights.q_theta.y(), 2500.5);
  EXPECT_EQ(back.tuning.wbc.kp_leg, 42.5);
  EXPECT_FALSE(back.tuning.wbc.hqp.warm_start);
  EXPECT_EQ(back.gait.type, planning::GaitType::kStand);
  EXPECT_EQ(back.gait.swing_feedback_kz, 15.0);
  EXPECT_NE(first.find("[weights.payload]\n"), std::string::npos) << first;
  EXPECT_NE(first.find("q_theta = [300.0, 2500.5, 2999.0]\n"), std::string::npos) << first;

  const char* src = std::getenv("ACLM_SOURCE_DIR");
  ASSERT_NE(src, nullptr) << "ACLM_SOURCE_DIR not set (run through ctest)";
  const ConfigSearchPath search({std::string(src) + "/firmware/config"}, "");
  for (const std::string& name : search.List("scenarios")) {
    SCOPED_TRACE(name);
    const ScenarioConfig file = LoadScenario(search.Find("scenarios", name));
    const std::string text = WriteScenario(file);
    EXPECT_EQ(WriteScenario(Parse(text)), text);
    // The payload tilt weight, a documented departure from the authors' configuration, shows.
    std::ostringstream q;
    q << "q_theta = [" << TomlNumber(file.tuning.payload_weights.q_theta.x()) << ", "
      << TomlNumber(file.tuning.payload_weights.q_theta.y()) << ", "
      << TomlNumber(file.tuning.payload_weights.q_theta.z()) << "]";
    EXPECT_NE(text.find("[weights.payload]\n" "q_pos"), std::string::npos);
    EXPECT_NE(text.find(q.str()), std::string::npos) << text;
  }
}

// docs/configuration.md's tuning table is TuningKeysMarkdown() (regenerate it with
// `aclm run --print-config-keys`).
TEST(Tuning, DocsTableIsGeneratedFromTheKeys) {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  ASSERT_NE(src, nullptr);
  std::ifstream in(std::string(src) + "/docs/configuration.md");
  ASSERT_TRUE(in.good());
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string doc = buf.str();
  const std::string begin = "<!-- tuning-keys: begin (aclm run --print-config-keys) -->\n";
  const std::string end = "<!-- tuning-keys: end -->";
  const auto b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos) << "docs/configuration.md lacks " << begin;
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), TuningKeysMarkdown());
}

}  // namespace
}  // namespace aclm::firmware

#include "aclm/firmware/config/config.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include "aclm/base/install_dirs.h"

namespace aclm::firmware {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

Mat3 ReadInertia(TomlTable& t, const char* key) {
  const auto rows = t.Vectors<3>(key, 3, 3, -1e4, 1e4);
  Mat3 m{};
  for (int r = 0; r < 3; ++r) m[r] = rows[r];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (std::abs(m[r][c] - m[c][r]) > 1e-9) t.Fail(key, "inertia must be symmetric");
    }
    if (m[r][r] <= 0) t.Fail(key, "inertia diagonal must be positive");
  }
  // Positive definite (Sylvester) and the triangle inequality of principal moments is
  // implied for physical bodies; check definiteness only.
  const double d2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
  const double d3 = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                    m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                    m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (d2 <= 0 || d3 <= 0) t.Fail(key, "inertia must be positive definite");
  return m;
}

// Names go into file names, the generated MJCF and the logs: a plain identifier of letters,
// digits, '-', '_' and '.', not starting with '.', at most 64 characters (nothing to escape,
// no path). Throws ConfigError naming the key.
std::string Identifier(const TomlTable& t, std::string_view key, std::string v) {
  bool ok = !v.empty() && v.size() <= 64 && v[0] != '.';
  for (const char c : v) {
    ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                c == '_' || c == '.');
  }
  if (!ok) {
    t.Fail(key, "'" + v + "' must be 1-64 letters, digits, '-', '_' or '.' (not starting with '.'): it is used "
                "in file names and the generated MJCF");
  }
  return v;
}

}  // namespace

RobotConfig ParseRobot(TomlTable root) {
  RobotConfig r;
  r.name = Identifier(root, "name", root.String("name"));
  r.description = root.String("description", "");
  // A model file next to the binary (models/) or in the source tree: a file name, never a path.
  r.mjcf = Identifier(root, "mjcf", root.String("mjcf", "b1_z1.xml"));
  if (r.mjcf.size() < 5 || r.mjcf.compare(r.mjcf.size() - 4, 4, ".xml") != 0) {
    root.Fail("mjcf", "'" + r.mjcf + "' must be an MJCF file name ending in .xml (found in models/)");
  }

  TomlTable body = root.Table("body");
  r.mass = body.Number("mass", 1.0, 500.0);
  r.inertia = ReadInertia(body, "inertia");
  r.com_height = body.Number("com_height", 0.1, 2.0);
  r.collision_radius = body.Number("collision_radius", 0.0, 2.0, 0.45);
  if (body.Has("collision_spheres")) r.collision_spheres = body.Vectors<3>("collision_spheres", 1, 4, -2.0, 2.0);
  body.Finish();

  TomlTable legs = root.Table("legs");
  const auto hips = legs.Vectors<3>("hip_offsets", 4, 4, -2.0, 2.0);
  const auto feet = legs.Vectors<2>("nominal_feet", 4, 4, -2.0, 2.0);
  for (int i = 0; i < 4; ++i) {
    r.hip_offsets[i] = hips[i];
    r.nominal_feet[i] = feet[i];
  }
  r.friction_coeff = legs.Number("friction_coeff", 0.05, 2.0, 0.5);
  legs.Finish();
  // Feet in LF, RF, LH, RH order: front feet ahead, left feet on the left.
  if (!(hips[0][0] > 0 && hips[1][0] > 0 && hips[2][0] < 0 && hips[3][0] < 0 && hips[0][1] > 0 &&
        hips[2][1] > 0 && hips[1][1] < 0 && hips[3][1] < 0)) {
    legs.Fail("hip_offsets", "must be in LF, RF, LH, RH order (x > 0 front, y > 0 left)");
  }

  TomlTable arm = root.Table("arm");
  r.arm_base = arm.Vector<3>("base", -2.0, 2.0);
  r.arm_reach = arm.Number("reach", 0.1, 3.0);
  arm.Finish();
  root.Finish();
  return r;
}

PayloadConfig ParsePayload(TomlTable root) {
  PayloadConfig p;
  p.name = Identifier(root, "name", root.String("name"));
  p.description = root.String("description", "");
  p.shape = root.String("shape", {"box", "table", "stretcher", "frame"});
  p.size = root.Vector<3>("size", 0.01, 10.0);
  p.mass = root.Number("mass", 0.01, 500.0);
  p.inertia = ReadInertia(root, "inertia");
  p.collision_radius = root.Number("collision_radius", 0.0, 5.0, 0.5);
  if (root.Has("collision_spheres")) p.collision_spheres = root.Vectors<3>("collision_spheres", 1, 4, -5.0, 5.0);
  for (TomlTable h : root.Tables("handles", 1, 8)) {
    HandleConfig hc;
    hc.offset = h.Vector<3>("offset", -10.0, 10.0);
    hc.yaw = h.Number("yaw", -2 * kPi, 2 * kPi, 0.0);
    h.Finish();
    p.handles.push_back(hc);
  }
  root.Finish();
  return p;
}

TerrainConfig ParseTerrain(TomlTable root) {
  TerrainConfig t;
  t.name = Identifier(root, "name", root.String("name"));
  t.description = root.String("description", "");
  t.ground_height = root.Number("ground_height", -10.0, 10.0, 0.0);
  t.friction_coeff = root.Number("friction_coeff", 0.05, 2.0, 0.5);
  t.perceptive = root.Bool("perceptive", false);
  for (TomlTable p : root.Tables("primitives", 0, 64)) {
    TerrainPrimitive tp;
    tp.type = p.String("type", {"box", "slope", "gap", "annulus"});
    tp.center = p.Vector<3>("center", -100.0, 100.0);
    tp.size = p.Vector<3>("size", 0.0, 100.0);
    tp.yaw = p.Number("yaw", -2 * kPi, 2 * kPi, 0.0);
    tp.angle = p.Number("angle", -0.6, 0.6, 0.0);
    if (tp.type == "slope" && tp.angle == 0.0) p.Fail("angle", "a slope needs a non-zero angle");
    p.Finish();
    t.primitives.push_back(tp);
  }
  for (TomlTable o : root.Tables("obstacles", 0, 64)) {
    ObstacleConfig oc;
    oc.type = o.String("type", {"cylinder", "sphere"});
    oc.center = o.Vector<3>("center", -100.0, 100.0);
    oc.radius = o.Number("radius", 0.01, 10.0);
    oc.height = o.Number("height", 0.0, 10.0, 1.0);
    o.Finish();
    t.obstacles.push_back(oc);
  }
  root.Finish();
  return t;
}

namespace {
std::string ShortNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}
}  // namespace

ScenarioConfig ParseScenario(TomlTable root) {
  ScenarioConfig s;
  s.name = Identifier(root, "name", root.String("name"));
  s.description = root.String("description", "");
  s.robot = root.String("robot", "b1-z1");
  s.robots = static_cast<int>(root.Integer("robots", 1, 8));
  s.payload = root.String("payload", "");
  s.terrain = root.String("terrain", "flat");
  s.duration = root.Number("duration", 0.01, 3600.0);
  // A team that is told to walk at 0 m/s never reaches its goal: 0 is refused.
  s.speed = root.Number("speed", 0.01, 2.0, 0.3);
  s.yaw_rate = root.Number("yaw_rate", 0.0, 2.0, 0.3);
  s.speed_ramp = root.Number("speed_ramp", 0.0, 10.0, 0.5);
  s.reference_lag = root.Number("reference_lag", 0.0, 10.0, 0.0);

  TomlTable start = root.Table("start");
  s.start_position = start.Vector<3>("position", -100.0, 100.0);
  s.start_yaw = start.Number("yaw", -2 * kPi, 2 * kPi, 0.0);
  const auto formation = start.Vectors<4>("formation", 1, 8, -10.0, 10.0);
  s.formation.assign(formation.begin(), formation.end());
  start.Finish();
  if (static_cast<int>(s.formation.size()) != s.robots) {
    root.Fail("robots", "the team has " + std::to_string(s.robots) + " robots but start.formation has " +
                            std::to_string(s.formation.size()) + " entries");
  }

  for (TomlTable w : root.Tables("waypoints", 1, 64)) {
    WaypointConfig wc;
    wc.position = w.Vector<3>("position", -100.0, 100.0);
    wc.yaw = w.Number("yaw", -8 * kPi, 8 * kPi, 0.0);
    w.Finish();
    s.waypoints.push_back(wc);
  }

  if (root.Has("mpc")) {
    TomlTable m = root.Table("mpc");
    s.mpc.horizon = m.Number("horizon", 0.1, 5.0, s.mpc.horizon);
    s.mpc.dt = m.Number("dt", 0.001, 0.1, s.mpc.dt);
    s.mpc.rate_hz = m.Number("rate_hz", 1.0, 500.0, s.mpc.rate_hz);
    planning::AdmmSettings& admm = s.mpc.admm;
    admm.max_iterations = static_cast<int>(m.Integer("admm_iterations", 1, 100, admm.max_iterations));
    admm.sqp.max_iterations = static_cast<int>(m.Integer("sqp_iterations", 1, 100, admm.sqp.max_iterations));
    admm.rho = m.Number("rho", 1e-6, 1e6, admm.rho);
    admm.tolerance = m.Number("tolerance", 1e-9, 1.0, admm.tolerance);
    admm.dual_tail_hold = static_cast<int>(m.Integer("dual_tail_hold", 0, 1000, admm.dual_tail_hold));
    const std::string metric = m.String("stopping_metric", planning::ToString(admm.stopping_metric),
                                        {planning::ToString(planning::ResidualMetric::kPaper),
                                         planning::ToString(planning::ResidualMetric::kRootSumSquares),
                                         planning::ToString(planning::ResidualMetric::kBoth)});
    for (const planning::ResidualMetric r : planning::kResidualMetrics)
      if (metric == planning::ToString(r)) admm.stopping_metric = r;
    s.mpc.latency = m.Number("latency", 0.0, 1.0, s.mpc.latency);
    const double nodes = s.mpc.horizon / s.mpc.dt;
    if (std::abs(nodes - std::round(nodes)) > 1e-6) {
      m.Fail("dt", "horizon / dt must be a whole number of nodes");
    }
    if (admm.dual_tail_hold > static_cast<int>(std::round(nodes))) {
      m.Fail("dual_tail_hold", "must not exceed the horizon's nodes (horizon / dt = " +
                                   std::to_string(static_cast<int>(std::round(nodes))) + ")");
    }
    m.Finish();
  }
  if (root.Has("gait")) {
    TomlTable g = root.Table("gait");
    const std::string type = g.String("type", ToString(s.gait.type), {"stand", "trot"});
    s.gait.type = type == "stand" ? planning::GaitType::kStand : planning::GaitType::kTrot;
    ReadTuningTable(g, "gait", &s);
    g.Finish();
  }
  // Tuning (tuning.h): keys, ranges and defaults from TuningKeys().
  for (const char* table : {"weights", "barrier", "wbc"}) {
    if (!root.Has(table)) continue;
    TomlTable t = root.Table(table);
    ReadTuningTable(t, table, &s);
    t.Finish();
  }
  if (root.Has("safety")) {
    TomlTable f = root.Table("safety");
    s.safety.max_tilt = f.Number("max_tilt", 0.05, 1.5, s.safety.max_tilt);
    s.safety.plan_stale_after = f.Number("plan_stale_after", 0.001, 10.0, s.safety.plan_stale_after);
    s.safety.mpc_overrun_limit =
        static_cast<int>(f.Integer("mpc_overrun_limit", 1, 1000, s.safety.mpc_overrun_limit));
    f.Finish();
  }
  // A plan is at most one MPC period plus the modelled latency old when the next one lands: a
  // shorter stale limit would hold the team between every two plans.
  const double plan_gap = 1.0 / s.mpc.rate_hz + s.mpc.latency;
  if (s.safety.plan_stale_after <= plan_gap) {
    TomlTable f = root.Has("safety") ? root.Table("safety") : root;
    f.Fail(root.Has("safety") ? "plan_stale_after" : "safety",
           "plan_stale_after " + ShortNumber(s.safety.plan_stale_after) + " s must exceed 1/mpc.rate_hz + mpc.latency = " +
               ShortNumber(plan_gap) + " s (else the team holds between two plans)");
  }
  if (root.Has("model_error")) {
    TomlTable e = root.Table("model_error");
    s.model_error.payload_mass = e.Number("payload_mass", -0.9, 4.0, s.model_error.payload_mass);
    s.model_error.payload_inertia = e.Number("payload_inertia", -0.9, 4.0, s.model_error.payload_inertia);
    e.Finish();
  }
  if (root.Has("identification")) {
    TomlTable t = root.Table("identification");
    IdentificationConfig& c = s.identification;
    control::estimation::PayloadIdSettings& p = c.settings;
    c.enabled = t.Bool("enabled", c.enabled);
    p.cutoff_hz = t.Number("cutoff_hz", 0.1, 20.0, p.cutoff_hz);  // ≤ a fifth of the 100 Hz sample rate
    p.forgetting_s = t.Number("forgetting_s", 0.5, 1e4, p.forgetting_s);
    p.force_std = t.Number("force_std", 1e-3, 1e3, p.force_std);
    p.torque_std = t.Number("torque_std", 1e-3, 1e3, p.torque_std);
    p.mass_prior_std = t.Number("mass_prior_std", 1e-3, 1e3, p.mass_prior_std);
    p.com_prior_std = t.Number("com_prior_std", 1e-4, 10.0, p.com_prior_std);
    p.inertia_prior_std = t.Number("inertia_prior_std", 1e-3, 1e3, p.inertia_prior_std);
    p.mass_ratio_min = t.Number("mass_ratio_min", 0.01, 1.0, p.mass_ratio_min);
    p.mass_ratio_max = t.Number("mass_ratio_max", 1.0, 100.0, p.mass_ratio_max);
    p.inertia_ratio_min = t.Number("inertia_ratio_min", 0.01, 1.0, p.inertia_ratio_min);
    p.inertia_ratio_max = t.Number("inertia_ratio_max", 1.0, 100.0, p.inertia_ratio_max);
    p.com_max = t.Number("com_max", 0.0, 10.0, p.com_max);
    p.settle_s = t.Number("settle_s", 0.0, 10.0, p.settle_s);
    p.mass_identified_std = t.Number("mass_identified_std", 1e-4, 1.0, p.mass_identified_std);
    p.inertia_identified_std = t.Number("inertia_identified_std", 1e-4, 10.0, p.inertia_identified_std);
    t.Finish();
  }
  if (root.Has("link")) {
    TomlTable t = root.Table("link");
    LinkConfig& l = s.link;
    l.lcm = t.String("transport", l.lcm ? "lcm" : "in_process", {"in_process", "lcm"}) == "lcm";
    l.loss = t.Number("loss", 0.0, 1.0, l.loss);
    l.delay_min = t.Number("delay_min", 0.0, 1.0, l.delay_min);
    l.delay_max = t.Number("delay_max", 0.0, 1.0, l.delay_max);
    l.deadline = t.Number("deadline", 1e-5, 1.0, l.deadline);
    l.duplicate = t.Number("duplicate", 0.0, 1.0, l.duplicate);
    l.seed = static_cast<std::uint64_t>(t.Integer("seed", 0, std::int64_t{1} << 53, static_cast<std::int64_t>(l.seed)));
    l.partition_robot = static_cast<int>(t.Integer("partition_robot", -1, kMaxRobots - 1, l.partition_robot));
    l.partition_from = t.Number("partition_from", 0.0, 1e6, l.partition_from);
    l.partition_to = t.Number("partition_to", 0.0, 1e6, l.partition_to);
    l.silence_after = t.Number("silence_after", 0.01, 10.0, l.silence_after);
    l.miss_limit = t.Number("miss_limit", 0.01, 1.0, l.miss_limit);
    const char* bad_key = "transport";
    const std::string err = LinkConfigError(l, s.robots, &bad_key);
    if (!err.empty()) t.Fail(bad_key, err);
    t.Finish();
  }
  if (root.Has("wrench")) {
    TomlTable w = root.Table("wrench");
    const std::string mode = w.String("mode", ToString(s.wrench_mode), {"full", "force", "torque_x"});
    (void)ParseHandleWrenchMode(mode, &s.wrench_mode);  // String() allowed only these
    w.Finish();
  }
  if (root.Has("telemetry")) {
    TomlTable t = root.Table("telemetry");
    s.telemetry.lcm_url = t.String("lcm_url", s.telemetry.lcm_url);
    s.telemetry.rate_hz = t.Number("rate_hz", 0.1, 500.0, s.telemetry.rate_hz);
    bool known = false;
    for (const char* provider : {"udpm://", "memq://", "file://", "tcpq://"}) {
      known = known || s.telemetry.lcm_url.rfind(provider, 0) == 0;
    }
    if (!known) {
      t.Fail("lcm_url", "'" + s.telemetry.lcm_url + "' is not an LCM URL: allowed providers udpm://, memq://, file://, tcpq://");
    }
    t.Finish();
  }
  if (root.Has("commands")) {
    TomlTable c = root.Table("commands");
    s.commands.key_file = c.String("key_file", "");
    s.commands.sequence_file = c.String("sequence_file", "");
    s.commands.window_s = c.Number("window_s", 0.1, 60.0, s.commands.window_s);
    if (s.commands.key_file.empty() && !s.commands.sequence_file.empty()) {
      c.Fail("sequence_file", "is set without a key_file (the sequences belong to a key)");
    }
    c.Finish();
  }
  root.Finish();
  return s;
}

namespace {
template <typename T, typename F>
T LoadWith(const std::string& path, F parse) {
  TomlDocument doc = TomlDocument::Load(path);
  return parse(doc.Root());
}
}  // namespace

RobotConfig LoadRobot(const std::string& path) { return LoadWith<RobotConfig>(path, ParseRobot); }
PayloadConfig LoadPayload(const std::string& path) {
  return LoadWith<PayloadConfig>(path, ParsePayload);
}
TerrainConfig LoadTerrain(const std::string& path) {
  return LoadWith<TerrainConfig>(path, ParseTerrain);
}
ScenarioConfig LoadScenario(const std::string& path) {
  return LoadWith<ScenarioConfig>(path, ParseScenario);
}

ConfigSearchPath::ConfigSearchPath(std::vector<std::string> extra_dirs, const std::string& exe_path)
    : dirs_(std::move(extra_dirs)) {
  for (std::string& d : base::DataDirs(base::InstallDirsForExe(exe_path), "config")) {
    dirs_.push_back(std::move(d));
  }
}

ConfigSearchPath ConfigSearchPath::ForThisProcess(std::vector<std::string> extra_dirs) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ConfigSearchPath(std::move(extra_dirs), ec ? std::string() : exe.string());
}

std::vector<std::string> ConfigSearchPath::WithExperimental(std::vector<std::string> extra_dirs) {
  const ConfigSearchPath base = ForThisProcess(extra_dirs);
  for (const std::string& d : base.dirs()) extra_dirs.push_back((fs::path(d) / "experimental").string());
  return extra_dirs;
}

std::string ConfigSearchPath::Find(const std::string& kind, const std::string& name) const {
  if (name.empty() || name.find('/') != std::string::npos || name.find("..") != std::string::npos) {
    throw ConfigError("invalid " + kind + " name '" + name + "' (a file stem, no '/')");
  }
  std::string searched;
  for (const std::string& d : dirs_) {
    const fs::path p = fs::path(d) / kind / (name + ".toml");
    if (fs::is_regular_file(p)) return p.string();
    searched += "\n  " + p.string();
  }
  std::string known;
  for (const std::string& n : List(kind)) known += (known.empty() ? "" : ", ") + n;
  throw ConfigError("no " + kind + " named '" + name + "'; searched:" + searched +
                    "\n  available: " + (known.empty() ? std::string("none") : known));
}

std::vector<std::string> ConfigSearchPath::List(const std::string& kind) const {
  std::set<std::string> names;
  for (const std::string& d : dirs_) {
    std::error_code ec;
    const fs::path dir = fs::path(d) / kind;
    if (!fs::is_directory(dir, ec)) continue;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().extension() == ".toml") names.insert(entry.path().stem().string());
    }
  }
  return {names.begin(), names.end()};
}

namespace {
ResolvedScenario Resolve(const ConfigSearchPath& search, ScenarioConfig scenario, std::string file) {
  ResolvedScenario r;
  r.scenario_file = std::move(file);
  r.robot = LoadRobot(search.Find("robots", scenario.robot));
  r.terrain = LoadTerrain(search.Find("terrains", scenario.terrain));
  if (!scenario.payload.empty()) {
    r.payload = LoadPayload(search.Find("payloads", scenario.payload));
    if (static_cast<int>(r.payload.handles.size()) != scenario.robots) {
      throw ConfigError(r.scenario_file + ": robots = " + std::to_string(scenario.robots) +
                        " but payload '" + r.payload.name + "' has " +
                        std::to_string(r.payload.handles.size()) +
                        " handles (one robot per handle)");
    }
  }
  r.scenario = std::move(scenario);
  return r;
}
}  // namespace

ResolvedScenario ResolveScenario(const ConfigSearchPath& search, const std::string& name) {
  const std::string file = search.Find("scenarios", name);
  return Resolve(search, LoadScenario(file), file);
}

ResolvedScenario ResolveScenarioFile(const ConfigSearchPath& search, const std::string& path) {
  return Resolve(search, LoadScenario(path), path);
}

const char* ToString(HandleWrenchMode m) {
  switch (m) {
    case HandleWrenchMode::kFull: return "full";
    case HandleWrenchMode::kForce: return "force";
    case HandleWrenchMode::kTorqueX: return "torque_x";
  }
  return "full";
}

bool ParseHandleWrenchMode(const std::string& text, HandleWrenchMode* mode) {
  for (HandleWrenchMode m : {HandleWrenchMode::kFull, HandleWrenchMode::kForce, HandleWrenchMode::kTorqueX}) {
    if (text == ToString(m)) {
      *mode = m;
      return true;
    }
  }
  return false;
}

PayloadConfig ModelledPayload(const ResolvedScenario& s) {
  PayloadConfig p = s.payload;
  const ModelErrorConfig& e = s.scenario.model_error;
  // Scaled only when an error is set, so that a run without one uses the file's numbers
  // bit for bit (× 1.0 is exact, but the branch says so).
  if (e.payload_mass != 0.0) p.mass *= 1.0 + e.payload_mass;
  if (e.payload_inertia != 0.0) {
    for (Vec3& row : p.inertia) {
      for (double& v : row) v *= 1.0 + e.payload_inertia;
    }
  }
  return p;
}

std::string LinkConfigError(const LinkConfig& l, int robots, const char** key) {
  const char* unused = nullptr;
  const char*& k = key != nullptr ? *key : unused;
  k = "delay_min";
  if (l.delay_min > l.delay_max) {
    return "[link] delay_min " + ShortNumber(l.delay_min) + " s exceeds delay_max " + ShortNumber(l.delay_max) + " s";
  }
  k = "partition_robot";
  if (l.partition_robot >= robots) {
    return "[link] partition_robot " + std::to_string(l.partition_robot) + " is not a robot of this team of " +
           std::to_string(robots);
  }
  k = "partition_from";
  if (l.partition_robot >= 0 && !(l.partition_from < l.partition_to)) {
    return "[link] partition_from " + ShortNumber(l.partition_from) + " s must be before partition_to " +
           ShortNumber(l.partition_to) + " s";
  }
  k = "transport";
  const bool faults = l.loss > 0.0 || l.delay_max > 0.0 || l.duplicate > 0.0 || l.partition_robot >= 0;
  if (faults && !l.lcm) return "[link] faults need transport = \"lcm\" (in_process copies every iterate)";
  return "";
}

}  // namespace aclm::firmware

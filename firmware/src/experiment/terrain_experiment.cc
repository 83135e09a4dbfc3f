// One terrain-experiment run's result, table, JSON row and series CSV (terrain_experiment.h).
#include "aclm/firmware/experiment/terrain_experiment.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "aclm/hal/types.h"

namespace aclm::firmware {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

double WrapPi(double a) {
  return std::remainder(a, 2.0 * 3.14159265358979323846);
}

}  // namespace

SeriesStats FiniteStats(const std::vector<double>& samples, double scale) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (double x : samples) {
    if (std::isfinite(x)) v.push_back(x * scale);
  }
  SeriesStats s;
  s.p95 = Quantile(v, 0.95);
  s.summary = Summarize(std::move(v));
  return s;
}

JointMarginMin MinJointMargin(const RunSeries& s) {
  JointMarginMin m;
  m.margin = kNaN;
  m.t = kNaN;
  for (std::size_t k = 0; k < s.joint_margin.size(); ++k) {
    const double v = s.joint_margin[k];
    if (!std::isfinite(v) || s.margin_joint[k] < 0) continue;
    if (m.joint < 0 || v < m.margin) {
      m.margin = v;
      m.robot = s.margin_robot[k];
      m.joint = s.margin_joint[k];
      m.t = s.t[k];
    }
  }
  return m;
}

double TimeToGoal(const RunSeries& s, double goal_x, double goal_y, double goal_yaw, const ExperimentCriteria& c) {
  // Walk back from the end while the payload is within the bounds.
  double first = kNaN;
  for (std::size_t k = s.size(); k-- > 0;) {
    const double dx = s.payload_x[k] - goal_x, dy = s.payload_y[k] - goal_y;
    const double pos = std::sqrt(dx * dx + dy * dy);
    const double yaw = std::abs(WrapPi(s.payload_yaw[k] - goal_yaw));
    // Written so that NaN counts as outside.
    if (!(pos <= c.goal_pos_tol && yaw <= c.goal_yaw_tol)) break;
    first = s.t[k];
  }
  return first;
}

RunOptions ExperimentRunOptions(const std::string& scenario, const std::vector<std::string>& config_dirs,
                                double duration, std::uint64_t seed, double noise, const std::string& out_dir,
                                const std::string& stem, bool run_after_fault) {
  const std::filesystem::path dir(out_dir);
  RunOptions ro;
  ro.hal = "sim";
  ro.clock = "sim";
  ro.scenario = scenario;
  ro.config_dirs = config_dirs;
  ro.duration = duration;
  ro.seed = seed;
  ro.noise = noise;
  ro.ground_truth = false;  // the estimator in the loop
  ro.telemetry = false;     // no LCM traffic from a batch of runs (not read by the loops)
  ro.quiet = true;
  ro.log = (dir / (stem + ".csv")).string();
  ro.render = (dir / (stem + ".png")).string();
  ro.record_series = true;
  ro.stop_on_fault = !run_after_fault;
  return ro;
}

std::string JoinSeeds(const std::vector<std::uint64_t>& seeds) {
  std::string out;
  for (std::uint64_t x : seeds) out += (out.empty() ? "" : ",") + std::to_string(x);
  return out;
}

BenchMeta ExperimentMeta(const std::string& experiment, double noise, double duration,
                         const std::vector<std::uint64_t>& seeds) {
  BenchMeta meta;
  meta.clock = "sim";
  meta.threads = 0;
  meta.extra["experiment"] = experiment;
  meta.extra["hal"] = "sim";
  meta.extra["estimator"] = "in the loop";
  meta.extra["noise"] = std::to_string(noise);
  meta.extra["duration_override_s"] = std::to_string(duration);
  meta.extra["seeds"] = JoinSeeds(seeds);
  return meta;
}

bool WriteExperimentJson(const char* command, const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  bool written = f != nullptr && std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (f != nullptr && std::fclose(f) != 0) written = false;
  if (!written) {
    std::fprintf(stderr, "%s: --json '%s': cannot write it\n", command, path.c_str());
    return false;
  }
  std::printf("%s: wrote %s\n", command, path.c_str());
  return true;
}

bool ResolveExperimentScenario(const char* command, const std::vector<std::string>& config_dirs,
                               const std::string& scenario, ResolvedScenario* out) {
  try {
    *out = ResolveScenario(ConfigSearchPath::ForThisProcess(config_dirs), scenario);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: --scenario '%s': %s\n", command, scenario.c_str(), e.what());
    return false;
  }
  return true;
}

bool MakeOutDir(const char* command, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    std::fprintf(stderr, "%s: --out-dir '%s': cannot create it (%s)\n", command, dir.c_str(), ec.message().c_str());
    return false;
  }
  return true;
}

bool RunChildJobs(const char* command, std::size_t count, int jobs,
                  const std::function<std::vector<std::string>(std::size_t)>& args_of,
                  const std::function<std::string(std::size_t)>& log_of,
                  const std::function<void(std::size_t, int)>& on_done) {
  const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<pid_t> pid_of(count, -1);
  std::size_t next = 0, running = 0, finished = 0;
  while (finished < count) {
    while (running < static_cast<std::size_t>(jobs) && next < count) {
      const std::size_t i = next++;
      std::vector<std::string> args = args_of(i);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(exe.c_str()));
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      const std::string log = log_of(i);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      posix_spawn_file_actions_adddup2(&fa, 1, 2);
      pid_t pid = -1;
      const int err = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      if (err != 0) {
        std::fprintf(stderr, "%s: --jobs: cannot start %s: %s\n", command, exe.c_str(), std::strerror(err));
        return false;
      }
      pid_of[i] = pid;
      ++running;
    }
    int status = 0;
    const pid_t done = waitpid(-1, &status, 0);
    if (done < 0) {
      if (errno == EINTR) continue;
      std::fprintf(stderr, "%s: --jobs: waitpid: %s\n", command, std::strerror(errno));
      return false;
    }
    for (std::size_t i = 0; i < count; ++i) {
      if (pid_of[i] != done) continue;
      pid_of[i] = -1;
      --running;
      ++finished;
      on_done(i, status);
    }
  }
  return true;
}

TerrainRun EvaluateRun(const std::string& scenario, const std::string& terrain, std::uint64_t seed, double noise,
                       const RunResult& r, const ExperimentCriteria& c) {
  TerrainRun run;
  run.scenario = scenario;
  run.terrain = terrain;
  run.robots = r.robots;
  run.seed = seed;
  run.noise = noise;
  run.duration = r.sim_time;
  run.exit_code = r.exit_code;
  // RunTeam's goal error is −1 without a payload (nothing to measure against the goal).
  run.payload = r.goal_pos_err >= 0.0;

  // The state machine's record: faults, damping after the team began to carry, carry reached.
  std::int64_t first_carry_ns = -1;
  std::vector<bool> carried(static_cast<std::size_t>(std::max(r.robots, 0)), false);
  for (const Transition& tr : r.transitions) {
    if (tr.to != Mode::kCarry) continue;
    if (first_carry_ns < 0 || tr.t_ns < first_carry_ns) first_carry_ns = tr.t_ns;
    if (tr.robot >= 0 && tr.robot < r.robots) carried[static_cast<std::size_t>(tr.robot)] = true;
  }
  for (const Transition& tr : r.transitions) {
    if (tr.to == Mode::kFault) {
      // The transition's own reason (robot, joint, value, limit), the trigger when it has none.
      char line[320];
      std::snprintf(line, sizeof(line), "robot %d %s -> fault (%s) at %.2f s", tr.robot, ToString(tr.from),
                    tr.reason[0] != '\0' ? tr.reason.data() : ToString(tr.why), static_cast<double>(tr.t_ns) * 1e-9);
      run.faults.emplace_back(line);
    }
    if (tr.to == Mode::kDamping && first_carry_ns >= 0 && tr.t_ns > first_carry_ns) ++run.damping_entries;
  }
  const bool all_carried = !carried.empty() && std::all_of(carried.begin(), carried.end(), [](bool b) { return b; });

  for (int i = 0; i < r.robots; ++i) {
    const RobotSummary& s = r.robot[static_cast<std::size_t>(i)];
    run.wbc_fallbacks += s.wbc_fallbacks;
    run.estimator_faults += s.estimator_faults;
    run.nan_commands += s.nan_commands;
  }
  for (const LoopProfile& lp : r.loops) {
    if (lp.name.rfind("wbc-", 0) == 0) {
      run.wbc_deadline_misses += lp.overruns;
      for (const StageProfile& sp : lp.stages) {
        if (sp.name == "compute") {
          run.wbc_compute_max_us = std::max(run.wbc_compute_max_us, static_cast<double>(sp.hist.max_ns()) * 1e-3);
        }
      }
    } else if (lp.name == "mpc") {
      run.mpc_deadline_misses += lp.overruns;
      for (const StageProfile& sp : lp.stages) {
        if (sp.name == "solve") run.mpc_solve_max_ms = static_cast<double>(sp.hist.max_ns()) * 1e-6;
      }
    }
  }

  // Goal and tracking: RunTeam's own numbers (final goal error, tracking maxima); the
  // series add the p95, the time to goal and the joint margins.
  const RunSeries& s = r.series;
  run.track_pos = FiniteStats(s.track_pos);
  const SeriesStats yaw = FiniteStats(s.track_ang, kRadToDeg);
  if (run.payload) {
    run.goal_err_m = r.goal_pos_err;
    run.goal_err_deg = r.goal_yaw_err * kRadToDeg;
    run.track_pos_max_m = r.payload_track_pos_max;
    run.track_pos_est_frame_max_m = r.payload_track_pos_est_frame_max;
    run.track_pos_p95_m = run.track_pos.p95;
    run.track_ang_max_deg = r.payload_track_ang_max * kRadToDeg;
    run.track_ang_p95_deg = yaw.p95;
    run.time_to_goal = TimeToGoal(s, r.goal[0], r.goal[1], r.goal_yaw, c);
  } else {
    run.goal_err_m = run.goal_err_deg = kNaN;
    run.track_pos_max_m = run.track_pos_p95_m = run.track_ang_max_deg = run.track_ang_p95_deg = kNaN;
    run.track_pos_est_frame_max_m = kNaN;
    run.time_to_goal = kNaN;
  }
  run.margin = MinJointMargin(s);
  if (run.margin.joint >= 0) {
    run.margin_joint = "robot " + std::to_string(run.margin.robot) + " " +
                       hal::kJointNames[static_cast<std::size_t>(run.margin.joint)];
  }

  // Success: no fault, no damping once carrying, every robot carried, the goal reached.
  std::string why;
  auto add = [&why](const std::string& w) { why += (why.empty() ? "" : "; ") + w; };
  if (r.exit_code != kExitOk) add("exit code " + std::to_string(r.exit_code));
  if (!run.faults.empty()) add(std::to_string(run.faults.size()) + " fault(s)");
  if (run.damping_entries > 0) add("damping while carrying");
  if (!all_carried) add("not every robot reached carry");
  if (run.payload && !(run.goal_err_m <= c.goal_pos_tol && run.goal_err_deg <= c.goal_yaw_tol * kRadToDeg)) {
    char g[96];
    std::snprintf(g, sizeof(g), "goal error %.3f m, %.2f deg", run.goal_err_m, run.goal_err_deg);
    add(g);
  }
  run.success = why.empty();
  run.failure = why;
  // A time to goal only for a success: a run that faults where its goal is its start (the
  // annular circle) is "within the bounds" until it stops.
  if (!run.success) run.time_to_goal = kNaN;
  return run;
}

BenchResult ToBenchResult(const TerrainRun& run) {
  BenchResult b;
  b.name = "terrains.payload_track_pos";
  b.unit = "m";
  b.stats = run.track_pos.summary;
  b.tags["scenario"] = run.scenario;
  b.tags["terrain"] = run.terrain;
  b.tags["robots"] = std::to_string(run.robots);
  b.tags["solver"] = "distributed";
  b.tags["metric"] = "payload_tracking";
  b.numbers["seed"] = static_cast<double>(run.seed);
  b.numbers["noise"] = run.noise;
  b.numbers["duration_s"] = run.duration;
  b.numbers["exit_code"] = run.exit_code;
  b.numbers["time_to_goal_s"] = run.time_to_goal;
  b.numbers["goal_err_m"] = run.goal_err_m;
  b.numbers["goal_err_deg"] = run.goal_err_deg;
  b.numbers["track_pos_max_m"] = run.track_pos_max_m;
  b.numbers["track_pos_est_frame_max_m"] = run.track_pos_est_frame_max_m;
  b.numbers["track_pos_p95_m"] = run.track_pos_p95_m;
  b.numbers["track_ang_max_deg"] = run.track_ang_max_deg;
  b.numbers["track_ang_p95_deg"] = run.track_ang_p95_deg;
  b.numbers["min_joint_margin_rad"] = run.margin.margin;
  b.numbers["min_joint_margin_t_s"] = run.margin.t;
  b.numbers["wbc_fallbacks"] = static_cast<double>(run.wbc_fallbacks);
  b.numbers["estimator_faults"] = static_cast<double>(run.estimator_faults);
  b.numbers["nan_commands"] = static_cast<double>(run.nan_commands);
  b.numbers["damping_entries"] = run.damping_entries;
  b.numbers["wbc_deadline_misses"] = static_cast<double>(run.wbc_deadline_misses);
  b.numbers["mpc_deadline_misses"] = static_cast<double>(run.mpc_deadline_misses);
  b.numbers["mpc_solve_max_ms"] = run.mpc_solve_max_ms;
  b.numbers["wbc_compute_max_us"] = run.wbc_compute_max_us;
  return b;
}

std::string TerrainJson(const BenchMeta& meta, const std::vector<TerrainRun>& runs) {
  BenchReport report(meta);
  for (const TerrainRun& run : runs) report.Add(ToBenchResult(run));
  // BenchReport writes tags as strings and numbers as doubles (NaN → null); the fields that
  // are not numbers are added here with their JSON types.
  nlohmann::ordered_json doc = nlohmann::ordered_json::parse(report.ToJson());
  nlohmann::ordered_json& rows = doc["results"];
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const TerrainRun& run = runs[k];
    nlohmann::ordered_json& j = rows[k];
    j["success"] = run.success;
    j["failure"] = run.failure;
    j["goal_checked"] = run.payload;
    j["min_joint_margin_joint"] = run.margin_joint;
    j["faults"] = run.faults;
    j["csv"] = run.csv;
    j["series_csv"] = run.series_csv;
    j["render"] = run.render;
  }
  return doc.dump(2);
}

std::vector<TerrainRun> TerrainRunsFromJson(const std::string& text) {
  const nlohmann::json doc = nlohmann::json::parse(text);  // throws on malformed input
  auto num = [](const nlohmann::json& j, const char* k) {
    const nlohmann::json& v = j.at(k);
    return v.is_null() ? kNaN : v.get<double>();
  };
  std::vector<TerrainRun> runs;
  for (const nlohmann::json& j : doc.at("results")) {
    TerrainRun r;
    r.scenario = j.at("scenario").get<std::string>();
    r.terrain = j.at("terrain").get<std::string>();
    r.robots = std::stoi(j.at("robots").get<std::string>());
    r.seed = static_cast<std::uint64_t>(num(j, "seed"));
    r.noise = num(j, "noise");
    r.duration = num(j, "duration_s");
    r.exit_code = static_cast<int>(num(j, "exit_code"));
    r.payload = j.at("goal_checked").get<bool>();
    r.success = j.at("success").get<bool>();
    r.failure = j.at("failure").get<std::string>();
    r.time_to_goal = num(j, "time_to_goal_s");
    r.goal_err_m = num(j, "goal_err_m");
    r.goal_err_deg = num(j, "goal_err_deg");
    r.track_pos_max_m = num(j, "track_pos_max_m");
    r.track_pos_p95_m = num(j, "track_pos_p95_m");
    r.track_ang_max_deg = num(j, "track_ang_max_deg");
    r.track_ang_p95_deg = num(j, "track_ang_p95_deg");
    Summary& t = r.track_pos.summary;
    t.n = j.at("n").get<std::int64_t>();
    t.median = num(j, "median");
    t.p90 = num(j, "p90");
    t.p99 = num(j, "p99");
    t.p999 = num(j, "p999");
    t.max = num(j, "max");
    r.track_pos.p95 = r.track_pos_p95_m;
    r.margin.margin = num(j, "min_joint_margin_rad");
    r.margin.t = num(j, "min_joint_margin_t_s");
    r.margin_joint = j.at("min_joint_margin_joint").get<std::string>();
    r.wbc_fallbacks = static_cast<std::int64_t>(num(j, "wbc_fallbacks"));
    r.estimator_faults = static_cast<std::int64_t>(num(j, "estimator_faults"));
    r.nan_commands = static_cast<std::int64_t>(num(j, "nan_commands"));
    r.faults = j.at("faults").get<std::vector<std::string>>();
    r.damping_entries = static_cast<int>(num(j, "damping_entries"));
    r.wbc_deadline_misses = static_cast<std::int64_t>(num(j, "wbc_deadline_misses"));
    r.mpc_deadline_misses = static_cast<std::int64_t>(num(j, "mpc_deadline_misses"));
    r.mpc_solve_max_ms = num(j, "mpc_solve_max_ms");
    r.wbc_compute_max_us = num(j, "wbc_compute_max_us");
    r.csv = j.at("csv").get<std::string>();
    r.series_csv = j.at("series_csv").get<std::string>();
    r.render = j.at("render").get<std::string>();
    runs.push_back(std::move(r));
  }
  return runs;
}

void PrintTerrainTable(std::FILE* out, const std::vector<TerrainRun>& runs) {
  std::fprintf(out, "%-34s %4s %-7s %8s %15s %15s %15s %-24s %5s %5s %s\n", "scenario", "seed", "result", "t_goal",
               "goal m / deg", "track max", "track p95", "min joint margin", "fallb", "miss", "faults / why");
  std::fprintf(out, "%-34s %4s %-7s %8s %15s %15s %15s %-24s %5s %5s\n", "", "", "", "s", "", "m / deg", "m / deg",
               "rad (robot joint)", "", "mpc/wbc");
  for (const TerrainRun& r : runs) {
    char t_goal[16], goal[32], tmax[32], tp95[32], margin[48], miss[24];
    if (std::isfinite(r.time_to_goal)) {
      std::snprintf(t_goal, sizeof(t_goal), "%.2f", r.time_to_goal);
    } else {
      std::snprintf(t_goal, sizeof(t_goal), "-");
    }
    if (r.payload) {
      std::snprintf(goal, sizeof(goal), "%.3f / %.2f", r.goal_err_m, r.goal_err_deg);
      std::snprintf(tmax, sizeof(tmax), "%.3f / %.2f", r.track_pos_max_m, r.track_ang_max_deg);
      std::snprintf(tp95, sizeof(tp95), "%.3f / %.2f", r.track_pos_p95_m, r.track_ang_p95_deg);
    } else {
      std::snprintf(goal, sizeof(goal), "n/a");
      std::snprintf(tmax, sizeof(tmax), "n/a");
      std::snprintf(tp95, sizeof(tp95), "n/a");
    }
    if (!r.margin_joint.empty()) {
      std::snprintf(margin, sizeof(margin), "%.3f (%s)", r.margin.margin, r.margin_joint.c_str());
    } else {
      std::snprintf(margin, sizeof(margin), "-");
    }
    std::snprintf(miss, sizeof(miss), "%lld/%lld", static_cast<long long>(r.mpc_deadline_misses),
                  static_cast<long long>(r.wbc_deadline_misses));
    std::string why = r.faults.empty() ? r.failure : r.faults.front();
    if (r.faults.size() > 1) why += " (+" + std::to_string(r.faults.size() - 1) + " more)";
    if (!r.faults.empty() && !r.failure.empty()) why += "; " + r.failure;
    std::fprintf(out, "%-34s %4llu %-7s %8s %15s %15s %15s %-24s %5lld %5s %s\n", r.scenario.c_str(),
                 static_cast<unsigned long long>(r.seed), r.success ? "ok" : "FAIL", t_goal, goal, tmax, tp95, margin,
                 static_cast<long long>(r.wbc_fallbacks), miss, why.c_str());
  }
}

void WriteSeriesCsv(const std::string& path, const RunSeries& s) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot open '" + path + "' for writing");
  std::fprintf(f, "t,track_pos_m,track_ang_deg,joint_margin_rad,margin_robot,margin_joint\n");
  for (std::size_t k = 0; k < s.size(); ++k) {
    std::fprintf(f, "%.4f,%.6f,%.4f,%.5f,%d,%s\n", s.t[k], s.track_pos[k], s.track_ang[k] * kRadToDeg,
                 s.joint_margin[k], s.margin_robot[k],
                 s.margin_joint[k] >= 0 ? hal::kJointNames[static_cast<std::size_t>(s.margin_joint[k])] : "");
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("failed writing '" + path + "'");
}

}  // namespace aclm::firmware

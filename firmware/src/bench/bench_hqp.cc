// aclm bench hqp --problem FILE.json [--json OUT] [--repeat N]
// aclm bench hqp --sequence FILE.json [--json OUT] [--repeat N]
// Replays one hierarchy (docs/wbc.md "Replay format") through the WBC's HQP solver and writes
// x and every level's slacks, so that logged WBC problems can be compared with other
// solvers. A replay tool: works in any build. With --repeat N > 1 it also re-solves the same
// problem N times warm-started and reports the median solve time (thread CPU; meaningful in
// Release builds only, and said so otherwise).
// --sequence replays consecutive WBC problems (`aclm bench wbc --dump-problems`) through one
// workspace, warm-started as in the WBC ("cold" entries drop the warm start), compares x with
// the file's recorded "x" where present, and writes the sequence back with this solver's x
// (so the output is a replay fixture). --repeat N times N passes over the sequence.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/control/hqp.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"

namespace {

using aclm::control::HqpProblem;
using aclm::control::HqpSettings;
using aclm::control::HqpSolution;
using aclm::control::HqpStatus;
using aclm::control::HqpWorkspace;

struct Options {
  std::string problem;
  std::string sequence;
  std::string json;
  int repeat = 1;
};

double Bound(const nlohmann::json& v, double inf_sign, const std::string& where) {
  if (v.is_null()) return inf_sign * std::numeric_limits<double>::infinity();
  if (!v.is_number()) throw std::runtime_error(where + ": a number or null");
  const double d = v.get<double>();
  if (std::abs(d) >= 1e20) return (d > 0 ? 1.0 : -1.0) * std::numeric_limits<double>::infinity();
  return d;
}

nlohmann::json ParseFile(const std::string& path, const char* option) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(std::string("cannot read ") + option + " '" + path + "'");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error("'" + path + "': not JSON: " + e.what());
  }
}

// Throws std::runtime_error naming the field on malformed input; `path` names the problem in
// messages (a file, or a file's sequence entry).
void LoadProblem(const nlohmann::json& j, const std::string& path, HqpProblem* pb,
                 HqpSettings* settings) {
  if (!j.contains("n") || !j["n"].is_number_integer()) throw std::runtime_error("'" + path + "': field 'n' (integer) missing");
  const int n = j["n"].get<int>();
  if (n < 1 || n > aclm::control::kHqpMaxVars) {
    throw std::runtime_error("'" + path + "': 'n' = " + std::to_string(n) + " outside 1.." +
                             std::to_string(aclm::control::kHqpMaxVars));
  }
  if (!j.contains("levels") || !j["levels"].is_array()) throw std::runtime_error("'" + path + "': field 'levels' (array) missing");
  if (j.contains("settings")) {
    const auto& s = j["settings"];
    settings->max_iterations = s.value("max_iterations", settings->max_iterations);
    settings->regularization = s.value("regularization", settings->regularization);
    settings->refinements = s.value("refinements", settings->refinements);
  }
  pb->Reset(n);
  int k = 0;
  for (const auto& lev : j["levels"]) {
    const std::string where = "'" + path + "': levels[" + std::to_string(k) + "]";
    if (!pb->BeginLevel()) throw std::runtime_error(where + ": more than " + std::to_string(aclm::control::kHqpMaxLevels) + " levels");
    const nlohmann::json empty = nlohmann::json::array();
    const auto& A = lev.contains("A") ? lev["A"] : empty;
    const auto& b = lev.contains("b") ? lev["b"] : empty;
    const auto& C = lev.contains("C") ? lev["C"] : empty;
    const auto& l = lev.contains("l") ? lev["l"] : empty;
    const auto& u = lev.contains("u") ? lev["u"] : empty;
    if (A.size() != b.size()) throw std::runtime_error(where + ": 'A' and 'b' have different lengths");
    if (C.size() != l.size() || C.size() != u.size()) throw std::runtime_error(where + ": 'C', 'l', 'u' have different lengths");
    int r = pb->AddEqRows(static_cast<int>(A.size()));
    if (r < 0) throw std::runtime_error(where + ": more than " + std::to_string(aclm::control::kHqpMaxEqRows) + " equality rows in all");
    for (std::size_t i = 0; i < A.size(); ++i) {
      if (!A[i].is_array() || A[i].size() != static_cast<std::size_t>(n)) throw std::runtime_error(where + ".A[" + std::to_string(i) + "]: needs n numbers");
      for (int c = 0; c < n; ++c) pb->A(r + static_cast<int>(i), c) = A[i][static_cast<std::size_t>(c)].get<double>();
      pb->b(r + static_cast<int>(i)) = b[i].get<double>();
    }
    r = pb->AddIneqRows(static_cast<int>(C.size()));
    if (r < 0) throw std::runtime_error(where + ": more than " + std::to_string(aclm::control::kHqpMaxIneqRows) + " inequality rows in all");
    for (std::size_t i = 0; i < C.size(); ++i) {
      if (!C[i].is_array() || C[i].size() != static_cast<std::size_t>(n)) throw std::runtime_error(where + ".C[" + std::to_string(i) + "]: needs n numbers");
      for (int c = 0; c < n; ++c) pb->C(r + static_cast<int>(i), c) = C[i][static_cast<std::size_t>(c)].get<double>();
      pb->l(r + static_cast<int>(i)) = Bound(l[i], -1.0, where + ".l[" + std::to_string(i) + "]");
      pb->u(r + static_cast<int>(i)) = Bound(u[i], 1.0, where + ".u[" + std::to_string(i) + "]");
    }
    ++k;
  }
}

nlohmann::ordered_json SolutionJson(const HqpProblem& pb, const HqpSolution& sol) {
  nlohmann::ordered_json out;
  out["status"] = aclm::control::ToString(sol.status);
  out["iterations"] = sol.iterations;
  std::vector<double> x(sol.x.data(), sol.x.data() + pb.n);
  out["x"] = x;
  nlohmann::ordered_json levels = nlohmann::ordered_json::array();
  for (int k = 0; k < pb.levels; ++k) {
    nlohmann::ordered_json lj;
    std::vector<double> es, is;
    for (int i = pb.eq_begin[static_cast<std::size_t>(k)]; i < pb.eq_begin[static_cast<std::size_t>(k + 1)]; ++i) es.push_back(sol.eq_slack(i));
    for (int i = pb.ineq_begin[static_cast<std::size_t>(k)]; i < pb.ineq_begin[static_cast<std::size_t>(k + 1)]; ++i) is.push_back(sol.ineq_slack(i));
    const auto& info = sol.level[static_cast<std::size_t>(k)];
    lj["eq_slack"] = es;
    lj["ineq_slack"] = is;
    lj["free_dims"] = info.free_dims;
    lj["rank"] = info.rank;
    lj["iterations"] = info.iterations;
    lj["active_hard"] = info.active_hard;
    levels.push_back(std::move(lj));
  }
  out["levels"] = std::move(levels);
  return out;
}

int RunBenchHqpSequence(const Options& o) {
  const nlohmann::json j = ParseFile(o.sequence, "--sequence");
  if (!j.contains("sequence") || !j["sequence"].is_array() || j["sequence"].empty()) {
    throw std::runtime_error("'" + o.sequence + "': field 'sequence' (non-empty array) missing");
  }
  const auto& seq = j["sequence"];
  const std::size_t count = seq.size();
  std::vector<std::unique_ptr<HqpProblem>> problems;
  std::vector<bool> cold(count);
  HqpSettings settings;
  for (std::size_t i = 0; i < count; ++i) {
    const std::string where = o.sequence + "': sequence[" + std::to_string(i) + "]";
    if (!seq[i].contains("problem")) throw std::runtime_error("'" + where + ": field 'problem' missing");
    problems.push_back(std::make_unique<HqpProblem>());
    LoadProblem(seq[i]["problem"], where + ".problem", problems.back().get(), &settings);
    cold[i] = seq[i].value("cold", false);
  }
  auto ws = std::make_unique<HqpWorkspace>();
  auto sol = std::make_unique<HqpSolution>();
  nlohmann::ordered_json out_seq = nlohmann::ordered_json::array();
  int failed = 0;
  double max_dx = 0.0, max_rel = 0.0;
  int compared = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (cold[i]) ws->ClearWarmStart();
    const HqpStatus st = aclm::control::SolveHqp(*problems[i], settings, ws.get(), sol.get());
    if (st != HqpStatus::kOk) ++failed;
    const int n = problems[i]->n;
    std::vector<double> x(sol->x.data(), sol->x.data() + n);
    if (seq[i].contains("x") && seq[i]["x"].size() == static_cast<std::size_t>(n)) {
      double scale = 1.0;
      for (int c = 0; c < n; ++c) scale = std::max(scale, std::abs(seq[i]["x"][static_cast<std::size_t>(c)].get<double>()));
      for (int c = 0; c < n; ++c) {
        const double d = std::abs(x[static_cast<std::size_t>(c)] - seq[i]["x"][static_cast<std::size_t>(c)].get<double>());
        max_dx = std::max(max_dx, d);
        max_rel = std::max(max_rel, d / scale);
      }
      ++compared;
    }
    nlohmann::ordered_json e;
    e["cold"] = static_cast<bool>(cold[i]);
    e["status"] = aclm::control::ToString(st);
    e["iterations"] = sol->iterations;
    std::vector<int> level_iterations;
    for (int k = 0; k < problems[i]->levels; ++k) level_iterations.push_back(sol->level[static_cast<std::size_t>(k)].iterations);
    e["level_iterations"] = level_iterations;
    e["x"] = x;
    e["problem"] = seq[i]["problem"];
    out_seq.push_back(std::move(e));
  }
  nlohmann::ordered_json out;
  out["problems"] = count;
  out["failed"] = failed;
  if (compared > 0) out["compared"] = {{"problems", compared}, {"max_abs_dx", max_dx}, {"max_rel_dx", max_rel}};
  std::printf("aclm bench hqp: %zu problems, %d not ok", count, failed);
  if (compared > 0) std::printf("; x against the recorded: max |dx| %.3g, max |dx|/max(1,|x|) %.3g", max_dx, max_rel);
  std::printf("\n");
  if (o.repeat > 1) {
    std::vector<double> us;
    us.reserve(count * static_cast<std::size_t>(o.repeat));
    for (int r = 0; r < o.repeat; ++r) {
      ws->ClearWarmStart();
      for (std::size_t i = 0; i < count; ++i) {
        if (cold[i]) ws->ClearWarmStart();
        const std::int64_t t0 = aclm::base::ThreadCpuNowNs();
        (void)aclm::control::SolveHqp(*problems[i], settings, ws.get(), sol.get());
        us.push_back(static_cast<double>(aclm::base::ThreadCpuNowNs() - t0) * 1e-3);
      }
    }
    const auto t = aclm::firmware::Summarize(us);
    out["timing"] = {{"build_type", aclm::firmware::BuildType()}, {"median_us", t.median},
                     {"p90_us", t.p90}, {"p99_us", t.p99}, {"p999_us", t.p999},
                     {"max_us", t.max}, {"n", t.n}};
    std::printf("solve time (thread CPU, %lld solves): median %.1f us, p90 %.1f, p99 %.1f, p99.9 %.1f, max %.1f\n",
                static_cast<long long>(t.n), t.median, t.p90, t.p99, t.p999, t.max);
    if (!aclm::firmware::IsReleaseBuild()) {
      std::fprintf(stderr, "aclm bench hqp: timing from a %s build is not meaningful\n", aclm::firmware::BuildType());
    }
  }
  if (!o.json.empty()) {
    out["sequence"] = std::move(out_seq);
    std::ofstream f(o.json);
    if (!f) throw std::runtime_error("cannot write --json '" + o.json + "'");
    f << out.dump() << "\n";
    std::printf("aclm bench hqp: wrote %s\n", o.json.c_str());
  }
  return failed == 0 ? 0 : 1;
}

int RunBenchHqp(const Options& o) {
  if (!o.sequence.empty()) return RunBenchHqpSequence(o);
  if (o.problem.empty()) {
    std::fprintf(stderr, "aclm bench hqp: --problem FILE.json or --sequence FILE.json is required (format: docs/wbc.md)\n");
    return 2;
  }
  auto pb = std::make_unique<HqpProblem>();
  auto ws = std::make_unique<HqpWorkspace>();
  auto sol = std::make_unique<HqpSolution>();
  HqpSettings settings;
  LoadProblem(ParseFile(o.problem, "--problem"), o.problem, pb.get(), &settings);
  const HqpStatus st = aclm::control::SolveHqp(*pb, settings, ws.get(), sol.get());
  nlohmann::ordered_json out = SolutionJson(*pb, *sol);
  if (o.repeat > 1) {
    auto ws2 = std::make_unique<HqpWorkspace>();
    auto sol2 = std::make_unique<HqpSolution>();
    std::vector<double> cold_us, warm_us;
    for (int r = 0; r < o.repeat; ++r) {
      ws2->ClearWarmStart();
      std::int64_t t0 = aclm::base::ThreadCpuNowNs();
      (void)aclm::control::SolveHqp(*pb, settings, ws2.get(), sol2.get());
      cold_us.push_back(static_cast<double>(aclm::base::ThreadCpuNowNs() - t0) * 1e-3);
      t0 = aclm::base::ThreadCpuNowNs();
      (void)aclm::control::SolveHqp(*pb, settings, ws2.get(), sol2.get());
      warm_us.push_back(static_cast<double>(aclm::base::ThreadCpuNowNs() - t0) * 1e-3);
    }
    const auto c = aclm::firmware::Summarize(cold_us);
    const auto w = aclm::firmware::Summarize(warm_us);
    out["timing"] = {{"build_type", aclm::firmware::BuildType()},
                     {"cold_median_us", c.median}, {"cold_p99_us", c.p99},
                     {"warm_median_us", w.median}, {"warm_p99_us", w.p99}, {"n", c.n}};
    if (!aclm::firmware::IsReleaseBuild()) {
      std::fprintf(stderr, "aclm bench hqp: timing from a %s build is not meaningful\n", aclm::firmware::BuildType());
    }
  }
  const std::string text = out.dump(2);
  if (o.json.empty()) {
    std::printf("%s\n", text.c_str());
  } else {
    std::ofstream f(o.json);
    if (!f) throw std::runtime_error("cannot write --json '" + o.json + "'");
    f << text << "\n";
    std::printf("aclm bench hqp: %s, %d iterations; wrote %s\n", aclm::control::ToString(st),
                sol->iterations, o.json.c_str());
  }
  return st == HqpStatus::kOk ? 0 : 1;
}

aclm::firmware::RunFn SetupBenchHqp(CLI::App& cmd) {
  auto o = std::make_shared<Options>();
  cmd.add_option("--problem", o->problem, "hierarchy to solve (JSON, docs/wbc.md)");
  cmd.add_option("--sequence", o->sequence, "replay consecutive problems warm-started (aclm bench wbc --dump-problems)");
  cmd.add_option("--json", o->json, "write x and the slacks to FILE (default: stdout)");
  cmd.add_option("--repeat", o->repeat, "also time N cold and warm re-solves")->capture_default_str();
  return [o] { return RunBenchHqp(*o); };
}

ACLM_REGISTER_COMMAND("bench", "hqp", "Replay one HQP hierarchy from JSON; writes x and slacks",
                      SetupBenchHqp);

}  // namespace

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
  bool compare = false;
  int top = 10;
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
    settings->update_factors = s.value("update_factors", settings->update_factors);
    settings->range_space = s.value("range_space", settings->range_space);
    settings->one_dimensional = s.value("one_dimensional", settings->one_dimensional);
    settings->compact_wy = s.value("compact_wy", settings->compact_wy);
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

// A --sequence file: its entries' problems, "cold" flags and run times ("t", NaN when absent);
// `settings` from the problems' own. Throws naming the entry that is malformed.
struct Sequence {
  nlohmann::json json;
  std::vector<std::unique_ptr<HqpProblem>> problems;
  std::vector<bool> cold;
  std::vector<double> t;
};
Sequence LoadSequence(const std::string& path, HqpSettings* settings) {
  Sequence q;
  q.json = ParseFile(path, "--sequence");
  if (!q.json.contains("sequence") || !q.json["sequence"].is_array() || q.json["sequence"].empty()) {
    throw std::runtime_error("'" + path + "': field 'sequence' (non-empty array) missing");
  }
  const auto& seq = q.json["sequence"];
  q.cold.assign(seq.size(), false);
  q.t.assign(seq.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const std::string where = path + "': sequence[" + std::to_string(i) + "]";
    if (!seq[i].contains("problem")) throw std::runtime_error("'" + where + ": field 'problem' missing");
    q.problems.push_back(std::make_unique<HqpProblem>());
    LoadProblem(seq[i]["problem"], where + ".problem", q.problems.back().get(), settings);
    q.cold[i] = seq[i].value("cold", false);
    if (seq[i].contains("t")) q.t[i] = seq[i]["t"].get<double>();
  }
  return q;
}

int RunBenchHqpSequence(const Options& o) {
  HqpSettings settings;
  Sequence q = LoadSequence(o.sequence, &settings);
  const auto& seq = q.json["sequence"];
  const std::size_t count = seq.size();
  const std::vector<std::unique_ptr<HqpProblem>>& problems = q.problems;
  const std::vector<bool>& cold = q.cold;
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

// --compare: the sequence through the solver with the second round's shortcuts all off (the
// null-space active-set path of 0e834ce, operation for operation: the reference) and with
// each of them alone and all together, every variant warm-started along the sequence in its
// own workspace as the WBC would be. Per variant the largest |Δx| / max(1, ‖x_ref‖∞) and
// where; for the `top` largest of all shortcuts together, level by level: the level's cost
// ½‖A x − b‖² + ½‖w‖² under both, its rank, active hard rows, iterations and which path it
// took. Also the reference against the file's recorded x (the closed loop's).
struct Variant {
  Variant(const char* n, const HqpSettings& s) : name(n), settings(s) {}
  const char* name;
  HqpSettings settings;
  std::unique_ptr<HqpWorkspace> ws = std::make_unique<HqpWorkspace>();
  std::vector<std::unique_ptr<HqpSolution>> sols;
  std::vector<double> rel;
};

// Level k's cost ½‖A_k x − b_k‖² + ½ Σ dist(C_k x, [l_k, u_k])² at the final x.
double LevelCost(const HqpProblem& pb, const HqpSolution& sol, int k) {
  const std::size_t ks = static_cast<std::size_t>(k);
  const int n = pb.n;
  double c = 0.0;
  for (int i = pb.eq_begin[ks]; i < pb.eq_begin[ks + 1]; ++i) {
    const double e = pb.A.row(i).head(n).dot(sol.x.head(n)) - pb.b(i);
    c += 0.5 * e * e;
  }
  for (int i = pb.ineq_begin[ks]; i < pb.ineq_begin[ks + 1]; ++i) {
    const double cx = pb.C.row(i).head(n).dot(sol.x.head(n));
    const double w = cx - std::clamp(cx, pb.l(i), pb.u(i));
    c += 0.5 * w * w;
  }
  return c;
}

// Lexicographic comparison of b against a: the first level whose cost differs by more than
// 1e-7 × (1 + cost) (−1: none); *sign −1 where b's is lower there (b is the better answer).
int FirstDifferentLevel(const HqpProblem& pb, const HqpSolution& a, const HqpSolution& b, int* sign) {
  for (int k = 0; k < pb.levels; ++k) {
    const double ca = LevelCost(pb, a, k), cb = LevelCost(pb, b, k);
    if (std::abs(ca - cb) > 1e-7 * (1.0 + std::max(ca, cb))) {
      *sign = cb < ca ? -1 : 1;
      return k;
    }
  }
  *sign = 0;
  return -1;
}

int RunBenchHqpCompare(const Options& o) {
  HqpSettings base;
  Sequence q = LoadSequence(o.sequence, &base);
  const auto& seq = q.json["sequence"];
  const std::size_t count = seq.size();
  const std::vector<std::unique_ptr<HqpProblem>>& problems = q.problems;
  const std::vector<bool>& cold = q.cold;
  const std::vector<double>& t = q.t;
  auto with = [&](bool uf, bool rs, bool od, bool wy) {
    HqpSettings s = base;
    s.update_factors = uf;
    s.range_space = rs;
    s.one_dimensional = od;
    s.compact_wy = wy;
    return s;
  };
  std::vector<Variant> v;
  v.emplace_back("reference (all off)", with(false, false, false, false));
  v.emplace_back("update_factors", with(true, false, false, false));
  v.emplace_back("range_space", with(false, true, false, false));
  v.emplace_back("one_dimensional", with(false, false, true, false));
  v.emplace_back("compact_wy", with(false, false, false, true));
  v.emplace_back("all on", with(true, true, true, true));
  v.emplace_back("reference, cold", with(false, false, false, false));
  v.emplace_back("all on, cold", with(true, true, true, true));
  for (std::size_t vi = 0; vi < v.size(); ++vi) {
    Variant& var = v[vi];
    const bool always_cold = vi + 2 >= v.size();
    for (std::size_t i = 0; i < count; ++i) {
      if (cold[i] || always_cold) var.ws->ClearWarmStart();
      var.sols.push_back(std::make_unique<HqpSolution>());
      (void)aclm::control::SolveHqp(*problems[i], var.settings, var.ws.get(), var.sols.back().get());
    }
  }
  auto rel_dx = [](const HqpSolution& a, const HqpSolution& b, int n) {
    double scale = 1.0, d = 0.0;
    for (int c = 0; c < n; ++c) scale = std::max(scale, std::abs(a.x(c)));
    for (int c = 0; c < n; ++c) d = std::max(d, std::abs(a.x(c) - b.x(c)));
    return d / scale;
  };
  nlohmann::ordered_json out;
  out["problems"] = count;
  // The reference against the closed loop's x.
  double rec_max = 0.0;
  std::size_t rec_at = 0;
  int rec_n = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (!seq[i].contains("x")) continue;
    const int n = problems[i]->n;
    double scale = 1.0, d = 0.0;
    for (int c = 0; c < n; ++c) scale = std::max(scale, std::abs(seq[i]["x"][static_cast<std::size_t>(c)].get<double>()));
    for (int c = 0; c < n; ++c) {
      d = std::max(d, std::abs(v[0].sols[i]->x(c) - seq[i]["x"][static_cast<std::size_t>(c)].get<double>()));
    }
    ++rec_n;
    if (d / scale > rec_max) {
      rec_max = d / scale;
      rec_at = i;
    }
  }
  if (rec_n > 0) {
    std::printf("reference replay against the recorded x: %d problems, max |dx|/max(1,|x|) %.3g (entry %zu, t %.3f)\n",
                rec_n, rec_max, rec_at, t[rec_at]);
    out["recorded"] = {{"problems", rec_n}, {"max_rel_dx", rec_max}, {"at", rec_at}};
  }
  std::printf("%-22s %12s %12s %8s %8s %8s %8s  %s\n", "variant vs reference", "max rel dx", "median", "at", "t", ">1e-8",
              ">1e-5", "lexicographic: better/worse at level 0,1,2,3..; same costs");
  nlohmann::ordered_json variants = nlohmann::ordered_json::array();
  for (std::size_t vi = 1; vi < v.size(); ++vi) {
    Variant& var = v[vi];
    var.rel.resize(count);
    std::size_t at = 0;
    int over8 = 0, over5 = 0;
    for (std::size_t i = 0; i < count; ++i) {
      var.rel[i] = rel_dx(*v[0].sols[i], *var.sols[i], problems[i]->n);
      if (var.rel[i] > var.rel[at]) at = i;
      over8 += var.rel[i] > 1e-8;
      over5 += var.rel[i] > 1e-5;
    }
    std::vector<double> sorted = var.rel;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(count / 2), sorted.end());
    std::array<int, aclm::control::kHqpMaxLevels> better{}, worse{};
    int same = 0;
    for (std::size_t i = 0; i < count; ++i) {
      if (!(var.rel[i] > 1e-8)) continue;
      int sign = 0;
      const int k = FirstDifferentLevel(*problems[i], *v[0].sols[i], *var.sols[i], &sign);
      if (k < 0) {
        ++same;
      } else {
        (sign < 0 ? better : worse)[static_cast<std::size_t>(k)]++;
      }
    }
    std::printf("%-22s %12.3g %12.3g %8zu %8.3f %8d %8d  ", var.name, var.rel[at], sorted[count / 2], at, t[at], over8, over5);
    for (int k = 0; k < 4; ++k) std::printf("%d/%d ", better[static_cast<std::size_t>(k)], worse[static_cast<std::size_t>(k)]);
    std::printf("; %d\n", same);
    variants.push_back({{"variant", var.name}, {"max_rel_dx", var.rel[at]}, {"at", at}, {"median_rel_dx", sorted[count / 2]},
                        {"over_1e-8", over8}, {"over_1e-5", over5}, {"rel_dx", var.rel}});
  }
  out["variants"] = std::move(variants);
  // The largest differences of all shortcuts together, level by level.
  const Variant& all = v[5];
  std::vector<std::size_t> order(count);
  for (std::size_t i = 0; i < count; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all.rel[a] > all.rel[b]; });
  nlohmann::ordered_json worst = nlohmann::ordered_json::array();
  for (int r = 0; r < std::min<int>(o.top, static_cast<int>(count)); ++r) {
    const std::size_t i = order[static_cast<std::size_t>(r)];
    const HqpProblem& pb = *problems[i];
    const HqpSolution& a = *v[0].sols[i];
    const HqpSolution& b = *all.sols[i];
    std::printf("\nentry %zu (t %.3f, n %d%s): rel dx %.3g; single shortcuts:", i, t[i], pb.n, cold[i] ? ", cold" : "", all.rel[i]);
    for (std::size_t vi = 1; vi < v.size(); ++vi) {
      if (vi != 5) std::printf(" %s %.2g", v[vi].name, v[vi].rel[i]);
    }
    std::printf("\n  level  cost_ref     cost_new     d_cost      rank  free  active  iters  path_new  status %s/%s\n",
                aclm::control::ToString(a.status), aclm::control::ToString(b.status));
    nlohmann::ordered_json lv = nlohmann::ordered_json::array();
    for (int k = 0; k < pb.levels; ++k) {
      const auto& la = a.level[static_cast<std::size_t>(k)];
      const auto& lb = b.level[static_cast<std::size_t>(k)];
      const double ca = LevelCost(pb, a, k), cb = LevelCost(pb, b, k);
      const char* path = lb.one_dimensional ? "1-D" : lb.range_space ? "range" : "null";
      std::printf("  %5d  %-11.5g  %-11.5g  %-10.3g  %d/%d  %d/%d  %d/%d  %d/%d  %s\n", k, ca, cb, cb - ca, la.rank, lb.rank,
                  la.free_dims, lb.free_dims, la.active_hard, lb.active_hard, la.iterations, lb.iterations, path);
      lv.push_back({{"cost_ref", ca}, {"cost_new", cb}, {"rank", {la.rank, lb.rank}}, {"free_dims", {la.free_dims, lb.free_dims}},
                    {"active_hard", {la.active_hard, lb.active_hard}}, {"iterations", {la.iterations, lb.iterations}},
                    {"path_new", path}});
    }
    std::vector<double> xa(a.x.data(), a.x.data() + pb.n), xb(b.x.data(), b.x.data() + pb.n);
    worst.push_back({{"entry", i}, {"t", t[i]}, {"rel_dx", all.rel[i]}, {"levels", lv}, {"x_ref", xa}, {"x_new", xb}});
  }
  out["worst"] = std::move(worst);
  if (!o.json.empty()) {
    std::ofstream f(o.json);
    if (!f) throw std::runtime_error("cannot write --json '" + o.json + "'");
    f << out.dump() << "\n";
    std::printf("aclm bench hqp: wrote %s\n", o.json.c_str());
  }
  return 0;
}

int RunBenchHqp(const Options& o) {
  if (!o.sequence.empty()) return o.compare ? RunBenchHqpCompare(o) : RunBenchHqpSequence(o);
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
  cmd.add_flag("--compare", o->compare,
               "--sequence: solve it with the HQP's shortcuts (update_factors, range_space, one_dimensional, "
               "compact_wy) off, each alone and all on; print the differences in x and, for the largest, level by level");
  cmd.add_option("--top", o->top, "--compare: entries shown level by level")->capture_default_str();
  return [o] { return RunBenchHqp(*o); };
}

ACLM_REGISTER_COMMAND("bench", "hqp", "Replay one HQP hierarchy from JSON; writes x and slacks",
                      SetupBenchHqp);

}  // namespace

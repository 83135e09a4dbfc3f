// `aclm bench sqp`: one SQP iteration of each subproblem and its phases (issue 3), for the
// robot (24 states, ≤ 18 free inputs) and the payload (2, 3, 4 and 8 robots' wrenches), at
// N = 100 (dt 10 ms, the authors' configuration) and N = 50 (dt 20 ms, suffix _n50).
// Each timed iteration starts from the same warm iterate (restored outside the timed
// region), so every sample times the same work. Row statistics are the thread's CPU time
// (CLOCK_THREAD_CPUTIME_ID, DESIGN.md: on a shared 2-core machine wall time mostly measures
// the other processes); the same calls' wall time is in the numbers wall_median/p90/p99/max.
// `allocations` is the largest count of heap operations in one timed call, counted by the
// test suite's allocation guard (tests/support) linked into the binary.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/planning/standard_problems.h"
#if defined(ACLM_HAVE_ALLOC_COUNTER)
#include "aclm/testing/alloc_guard.h"
#endif

namespace {

using namespace aclm::planning;
using aclm::firmware::BenchReport;
using aclm::firmware::BenchResult;
using aclm::firmware::Summarize;

struct Options {
  std::string json;
  int repeats = 300;
};

// Thread CPU time, wall time and allocations of repeated calls of one phase.
class Samples {
 public:
  explicit Samples(int n) {
    cpu_.reserve(static_cast<std::size_t>(n));
    wall_.reserve(static_cast<std::size_t>(n));
  }
  template <class F>
  void Time(F&& f) {
#if defined(ACLM_HAVE_ALLOC_COUNTER)
    aclm::testing::AllocGuard guard(/*eigen_check=*/false);
#endif
    const std::int64_t w0 = aclm::base::MonotonicNowNs();
    const std::int64_t c0 = aclm::base::ThreadCpuNowNs();
    f();
    const std::int64_t c1 = aclm::base::ThreadCpuNowNs();
    const std::int64_t w1 = aclm::base::MonotonicNowNs();
#if defined(ACLM_HAVE_ALLOC_COUNTER)
    max_allocs_ = std::max(max_allocs_, guard.allocations());
    counted_ = aclm::testing::HooksInstalled();
#endif
    cpu_.push_back(static_cast<double>(c1 - c0) * 1e-3);
    wall_.push_back(static_cast<double>(w1 - w0) * 1e-3);
  }
  // A row named `name` in µs of thread CPU time, wall-time statistics in its numbers.
  BenchResult Row(const std::string& name) const {
    BenchResult b;
    b.name = name;
    b.unit = "us";
    b.stats = Summarize(cpu_);
    const aclm::firmware::Summary w = Summarize(wall_);
    b.numbers["wall_median"] = w.median;
    b.numbers["wall_p90"] = w.p90;
    b.numbers["wall_p99"] = w.p99;
    b.numbers["wall_max"] = w.max;
    if (counted_) b.allocations = max_allocs_;
    b.tags["solver"] = "sqp";
    return b;
  }

 private:
  std::vector<double> cpu_, wall_;
  std::int64_t max_allocs_ = 0;
  bool counted_ = false;
};

struct Budget {
  const char* name;
  double median_us;
};
// Issue 14's targets (x86-64-v3 build on the CI-class machine).
constexpr Budget kBudgets[] = {
    {"robot_riccati", 260.0}, {"robot_sqp_iteration", 800.0}, {"payload_r4_sqp_iteration", 250.0}};

void ApplyBudget(BenchResult* r) {
  for (const Budget& b : kBudgets) {
    if (r->name == b.name) {
      r->numbers["budget_us"] = b.median_us;
      r->tags["budget"] = r->stats.median <= b.median_us ? "met" : "missed";
    }
  }
}

void AddWithFlops(BenchResult b, double flops, BenchReport* report) {
  b.flops = flops;
  b.gflops = flops / (b.stats.median * 1e3);
  report->Add(std::move(b));
}

template <int N>
void BenchRobot(const Options& o, double dt, const std::string& suffix, BenchReport* report) {
  auto s = std::make_unique<StandardRobotProblem<N>>(GaitType::kTrot, dt, 1.0, true);
  const RobotProblem prob = s->problem();
  SqpSettings st;
  for (int i = 0; i < 3; ++i) (void)s->sqp->Iterate(prob, st);  // a warm iterate
  auto x0 = std::make_unique<std::array<RobotOcpState, N + 1>>(s->sqp->x);
  auto u0 = std::make_unique<std::array<RobotOcpInput, N>>(s->sqp->u);
  Samples it(o.repeats), lin(o.repeats), ric(o.repeats), ls(o.repeats);
  for (int r = 0; r < o.repeats; ++r) {
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    lin.Time([&] { (void)s->sqp->Linearize(prob); });
    ric.Time([&] { (void)s->sqp->SolveLq(prob, st); });
    ls.Time([&] { (void)s->sqp->LineSearch(prob, st); });
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    it.Time([&] { (void)s->sqp->Iterate(prob, st); });
  }
  auto add = [&](const Samples& v, const char* name) {
    BenchResult b = v.Row(std::string(name) + suffix);
    ApplyBudget(&b);
    return b;
  };
  report->Add(add(it, "robot_sqp_iteration"));
  report->Add(add(lin, "robot_linearization"));
  AddWithFlops(add(ric, "robot_riccati"), s->sqp->RiccatiFlops(), report);  // structured sweep, effective sizes
  report->Add(add(ls, "robot_line_search"));
}

template <int R, int N>
void BenchPayload(const Options& o, double dt, const std::string& suffix, BenchReport* report) {
  auto s = std::make_unique<StandardPayloadProblem<R, N>>(dt, 1.0, true);
  const PayloadProblem<R> prob = s->problem();
  SqpSettings st;
  (void)s->sqp->Iterate(prob, st);
  auto x0 = std::make_unique<std::array<PayloadState, N + 1>>(s->sqp->x);
  auto u0 = std::make_unique<std::array<PayloadInput<R>, N>>(s->sqp->u);
  Samples it(o.repeats), lin(o.repeats), ric(o.repeats), ls(o.repeats);
  for (int r = 0; r < o.repeats; ++r) {
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    lin.Time([&] { (void)s->sqp->Linearize(prob); });
    ric.Time([&] { (void)s->sqp->SolveLq(prob, st); });
    ls.Time([&] { (void)s->sqp->LineSearch(prob, st); });
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    it.Time([&] { (void)s->sqp->Iterate(prob, st); });
  }
  const std::string base = "payload_r" + std::to_string(R);
  auto add = [&](const Samples& v, const char* phase) {
    BenchResult b = v.Row(base + phase + suffix);
    b.tags["robots"] = std::to_string(R);
    ApplyBudget(&b);
    return b;
  };
  report->Add(add(it, "_sqp_iteration"));
  report->Add(add(lin, "_linearization"));
  AddWithFlops(add(ric, "_riccati"), s->sqp->RiccatiFlops(), report);
  report->Add(add(ls, "_line_search"));
}

int RunBenchSqp(const Options& o) {
  if (!aclm::firmware::RequireReleaseBuild("bench sqp")) return 1;
  aclm::firmware::BenchMeta meta;
  meta.horizon_nodes = 100;
  meta.dt = 0.01;
  meta.robots = 1;
  meta.threads = 1;
  meta.clock = "thread_cpu (wall time in each row's wall_* numbers)";
  meta.extra["second_configuration"] = "N=50 dt=0.02 (suffix _n50)";
  BenchReport report(meta);
  BenchRobot<100>(o, 0.01, "", &report);
  BenchPayload<2, 100>(o, 0.01, "", &report);
  BenchPayload<3, 100>(o, 0.01, "", &report);
  BenchPayload<4, 100>(o, 0.01, "", &report);
  BenchPayload<8, 100>(o, 0.01, "", &report);
  BenchRobot<50>(o, 0.02, "_n50", &report);
  BenchPayload<2, 50>(o, 0.02, "_n50", &report);
  BenchPayload<4, 50>(o, 0.02, "_n50", &report);
  report.PrintTable();
  for (const BenchResult& r : report.results()) {
    if (r.tags.count("budget") && r.tags.at("budget") == "missed") {
      std::printf("budget missed: %s median %.1f us > %.0f us (see docs/planning.md)\n", r.name.c_str(),
                  r.stats.median, r.numbers.at("budget_us"));
    }
  }
  if (!o.json.empty()) report.WriteJson(o.json);
  return 0;
}

aclm::firmware::RunFn SetupBenchSqp(CLI::App& cmd) {
  auto opts = std::make_shared<Options>();
  cmd.add_option("--json", opts->json, "write results to FILE");
  cmd.add_option("--repeats", opts->repeats, "timed iterations per row (default 300)");
  return [opts] { return RunBenchSqp(*opts); };
}
ACLM_REGISTER_COMMAND("bench", "sqp", "Time one SQP iteration of each subproblem (robot, payload)", SetupBenchSqp);

}  // namespace

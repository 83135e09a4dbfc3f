// `aclm bench sqp`: one SQP iteration of each subproblem and its phases (issue 3), for the
// robot (24 states, ≤ 18 free inputs) and the payload (2 and 4 robots' wrenches), at
// N = 100 (dt 10 ms, the authors' configuration) and N = 50 (dt 20 ms, suffix _n50).
// Each timed iteration starts from the same warm iterate (restored outside the timed
// region), so every sample times the same work. Times are the thread's CPU time
// (CLOCK_THREAD_CPUTIME_ID, DESIGN.md): on a shared 2-core machine wall time mostly measures
// the other processes.
#include <malloc.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/bench_report.h"
#include "aclm/firmware/command_registry.h"
#include "aclm/planning/standard_problems.h"

namespace {

using namespace aclm::planning;
using aclm::firmware::BenchReport;
using aclm::firmware::BenchResult;
using aclm::firmware::Summarize;

struct Options {
  std::string json;
  int repeats = 300;
};

// Net heap change over the timed loop (glibc mallinfo2: bytes in use and mmapped blocks).
// The aclm binary has no per-call malloc hook; the exact zero-count proof is planning_tests'
// allocation guard (Sqp.FullIterationAllocatesNothing). This catches any allocation that is
// kept, and any growth of the arena.
struct HeapProbe {
  struct mallinfo2 a = mallinfo2();
  std::int64_t Changes() const {
    const struct mallinfo2 b = mallinfo2();
    return (b.uordblks != a.uordblks ? 1 : 0) + (b.hblks != a.hblks ? 1 : 0) + (b.arena != a.arena ? 1 : 0);
  }
};

struct Budget {
  const char* name;
  double median_us;
};
constexpr Budget kBudgets[] = {
    {"robot_riccati", 400.0}, {"robot_sqp_iteration", 900.0}, {"payload_r4_sqp_iteration", 250.0}};

void ApplyBudget(BenchResult* r) {
  for (const Budget& b : kBudgets) {
    if (r->name == b.name) {
      r->numbers["budget_us"] = b.median_us;
      r->tags["budget"] = r->stats.median <= b.median_us ? "met" : "missed";
    }
  }
}

double Us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }


template <int N>
void BenchRobot(const Options& o, double dt, const std::string& suffix, BenchReport* report) {
  auto s = std::make_unique<StandardRobotProblem<N>>(GaitType::kTrot, dt, 1.0, true);
  const RobotProblem prob = s->problem();
  SqpSettings st;
  for (int i = 0; i < 3; ++i) (void)s->sqp->Iterate(prob, st);  // a warm iterate
  auto x0 = std::make_unique<std::array<RobotState, N + 1>>(s->sqp->x);
  auto u0 = std::make_unique<std::array<RobotInput, N>>(s->sqp->u);
  std::vector<double> it, lin, ric, ls;
  for (auto* v : {&it, &lin, &ric, &ls}) v->reserve(static_cast<std::size_t>(o.repeats));
  HeapProbe heap;
  for (int r = 0; r < o.repeats; ++r) {
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    const std::int64_t t0 = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->Linearize(prob);
    const std::int64_t t1 = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->SolveLq(prob, st);
    const std::int64_t t2 = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->LineSearch(prob, st);
    const std::int64_t t3 = aclm::base::ThreadCpuNowNs();
    lin.push_back(Us(t1 - t0));
    ric.push_back(Us(t2 - t1));
    ls.push_back(Us(t3 - t2));
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    const std::int64_t a = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->Iterate(prob, st);
    it.push_back(Us(aclm::base::ThreadCpuNowNs() - a));
  }
  const std::int64_t allocs = heap.Changes();
  auto add = [&](const char* name, std::vector<double> v) -> BenchResult& {
    BenchResult b;
    b.name = std::string(name) + suffix;
    b.unit = "us";
    b.stats = Summarize(std::move(v));
    b.allocations = allocs;
    b.tags["solver"] = "sqp";
    ApplyBudget(&b);
    return report->Add(std::move(b));
  };
  add("robot_sqp_iteration", it);
  add("robot_linearization", lin);
  BenchResult& rr = add("robot_riccati", ric);
  rr.flops = s->sqp->RiccatiFlops();  // structured sweep, effective sizes
  rr.gflops = *rr.flops / (rr.stats.median * 1e3);
  add("robot_line_search", ls);
}

template <int R, int N>
void BenchPayload(const Options& o, double dt, const std::string& suffix, bool riccati_row, BenchReport* report) {
  auto s = std::make_unique<StandardPayloadProblem<R, N>>(dt, 1.0, true);
  const PayloadProblem<R> prob = s->problem();
  SqpSettings st;
  (void)s->sqp->Iterate(prob, st);
  auto x0 = std::make_unique<std::array<PayloadState, N + 1>>(s->sqp->x);
  auto u0 = std::make_unique<std::array<PayloadInput<R>, N>>(s->sqp->u);
  std::vector<double> it, ric;
  it.reserve(static_cast<std::size_t>(o.repeats));
  ric.reserve(static_cast<std::size_t>(o.repeats));
  HeapProbe heap;
  for (int r = 0; r < o.repeats; ++r) {
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    (void)s->sqp->Linearize(prob);
    const std::int64_t t1 = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->SolveLq(prob, st);
    ric.push_back(Us(aclm::base::ThreadCpuNowNs() - t1));
    s->sqp->x = *x0;
    s->sqp->u = *u0;
    const std::int64_t a = aclm::base::ThreadCpuNowNs();
    (void)s->sqp->Iterate(prob, st);
    it.push_back(Us(aclm::base::ThreadCpuNowNs() - a));
  }
  const std::int64_t allocs = heap.Changes();
  const std::string base = "payload_r" + std::to_string(R);
  BenchResult b;
  b.name = base + "_sqp_iteration" + suffix;
  b.unit = "us";
  b.stats = Summarize(it);
  b.allocations = allocs;
  b.tags["robots"] = std::to_string(R);
  b.tags["solver"] = "sqp";
  ApplyBudget(&b);
  report->Add(b);
  if (riccati_row) {
    BenchResult c = b;
    c.name = base + "_riccati" + suffix;
    c.stats = Summarize(ric);
    c.flops = s->sqp->RiccatiFlops();
    c.gflops = *c.flops / (c.stats.median * 1e3);
    c.numbers.clear();
    c.tags.erase("budget");
    ApplyBudget(&c);
    report->Add(c);
  }
}

int RunBenchSqp(const Options& o) {
  if (!aclm::firmware::RequireReleaseBuild("bench sqp")) return 1;
  aclm::firmware::BenchMeta meta;
  meta.horizon_nodes = 100;
  meta.dt = 0.01;
  meta.robots = 1;
  meta.threads = 1;
  meta.clock = "thread_cpu";
  meta.extra["second_configuration"] = "N=50 dt=0.02 (suffix _n50)";
  BenchReport report(meta);
  BenchRobot<100>(o, 0.01, "", &report);
  BenchPayload<2, 100>(o, 0.01, "", false, &report);
  BenchPayload<4, 100>(o, 0.01, "", true, &report);
  BenchRobot<50>(o, 0.02, "_n50", &report);
  BenchPayload<2, 50>(o, 0.02, "_n50", false, &report);
  BenchPayload<4, 50>(o, 0.02, "_n50", true, &report);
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

// aclm bench blackbox: the black-box recorder's cost (docs/reliability.md "Black-box recorder").
//
//   aclm bench blackbox [--json FILE] [--samples N] [--dumps N] [--dir DIR]
//
// Rows: blackbox_push (one WbcRecord into a robot's ring, with the record filled from a
// state, an estimate and a command as the robot loop does; ns, thread CPU time over batches of
// 1000 divided by 1000), fault_count_wbc (CountWbcFaults with one fault bit: ns, the same
// batches), blackbox_dump (DumpNow of a two-robot box with full rings into DIR: ms wall time,
// write + fsync + rename). `allocations`: the heap-change probe of the timed calls.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "aclm/base/periodic_timer.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/runtime/black_box.h"
#include "heap_operations.h"

namespace {

using namespace aclm;

struct Options {
  std::string json;
  int samples = 2000;  // batches of 1000 calls (push, count)
  int dumps = 20;
  std::string dir;     // "" → the system's temporary directory
};

int RunBenchBlackBox(const Options& o) {
  if (!firmware::RequireReleaseBuild("blackbox")) return 2;
  const std::string dir = o.dir.empty() ? std::filesystem::temp_directory_path().string() : o.dir;
  firmware::BlackBoxConfig bc;
  bc.robots = 2;
  bc.period_ns = 2'000'000;
  bc.mpc_period_ns = 10'000'000;
  bc.path = dir + "/aclm-bench-blackbox.bin";
  bc.max_dumps = o.dumps + 1;
  firmware::BlackBox box(bc);
  hal::RobotState state{};
  hal::RobotCommand cmd{};
  for (int j = 0; j < hal::kJoints; ++j) {
    state.joints[static_cast<std::size_t>(j)].q = 0.1 * j;
    cmd.joints[static_cast<std::size_t>(j)].tau_ff = 0.2 * j;
  }
  const double p[3] = {1.0, 2.0, 0.5}, v[3] = {0.3, 0.0, 0.0}, rpy[3] = {0.0, 0.0, 0.1};
  constexpr int kBatch = 1000;
#if defined(ACLM_HAVE_ALLOC_COUNTER)
  aclm::testing::CountThisThread(true);
#endif
  std::vector<double> push_ns, count_ns, dump_ms;
  push_ns.reserve(static_cast<std::size_t>(o.samples));
  count_ns.reserve(static_cast<std::size_t>(o.samples));
  dump_ms.reserve(static_cast<std::size_t>(o.dumps));
  std::int64_t cycle = 0, allocs_push = 0, allocs_count = 0, allocs_dump = 0;
  firmware::FaultTelemetry counters;
  firmware::WbcFaultDetail detail;
  firmware::BlackBoxRing<firmware::WbcRecord>* const rings[2] = {box.wbc(0), box.wbc(1)};
  firmware::BlackBoxRing<firmware::MpcRecord>* const mpc_ring = box.mpc();
  if (rings[0] == nullptr || rings[1] == nullptr || mpc_ring == nullptr) return 1;  // the box above has both
  for (int s = 0; s < o.samples; ++s) {
    const std::int64_t h0 = firmware::ThreadHeapOperations();
    const std::int64_t c0 = base::ThreadCpuNowNs();
    for (int k = 0; k < kBatch; ++k, ++cycle) {
      firmware::WbcRecord r;
      r.t_ns = cycle * bc.period_ns;
      r.cycle = cycle;
      firmware::FillWbcRecord(state, p, v, rpy, cmd, &r);
      rings[cycle % 2]->Push(r);
    }
    const std::int64_t c1 = base::ThreadCpuNowNs();
    const std::int64_t h1 = firmware::ThreadHeapOperations();
    allocs_push += h1 - h0;
    for (int k = 0; k < kBatch; ++k) {
      firmware::CountWbcFaults(firmware::kBbCommandNonFinite, detail, cycle, &counters);
    }
    const std::int64_t c2 = base::ThreadCpuNowNs();
    allocs_count += firmware::ThreadHeapOperations() - h1;
    push_ns.push_back(static_cast<double>(c1 - c0) / kBatch);
    count_ns.push_back(static_cast<double>(c2 - c1) / kBatch);
  }
  for (int d = 0; d < o.dumps; ++d) {
    const std::int64_t h0 = firmware::ThreadHeapOperations();
    const std::int64_t w0 = base::MonotonicNowNs();
    if (!box.DumpNow(firmware::BlackBoxReason::kRequest, -1, cycle * bc.period_ns, "bench")) {
      std::fprintf(stderr, "aclm bench blackbox: cannot write %s\n", box.last_path());
      return 1;
    }
    dump_ms.push_back(static_cast<double>(base::MonotonicNowNs() - w0) * 1e-6);
    allocs_dump += firmware::ThreadHeapOperations() - h0;
    std::remove(box.last_path());
  }
#if defined(ACLM_HAVE_ALLOC_COUNTER)
  aclm::testing::CountThisThread(false);
  const bool counted = aclm::testing::HooksInstalled();
#else
  const bool counted = false;
#endif
  firmware::BenchMeta meta;
  meta.robots = 2;
  meta.dt = 0.002;
  meta.extra["dump_dir"] = dir;
  meta.extra["dump_bytes"] = std::to_string(sizeof(firmware::BlackBoxHeader) +
                                            2 * rings[0]->capacity() * sizeof(firmware::BlackBoxSlot<firmware::WbcRecord>) +
                                            mpc_ring->capacity() * sizeof(firmware::BlackBoxSlot<firmware::MpcRecord>));
  firmware::BenchReport report(meta);
  auto add = [&](const char* name, const char* unit, const char* metric, std::vector<double>& samples,
                 std::int64_t allocs) {
    firmware::BenchResult r;
    r.name = name;
    r.unit = unit;
    r.stats = firmware::Summarize(samples);
    if (counted) r.allocations = allocs;
    r.tags["metric"] = metric;
    report.Add(std::move(r));
  };
  add("blackbox_push", "ns", "thread_cpu", push_ns, allocs_push);
  add("fault_count_wbc", "ns", "thread_cpu", count_ns, allocs_count);
  add("blackbox_dump", "ms", "wall", dump_ms, allocs_dump);
  report.PrintTable();
  if (!o.json.empty()) report.WriteJson(o.json);
  return 0;
}

aclm::firmware::RunFn SetupBenchBlackBox(CLI::App& cmd) {
  auto opts = std::make_shared<Options>();
  cmd.add_option("--json", opts->json, "write results to FILE");
  cmd.add_option("--samples", opts->samples, "batches of 1000 pushes / counts")->capture_default_str()->check(
      CLI::Range(10, 1000000));
  cmd.add_option("--dumps", opts->dumps, "dumps of a full two-robot box")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd.add_option("--dir", opts->dir, "directory the dumps are written to (default: the temporary directory)");
  return [opts] { return RunBenchBlackBox(*opts); };
}

ACLM_REGISTER_COMMAND("bench", "blackbox", "Cost of the black-box recorder: push, fault count, dump", SetupBenchBlackBox);

}  // namespace

// aclm profile --hal sim|can --scenario NAME --duration S [--rt] [--load] --json FILE
// The worst-case latency profiler: runs the real team loops (team_runtime.h) on --clock wall
// and reports, per loop and per stage, wake-up latency against the schedule, compute time
// (CLOCK_THREAD_CPUTIME_ID) and deadline misses, from preallocated histograms: p50, p99,
// p99.9 and max with a text histogram, and the DESIGN.md JSON (bench_report.h). --load runs a
// bounded CPU and memory stress beside the loops (as cyclictest's users do with stress-ng).
// Numbers are reported, never asserted. docs/firmware.md "Latency profiler".
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "aclm/base/thread_setup.h"
#include "aclm/firmware/core/bench_report.h"
#include "aclm/firmware/cli/command_registry.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace {

using namespace aclm::firmware;

struct ProfileOptions {
  RunOptions run;
  std::string json;
  bool load = false;
  int load_threads = 0;       // 0: one per core
  int load_memory_mb = 64;    // bytes swept by the memory stress thread
};

// Bounded stress: CPU threads doing dependent floating-point work, one thread streaming
// through a fixed buffer (cache and memory bandwidth pressure). SCHED_OTHER, unpinned.
class Stress {
 public:
  Stress(int cpu_threads, int memory_mb) {
    buffer_.assign(static_cast<std::size_t>(memory_mb) << 20, 1);
    for (int i = 0; i < cpu_threads; ++i) {
      threads_.emplace_back([this, i] {
        char name[16];
        std::snprintf(name, sizeof(name), "load-cpu-%d", i);
        aclm::base::ThreadRequest r;
        r.name = name;
        (void)aclm::base::ApplyToCurrentThread(r);
        double x = 1.0 + i;
        while (!stop_.load(std::memory_order_relaxed)) {
          for (int k = 0; k < 100000; ++k) x = std::sqrt(x * x + 1.0) - 0.5;
          sink_.store(x, std::memory_order_relaxed);
        }
      });
    }
    threads_.emplace_back([this] {
      aclm::base::ThreadRequest r;
      r.name = "load-mem";
      (void)aclm::base::ApplyToCurrentThread(r);
      const std::size_t half = buffer_.size() / 2;
      unsigned char v = 0;
      while (!stop_.load(std::memory_order_relaxed)) {
        std::memset(buffer_.data(), v++, half);
        std::memcpy(buffer_.data() + half, buffer_.data(), half);
      }
    });
  }
  ~Stress() {
    stop_.store(true);
    for (std::thread& t : threads_) t.join();
  }

 private:
  std::vector<unsigned char> buffer_;
  std::vector<std::thread> threads_;
  std::atomic<bool> stop_{false};
  std::atomic<double> sink_{0.0};
};

Summary FromStats(const LatencyStats& s) {
  Summary out;
  out.n = s.n;
  out.median = s.p50_us;
  out.p90 = s.p90_us;
  out.p99 = s.p99_us;
  out.p999 = s.p999_us;
  out.max = s.max_us;
  out.mean = s.mean_us;
  return out;
}

int RunProfile(ProfileOptions& o) {
  if (!RequireReleaseBuild("profile")) return 2;
  o.run.clock = "wall";
  o.run.print_histograms = false;
  o.run.json = o.json;  // refused up front if it cannot be written
  RunResult result;
  int rc;
  {
    std::unique_ptr<Stress> stress;
    if (o.load) {
      const int n = o.load_threads > 0 ? o.load_threads : CoreCount();
      std::printf("aclm profile: load: %d CPU stress thread(s) + 1 memory thread over %d MiB\n", n,
                  o.load_memory_mb);
      stress = std::make_unique<Stress>(n, o.load_memory_mb);
    }
    rc = RunTeam(o.run, &result);
  }
  if (rc == kExitUsage || rc == kExitRtRefused || (rc == kExitFailure && result.loops.empty())) return rc;

  std::printf("\naclm profile: per loop and stage (compute = thread CPU time; wake = actual − scheduled wake-up)\n");
  for (const LoopProfile& lp : result.loops) {
    std::printf("%s: period %.1f ms, %lld iterations, %lld deadline misses\n", lp.name.c_str(), lp.period_s * 1e3,
                static_cast<long long>(lp.iterations), static_cast<long long>(lp.overruns));
    for (const StageProfile& sp : lp.stages) sp.hist.Print(stdout, sp.name.c_str());
  }

  BenchMeta meta;
  meta.robots = result.robots;
  meta.clock = "wall";
  meta.threads = static_cast<int>(result.loops.size());
  meta.extra["hal"] = o.run.hal;
  meta.extra["scenario"] = o.run.scenario;
  meta.extra["load"] = o.load ? "cpu+memory" : "none";
  meta.extra["rt"] = o.run.rt ? "SCHED_FIFO" : "SCHED_OTHER";
  meta.extra["all_rt_granted"] = result.all_rt_granted ? "true" : "false";
  meta.extra["cpus"] = o.run.cpus.empty() ? "unpinned" : o.run.cpus;
  meta.extra["duration_s"] = std::to_string(result.sim_time);
  BenchReport report(meta);
  for (const LoopProfile& lp : result.loops) {
    for (const StageProfile& sp : lp.stages) {
      BenchResult br;
      br.name = "profile." + lp.name + "." + sp.name;
      br.unit = "us";
      br.stats = FromStats(sp.hist.Stats());
      br.tags["loop"] = lp.name;
      br.tags["stage"] = sp.name;
      br.tags["metric"] = sp.name == "wake_latency" ? "wake_latency" : "cpu_time";
      br.tags["robots"] = std::to_string(result.robots);
      br.tags["hal"] = o.run.hal;
      br.tags["load"] = o.load ? "cpu+memory" : "none";
      br.numbers["deadline_misses"] = static_cast<double>(lp.overruns);
      br.numbers["iterations"] = static_cast<double>(lp.iterations);
      br.numbers["period_us"] = lp.period_s * 1e6;
      report.Add(br);
    }
  }
  if (!o.json.empty()) {
    try {
      report.WriteJson(o.json);
      std::printf("aclm profile: wrote %s (plot: python3 docs/results/firmware_profile_plot.py %s "
                  "docs/results/firmware_profile_<name>.png)\n",
                  o.json.c_str(), o.json.c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "aclm profile: %s\n", e.what());
      return 1;
    }
  }
  return rc;
}

aclm::firmware::RunFn SetupProfile(CLI::App& cmd) {
  auto o = std::make_shared<ProfileOptions>();
  o->run.duration = 10.0;
  o->run.telemetry = false;
  cmd.add_option("--hal", o->run.hal, "sim | can")->check(CLI::IsMember({"sim", "can"}))->capture_default_str();
  cmd.add_option("--scenario", o->run.scenario, "scenario name")->capture_default_str();
  cmd.add_option("--config", o->run.config_file, "scenario file instead of --scenario");
  cmd.add_option("--duration", o->run.duration, "seconds")->check(CLI::PositiveNumber)->capture_default_str();
  cmd.add_flag("--rt", o->run.rt, "SCHED_FIFO for the RT threads");
  cmd.add_option("--cpus", o->run.cpus, "CPU list for wbc-0..wbc-R-1, mpc, stepper");
  cmd.add_flag("--allow-non-rt", o->run.allow_non_rt, "--hal can: run even when an RT setting was refused");
  cmd.add_flag("--ground-truth", o->run.ground_truth, "sim: the WBC uses the simulator's base state");
  cmd.add_flag("--load", o->load, "CPU + memory stress beside the loops");
  cmd.add_option("--load-threads", o->load_threads, "CPU stress threads (default: one per core)");
  cmd.add_option("--load-memory-mb", o->load_memory_mb, "memory stress buffer, MiB")->check(CLI::Range(1, 1024));
  cmd.add_option("--can-config", o->run.can_config, "CAN config name or file")->capture_default_str();
  cmd.add_option("--can-interfaces", o->run.can_interfaces, "override the bus interfaces");
  cmd.add_option("--json", o->json, "write the DESIGN.md JSON to FILE");
  cmd.add_flag("--quiet", o->run.quiet, "no progress lines from the run");
  return [o] { return RunProfile(*o); };
}

ACLM_REGISTER_COMMAND("", "profile", "Worst-case latency profiler of the real loops (--clock wall)", SetupProfile);

}  // namespace

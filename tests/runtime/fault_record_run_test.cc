// What a whole run leaves behind when something goes wrong (docs/reliability.md "Black-box
// recorder", "Fault counters"): on SIGTERM the black box is written with the reason named; a
// failed ACLM_DEMAND (a hung loop) writes it after the safe stop; a counted fault reaches the
// LCM telemetry with its cause. Runs on the simulated HAL in lockstep.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <thread>

#include <lcm/lcm-cpp.hpp>

#include "aclm/firmware/core/fault_counters.h"
#include "aclm/firmware/runtime/black_box_file.h"
#include "aclm/firmware/runtime/team_runtime.h"

namespace aclm::firmware {
namespace {

RunOptions LockstepRun(double duration) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.duration = duration;
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  o.config_dirs = {std::string(s ? s : ".") + "/firmware/config"};
  o.lcm_url = "memq://";
  o.quiet = true;
  return o;
}

// Sends SIGTERM to this process 1.5 s (wall) after the loops start.
struct SigtermLater {
  std::thread t;
  static void Go(void* ctx, const char* step) {
    if (std::string(step) != "go") return;
    auto* self = static_cast<SigtermLater*>(ctx);
    self->t = std::thread([] {
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      (void)kill(getpid(), SIGTERM);
    });
  }
};

TEST(FaultRecordRun, SigtermWritesTheBlackBoxWithTheLastCyclesOfEveryLoop) {
  RunOptions o = LockstepRun(600.0);
  o.black_box = ::testing::TempDir() + "/aclm_run_sigterm.bin";
  std::remove(o.black_box.c_str());
  SigtermLater later;
  o.hooks.ctx = &later;
  o.hooks.setup_step = &SigtermLater::Go;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitOk);
  if (later.t.joinable()) later.t.join();
  EXPECT_TRUE(r.stopped_by_signal);
  EXPECT_EQ(r.black_box_dumps, 1);
  BlackBoxContents c;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(o.black_box, &c, &error)) << error;
  EXPECT_EQ(c.header.reason, static_cast<std::int32_t>(BlackBoxReason::kSignal));
  EXPECT_STREQ(c.header.cause, "SIGTERM");
  ASSERT_EQ(c.wbc.size(), 2u);
  for (const auto& v : c.wbc) {
    ASSERT_FALSE(v.empty());
    // The dump waits for the stop sequence (0.2 s of damping): the loops' last cycles are in it.
    EXPECT_GE(static_cast<double>(v.back().t_ns) * 1e-9, r.sim_time - 0.01);
    EXPECT_EQ(v.back().mode, static_cast<std::int32_t>(Mode::kDamping));
    // Consecutive cycles: none lost in the ring.
    for (std::size_t k = 1; k < v.size(); ++k) ASSERT_EQ(v[k].cycle, v[k - 1].cycle + 1) << k;
  }
  ASSERT_FALSE(c.mpc.empty());
  EXPECT_GE(static_cast<double>(c.mpc.back().t_ns) * 1e-9, r.sim_time - 0.05);
}

// A hung MPC solve ends in ACLM_DEMAND (the lockstep timeout): the demand recorder writes the
// black box before the process aborts, its last cycles showing the stall.
TEST(FaultRecordRunDeathTest, HungLoopWritesTheBlackBoxBeforeTheAbort) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::string path = ::testing::TempDir() + "/aclm_run_demand.bin";
  std::remove(path.c_str());
  EXPECT_DEATH(
      {
        RunOptions o = LockstepRun(3.0);
        o.hooks.stall_mpc_after_s = 0.5;
        o.lockstep_timeout_s = 1.0;
        o.black_box = path;
        (void)RunTeam(o);
      },
      "black box written: .*aclm_run_demand.bin");
  BlackBoxContents c;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(path, &c, &error)) << error;
  EXPECT_EQ(c.header.reason, static_cast<std::int32_t>(BlackBoxReason::kDemand));
  EXPECT_NE(std::string(c.header.cause).find("the stepper waited too long for the MPC solve"), std::string::npos)
      << c.header.cause;
  ASSERT_FALSE(c.mpc.empty());
  // The stall: the last solve recorded is the one before 0.5 s.
  EXPECT_LE(c.mpc.back().t_ns, 500'000'000);
  ASSERT_FALSE(c.wbc[0].empty());
  EXPECT_GE(c.wbc[0].back().t_ns, 500'000'000);
}

// A counted fault reaches the telemetry: robot 0's NaN drill at 1 s appears in its
// lcmt_fault_counters (ACLM_FAULTS_0) with the count and the cause, as aclm doctor --listen
// prints it.
TEST(FaultRecordRun, CountedFaultReachesTheTelemetryWithItsCause) {
  const std::string url = "udpm://239.255.76.69:" + std::to_string(7700 + (::getpid() % 200)) + "?ttl=0";
  {
    lcm::LCM probe(url);
    if (!probe.good()) GTEST_SKIP() << "no UDP multicast route on this machine";
  }
  RunOptions o = LockstepRun(1.5);
  o.nan_drill_at = 1.0;
  o.lcm_url = url;
  std::map<int, FaultTelemetry> latest;
  std::atomic<bool> done{false};
  // One subscription for the whole run and 0.5 s after it: the last counters, published as
  // the run ends, arrive whatever the load (windows of their own each left a gap between
  // them, and under a loaded ctest -j2 the mpc loop's final message once fell in one).
  std::thread listener([&] {
    std::string e;
    (void)ListenFaultCountersUntil(url, done, 0.5, &latest, &e);
  });
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitRobotFault);
  done.store(true);
  listener.join();
  ASSERT_EQ(latest.count(0), 1u) << "no ACLM_FAULTS_0 message";
  const FaultTelemetry& f = latest[0];
  constexpr int kCommandNonFinite = 2;
  EXPECT_GT(f.number[kCommandNonFinite], 0);
  EXPECT_GE(f.last_t_ns[kCommandNonFinite], 1'000'000'000);
  EXPECT_STREQ(f.last_cause.data(), "command_nonfinite: the command held a NaN/Inf; damping was sent");
  ASSERT_EQ(latest.count(1), 1u) << "no ACLM_FAULTS_1 message";
  EXPECT_EQ(latest[1].number[kCommandNonFinite], 0);  // robot 1 only went to damping
  EXPECT_EQ(latest.count(16), 1u) << "no ACLM_FAULTS_16 (mpc) message";
}

}  // namespace
}  // namespace aclm::firmware

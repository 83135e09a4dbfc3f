// Whole runs of the team runtime on the simulated HAL (--clock sim, lockstep) and the CAN
// refusal path. Each run is real: the RT threads, the plan hand-off, the safety supervisor.
#include "aclm/firmware/config/config.h"
#include "aclm/firmware/runtime/team_runtime.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("ACLM_SOURCE_DIR");
  return s ? s : ".";
}

RunOptions SimOptions(double duration) {
  RunOptions o;
  o.hal = "sim";
  o.clock = "sim";
  o.duration = duration;
  o.config_dirs = {SourceDir() + "/firmware/config"};
  o.lcm_url = "memq://";
  o.quiet = true;
  return o;
}

// Allocation counts per RT thread, from the thread itself (CountThisThread after set-up).
struct ThreadAllocs {
  static constexpr int kMax = 16;
  std::array<testing::AllocCounts, kMax> at_start{};
  std::array<testing::AllocCounts, kMax> at_end{};
  std::array<std::atomic<int>, kMax> started{};
  std::array<std::atomic<int>, kMax> finished{};
  static void Started(void* ctx, int t) {
    auto* self = static_cast<ThreadAllocs*>(ctx);
    testing::CountThisThread(true);
    self->at_start[static_cast<std::size_t>(t)] = testing::ThreadCounts();
    self->started[static_cast<std::size_t>(t)].store(1);
  }
  static void Finished(void* ctx, int t) {
    auto* self = static_cast<ThreadAllocs*>(ctx);
    self->at_end[static_cast<std::size_t>(t)] = testing::ThreadCounts();
    testing::CountThisThread(false);
    self->finished[static_cast<std::size_t>(t)].store(1);
  }
  std::int64_t Delta(int t) const {
    const auto k = static_cast<std::size_t>(t);
    return (at_end[k].mallocs - at_start[k].mallocs) + (at_end[k].frees - at_start[k].frees) +
           (at_end[k].news - at_start[k].news) + (at_end[k].deletes - at_start[k].deletes);
  }
  // Counts the RT threads of the run `o` describes.
  void Install(RunOptions* o) {
    o->hooks.rt_thread_started = &ThreadAllocs::Started;
    o->hooks.rt_thread_finished = &ThreadAllocs::Finished;
    o->hooks.ctx = this;
  }
  // Each of the first `threads` RT threads finished and allocated nothing after its set-up.
  void ExpectFinishedWithoutAllocating(int threads) const {
    for (int t = 0; t < threads; ++t) {
      EXPECT_EQ(finished[static_cast<std::size_t>(t)].load(), 1) << "thread " << t;
      EXPECT_EQ(Delta(t), 0) << "thread " << t << " allocated after start-up";
    }
  }
};

// A thread preempted right after it counted itself ready (here: the mpc thread, held 0.3 s
// while the gate opens and the stepper asks for the first solve) still sees the first
// `start`: it read the event's generation before it said ready. (Read after, it waited for a
// second signal that never came and the stepper's lockstep wait ended the run.)
TEST(TeamRuntime, AThreadSlowAfterItIsReadyMissesNoLockstepSignal) {
  RunOptions o = SimOptions(1.0);
  o.lockstep_timeout_s = 5.0;
  o.hooks.rt_thread_ready = [](void*, int thread) {
    if (thread == 2) {  // wbc-0, wbc-1, mpc
      const timespec ts{0, 300'000'000};
      nanosleep(&ts, nullptr);
    }
  };
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  EXPECT_EQ(r.stepper_steps, 500);
  EXPECT_GE(r.mpc_solves, 99);
}

TEST(TeamRuntime, FiveSecondLockstepRunAllocatesNothingOnRtThreads) {
  ASSERT_TRUE(testing::HooksInstalled());
  ThreadAllocs allocs;
  RunOptions o = SimOptions(5.0);
  allocs.Install(&o);
  RunResult r;
  const int rc = RunTeam(o, &r);
  ASSERT_EQ(rc, kExitOk);
  ASSERT_EQ(r.robots, 2);
  const int threads = r.robots + 2;  // wbc-0, wbc-1, mpc, stepper
  for (int t = 0; t < threads; ++t) EXPECT_EQ(allocs.started[static_cast<std::size_t>(t)].load(), 1) << "thread " << t;
  allocs.ExpectFinishedWithoutAllocating(threads);
  // The loops did their full work: 5 s at 500 Hz per robot, 100 Hz plans, every robot carried.
  for (int i = 0; i < r.robots; ++i) {
    EXPECT_GE(r.wbc_iterations[static_cast<std::size_t>(i)], 2499) << "robot " << i;
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << "robot " << i;
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].nan_commands, 0);
  }
  EXPECT_GE(r.stepper_steps, 2499);
  EXPECT_GE(r.mpc_solves, 499);
  EXPECT_GE(r.plans_published, 499);
  EXPECT_NEAR(r.sim_time, 5.0, 0.01);
}

// Issue 12 parts 2 and 3: a model error and the force-only wrench mode change the run (the
// trace hash) but not the RT threads' allocation behaviour (the WBC reference's zeroed torque
// is on the wbc threads).
TEST(TeamRuntime, ModelErrorAndForceOnlyModeAllocateNothingOnRtThreads) {
  ASSERT_TRUE(testing::HooksInstalled());
  RunOptions base = SimOptions(2.0);
  RunResult r0;
  ASSERT_EQ(RunTeam(base, &r0), kExitOk);
  ThreadAllocs allocs;
  RunOptions o = SimOptions(2.0);
  o.model_error_mass = 0.3;
  o.model_error_inertia = -0.3;
  o.wrench_mode = "force";
  allocs.Install(&o);
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  const int threads = r.robots + 2;
  allocs.ExpectFinishedWithoutAllocating(threads);
  EXPECT_NE(r.trace_hash, r0.trace_hash);
  for (int i = 0; i < r.robots; ++i) {
    EXPECT_GE(r.wbc_iterations[static_cast<std::size_t>(i)], 999) << "robot " << i;
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << "robot " << i;
  }
}

// Payload identification (--identify-payload): the hand-wrench estimate in every wbc thread
// and the mpc thread's hand-off to and from the payload-id thread allocate nothing on the RT
// threads, and the lockstep hand-off keeps a run deterministic: the same seed gives the same
// state hash twice, and the identified model changes the run (the model is 30 % heavy).
TEST(TeamRuntime, PayloadIdentificationAllocatesNothingOnRtThreadsAndIsDeterministic) {
  ASSERT_TRUE(testing::HooksInstalled());
  RunOptions o = SimOptions(2.0);
  o.noise = 1.0;
  o.seed = 5;
  o.model_error_mass = 0.3;
  RunResult plain;
  ASSERT_EQ(RunTeam(o, &plain), kExitOk);
  EXPECT_FALSE(plain.identification.enabled);
  o.identify_payload = true;
  ThreadAllocs allocs;
  RunOptions g = o;
  allocs.Install(&g);
  RunResult a, b;
  ASSERT_EQ(RunTeam(g, &a), kExitOk);
  allocs.ExpectFinishedWithoutAllocating(a.robots + 2);
  ASSERT_EQ(RunTeam(o, &b), kExitOk);
  EXPECT_EQ(a.trace_hash, b.trace_hash);
  EXPECT_NE(a.trace_hash, plain.trace_hash);
  ASSERT_TRUE(a.identification.enabled);
  EXPECT_TRUE(a.identification.mass_identified);
  EXPECT_GT(a.identification.applied, 0);
  EXPECT_NEAR(a.identification.mass, a.identification.true_mass, 0.05 * a.identification.true_mass);
  for (int i = 0; i < a.robots; ++i) {
    EXPECT_EQ(a.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << "robot " << i;
  }
}

TEST(TeamRuntime, LockstepIsDeterministicForASeed) {
  RunOptions o = SimOptions(1.0);
  o.noise = 1.0;  // sensor noise on: the seed matters
  o.seed = 7;
  RunResult a, b, c;
  ASSERT_EQ(RunTeam(o, &a), kExitOk);
  ASSERT_EQ(RunTeam(o, &b), kExitOk);
  o.seed = 8;
  ASSERT_EQ(RunTeam(o, &c), kExitOk);
  EXPECT_GE(a.stepper_steps, 499);
  EXPECT_EQ(a.stepper_steps, b.stepper_steps);
  EXPECT_EQ(a.trace_hash, b.trace_hash);
  EXPECT_NE(a.trace_hash, c.trace_hash);
  ASSERT_EQ(a.transitions.size(), b.transitions.size());
  for (std::size_t k = 0; k < a.transitions.size(); ++k) {
    EXPECT_EQ(a.transitions[k].t_ns, b.transitions[k].t_ns);
    EXPECT_EQ(a.transitions[k].to, b.transitions[k].to);
  }
}

// RunOptions::monitor_obstacles (aclm experiment obstacles): the obstacle monitor runs after
// every physics step on the stepper thread and the CBF counts on the mpc thread; neither
// allocates on an RT thread, and the run is the same (trace hash, transitions) as without them.
TEST(TeamRuntime, ObstacleMonitorChangesNothingAndAllocatesNothingOnRtThreads) {
  ASSERT_TRUE(testing::HooksInstalled());
  RunOptions o = SimOptions(3.0);
  o.scenario = "two-robots-obstacle-course-box";
  o.noise = 1.0;
  o.seed = 5;
  RunResult plain;
  ASSERT_EQ(RunTeam(o, &plain), kExitOk);
  EXPECT_FALSE(plain.obstacles.monitored);

  ThreadAllocs allocs;
  o.monitor_obstacles = true;
  allocs.Install(&o);
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  allocs.ExpectFinishedWithoutAllocating(r.robots + 2);
  EXPECT_EQ(r.trace_hash, plain.trace_hash) << "the obstacle monitor changed the run";
  EXPECT_EQ(r.transitions.size(), plain.transitions.size());
  // It did its work: every physics step observed, one sample per period, every solve counted.
  const ObstacleReport& q = r.obstacles;
  ASSERT_TRUE(q.monitored);
  EXPECT_EQ(q.obstacles.size(), 5u);
  EXPECT_EQ(q.physics_steps, 2 * r.stepper_steps);  // two physics steps per 2-ms period
  EXPECT_GE(static_cast<std::int64_t>(q.t.size()), r.stepper_steps - 1);
  EXPECT_EQ(q.cbf_solves, r.mpc_solves - r.mpc_failures);
  // The plans' CBF series: one row per counted solve, per robot too, finite.
  EXPECT_EQ(static_cast<std::int64_t>(q.plan_cbf_t.size()), q.cbf_solves);
  ASSERT_EQ(q.plan_cbf_robot.size(), static_cast<std::size_t>(r.robots));
  for (const std::vector<double>& each : q.plan_cbf_robot) {
    ASSERT_EQ(each.size(), q.plan_cbf_t.size());
    for (double b : each) EXPECT_TRUE(std::isfinite(b));
  }
  for (std::size_t b = 0; b < q.clearance.size(); ++b) {
    for (double c : q.clearance[b]) EXPECT_TRUE(std::isfinite(c) && c > 0.0) << "body " << b;
  }
}

// RunOptions::record_series (aclm experiment terrains): the series come from the rows the RT
// loops already log, so the RT threads still allocate nothing and the run is the same
// (trace hash, transitions) as one without them; the series hold one sample per period with
// the runtime's own tracking maximum and finite joint margins.
TEST(TeamRuntime, RecordedSeriesChangeNothingAndAllocateNothingOnRtThreads) {
  ASSERT_TRUE(testing::HooksInstalled());
  RunOptions o = SimOptions(3.0);
  o.noise = 1.0;
  o.seed = 5;
  RunResult plain;
  ASSERT_EQ(RunTeam(o, &plain), kExitOk);
  EXPECT_EQ(plain.series.size(), 0u);

  ThreadAllocs allocs;
  o.log = ::testing::TempDir() + "/aclm_series_test.csv";
  o.record_series = true;
  allocs.Install(&o);
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  allocs.ExpectFinishedWithoutAllocating(r.robots + 2);
  EXPECT_EQ(r.trace_hash, plain.trace_hash) << "recording the series changed the run";
  EXPECT_EQ(r.transitions.size(), plain.transitions.size());
  EXPECT_DOUBLE_EQ(r.goal_pos_err, plain.goal_pos_err);

  const RunSeries& s = r.series;
  ASSERT_GE(static_cast<std::int64_t>(s.size()), r.wbc_iterations[0] - 1);
  ASSERT_LE(static_cast<std::int64_t>(s.size()), r.wbc_iterations[0] + 1);
  ASSERT_EQ(s.joint_margin.size(), s.size());
  double track_max = 0.0, margin_min = 1e9;
  int tracked = 0, margins = 0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_TRUE(std::isfinite(s.payload_x[k]) && std::isfinite(s.payload_yaw[k])) << "period " << k;
    if (k > 0) {
      EXPECT_GT(s.t[k], s.t[k - 1]);
    }
    if (std::isfinite(s.track_pos[k])) {
      ++tracked;
      track_max = std::max(track_max, s.track_pos[k]);
    }
    if (std::isfinite(s.joint_margin[k])) {
      ++margins;
      margin_min = std::min(margin_min, s.joint_margin[k]);
      EXPECT_TRUE(s.margin_robot[k] == 0 || s.margin_robot[k] == 1) << "period " << k;
      EXPECT_GE(s.margin_joint[k], 0);
      EXPECT_LT(s.margin_joint[k], hal::kJoints);
    }
  }
  EXPECT_GT(tracked, 500) << "the plan was tracked for under 1 s of 3";
  EXPECT_GT(margins, 500);
  EXPECT_DOUBLE_EQ(track_max, r.payload_track_pos_max);
  EXPECT_LT(track_max, 0.3);        // m: the team carries on flat ground
  EXPECT_GT(margin_min, -0.1);      // no joint past the fault threshold (no fault)
  EXPECT_LT(margin_min, 3.0);       // rad: a real margin, not the initial infinity
  std::filesystem::remove(o.log);

  // The series come from the log's rows: without a log file the option is refused.
  RunOptions bad = SimOptions(0.1);
  bad.record_series = true;
  EXPECT_EQ(RunTeam(bad), kExitUsage);
}

TEST(TeamRuntime, StalePlanHoldsTheWholeTeamAtOnce) {
  RunOptions o = SimOptions(1.6);
  o.mpc_stop_after = 1.0;  // the MPC stops publishing at t = 1 s
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  std::array<std::int64_t, hal::kMaxRobots> carry_at{}, hold_at{};
  carry_at.fill(-1);
  hold_at.fill(-1);
  for (const Transition& t : r.transitions) {
    const auto i = static_cast<std::size_t>(t.robot);
    if (t.to == Mode::kCarry) carry_at[i] = t.t_ns;
    if (t.from == Mode::kCarry && t.to == Mode::kReady) {
      EXPECT_EQ(t.why, Trigger::kStalePlan);
      hold_at[i] = t.t_ns;
    }
    EXPECT_NE(t.to, Mode::kFault) << "robot " << int(t.robot);
  }
  for (int i = 0; i < r.robots; ++i) {
    const auto k = static_cast<std::size_t>(i);
    ASSERT_GE(carry_at[k], 0) << "robot " << i << " never carried";
    ASSERT_GE(hold_at[k], 0) << "robot " << i << " never held";
    EXPECT_EQ(hold_at[k], hold_at[0]) << "robot " << i << " held alone";
    EXPECT_EQ(r.robot[k].final_mode, Mode::kReady);
  }
  // The last plan was computed from the state at ≤ 1.0 s; stale after 0.1 s more (SafetyConfig),
  // seen by the supervisor within one MPC period plus one control period.
  const double hold_s = static_cast<double>(hold_at[0]) * 1e-9;
  EXPECT_GT(hold_s, 1.0 + 0.1 - 0.0105);
  EXPECT_LT(hold_s, 1.0 + 0.1 + 0.0125);
}

// The stale-plan limit comes from the scenario's [safety] table: 0.05 s instead of 0.1 s.
TEST(TeamRuntime, StalePlanLimitIsReadFromTheScenario) {
  const std::string dir = ::testing::TempDir() + "/aclm_stale_cfg";
  std::filesystem::create_directories(dir + "/scenarios");
  std::ifstream in(SourceDir() + "/firmware/config/scenarios/one-robot-flat.toml");
  ASSERT_TRUE(in.good());
  std::stringstream text;
  text << in.rdbuf() << "\n[safety]\nplan_stale_after = 0.05\n";
  const std::string file = dir + "/scenarios/one-robot-stale.toml";
  {
    std::ofstream out(file);
    out << text.str();
  }
  RunOptions o = SimOptions(1.3);
  o.config_file = file;
  o.mpc_stop_after = 1.0;
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  std::int64_t hold_at = -1;
  for (const Transition& t : r.transitions) {
    if (t.from == Mode::kCarry && t.to == Mode::kReady && t.why == Trigger::kStalePlan) hold_at = t.t_ns;
  }
  ASSERT_GE(hold_at, 0) << "never held";
  const double hold_s = static_cast<double>(hold_at) * 1e-9;
  EXPECT_GT(hold_s, 1.0 + 0.05 - 0.0105);
  EXPECT_LT(hold_s, 1.0 + 0.05 + 0.0125);
}

// A NaN in robot 0's WBC output at t = 1 s: it is a fault (robot 0 latches fault, the teammate
// goes to damping), and what reaches the HAL is the damping command, never the NaN.
TEST(TeamRuntime, NanIsAFaultNeverACommand) {
  RunOptions o = SimOptions(1.3);
  o.nan_drill_at = 1.0;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitRobotFault);
  std::int64_t fault_at = -1, damp_at = -1;
  for (const Transition& t : r.transitions) {
    if (t.robot == 0 && t.to == Mode::kFault) {
      EXPECT_EQ(t.why, Trigger::kNaN);
      EXPECT_STREQ(t.reason.data(), "NaN: robot 0 non-finite command");
      fault_at = t.t_ns;
    }
    if (t.robot == 1 && t.to == Mode::kDamping && t.why == Trigger::kTeammateFault) damp_at = t.t_ns;
  }
  ASSERT_GE(fault_at, 0);
  EXPECT_EQ(damp_at, fault_at);
  // Seen within two control periods (2 ms each) of the first NaN.
  EXPECT_GE(fault_at, 1'000'000'000);
  EXPECT_LE(fault_at, 1'004'000'000);
  EXPECT_GE(r.robot[0].nan_commands, 1);
  EXPECT_EQ(r.robot[0].hal_errors, 0) << "a non-sendable command reached the HAL";
  EXPECT_EQ(r.robot[0].final_mode, Mode::kFault);
  EXPECT_EQ(r.robot[1].final_mode, Mode::kDamping);
  // The summary names what happened to each robot.
  EXPECT_EQ(r.robot[0].last_fault, "NaN: robot 0 non-finite command");
  EXPECT_EQ(r.robot[1].last_fault, "teammate fault: robot 1 damps, robot 0 faulted");
}

// RunOptions::stop_on_fault (aclm experiment terrains): the NaN drill's fault at 1 s starts
// the stop sequence, so a 3 s run ends after the shutdown damping (0.2 s), not at 3 s.
TEST(TeamRuntime, StopOnFaultEndsTheRunAfterTheShutdownDamping) {
  RunOptions o = SimOptions(3.0);
  o.nan_drill_at = 1.0;
  o.stop_on_fault = true;
  RunResult r;
  (void)RunTeam(o, &r);
  bool faulted = false;
  for (const Transition& t : r.transitions) faulted = faulted || (t.robot == 0 && t.to == Mode::kFault);
  EXPECT_TRUE(faulted);
  EXPECT_GT(r.sim_time, 1.0 + 0.2 - 0.01);
  EXPECT_LT(r.sim_time, 1.0 + 0.2 + 0.05);
  EXPECT_FALSE(r.stopped_by_signal);
  EXPECT_EQ(r.robot[0].hal_errors, 0);
}

// The wall-clock path: absolute-time periodic loops on the simulated HAL. Only that the loops
// ran and were measured is checked — never how fast (machine noise).
// Issue 13: a NaN found mid-plan. The plan's stamp used to be written before the check and the
// plan published anyway (the WBC then sampled the NaN). Now such a plan is never published:
// the last good plan ages and the stale-plan hold puts the whole team in ready, no fault.
TEST(TeamRuntime, NanMidPlanIsNeverPublishedAndTheTeamHolds) {
  RunOptions o = SimOptions(1.6);
  o.plan_nan_drill_at = 1.0;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitOk);
  EXPECT_GE(r.mpc_rejected_plans, 50);  // every solve from 1.0 s on (100 Hz)
  std::int64_t hold_at = -1;
  for (const Transition& t : r.transitions) {
    EXPECT_NE(t.to, Mode::kFault) << t.reason.data();
    if (t.robot == 0 && t.from == Mode::kCarry && t.to == Mode::kReady && t.why == Trigger::kStalePlan) hold_at = t.t_ns;
  }
  ASSERT_GE(hold_at, 1'000'000'000);
  EXPECT_LE(hold_at, 1'200'000'000);  // the 0.1 s stale limit after the last good plan, plus a period
  for (int i = 0; i < r.robots; ++i) {
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].nan_commands, 0);
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kReady);
  }
}

// Issue 13: a NaN hand position in the observation (0.1 s of it) used to poison the MPC
// source's filters, so every later solve failed. The runtime keeps a non-finite observation
// from the plan source; once the NaN is gone the solves succeed and the team carries again.
TEST(TeamRuntime, NanObservationDoesNotPoisonLaterSolves) {
  RunOptions o = SimOptions(2.5);
  o.observe_nan_drill_at = 1.0;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitOk);
  EXPECT_GE(r.mpc_rejected_observations, 9);
  EXPECT_LE(r.mpc_rejected_observations, 11);
  EXPECT_EQ(r.mpc_failures, r.mpc_rejected_observations) << "a solve failed after the NaN was gone";
  for (int i = 0; i < r.robots; ++i) {
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].final_mode, Mode::kCarry) << "robot " << i;
    EXPECT_EQ(r.robot[static_cast<std::size_t>(i)].nan_commands, 0);
  }
}

TEST(TeamRuntime, WallClockRunMeasuresEveryLoop) {
  RunOptions o = SimOptions(1.0);
  o.clock = "wall";
  RunResult r;
  ASSERT_EQ(RunTeam(o, &r), kExitOk);
  EXPECT_GT(r.stepper_steps, 0);
  EXPECT_GT(r.plans_published, 0);
  ASSERT_EQ(r.loops.size(), static_cast<std::size_t>(r.robots + 2));
  for (const LoopProfile& lp : r.loops) {
    EXPECT_GT(lp.iterations, 0) << lp.name;
    bool has_wake = false;
    for (const StageProfile& sp : lp.stages) {
      has_wake = has_wake || (sp.name == "wake_latency" && sp.hist.count() > 0);
    }
    EXPECT_TRUE(has_wake) << lp.name << " has no wake-up latency samples";
  }
}

TEST(TeamRuntime, CanRefusesToRunWhenRtIsRefused) {
  RunOptions o;
  o.hal = "can";
  o.clock = "wall";
  o.duration = 0.1;
  o.cpus = "63";  // no such CPU: the affinity request is refused
  o.config_dirs = {SourceDir() + "/firmware/config"};
  o.telemetry = false;
  o.quiet = true;
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitRtRefused);
  EXPECT_TRUE(r.rt_refused);
  EXPECT_FALSE(r.all_rt_granted);
  ASSERT_FALSE(r.grants.empty());
  // With --allow-non-rt the refusal is waived; what follows (opening the CAN sockets) is
  // whatever the machine allows, but never the RT refusal.
  o.allow_non_rt = true;
  RunResult r2;
  const int rc2 = RunTeam(o, &r2);
  EXPECT_NE(rc2, kExitRtRefused);
  EXPECT_FALSE(r2.rt_refused);
}

TEST(TeamRuntime, RejectsBadOptions) {
  RunOptions o = SimOptions(0.1);
  o.cpus = "0-";
  EXPECT_EQ(RunTeam(o), kExitUsage);
  o = SimOptions(0.1);
  o.clock = "fast";
  EXPECT_EQ(RunTeam(o), kExitUsage);
  o = SimOptions(0.1);
  o.hal = "can";
  o.ground_truth = true;  // the CAN HAL has no ground truth
  EXPECT_EQ(RunTeam(o), kExitUsage);
  // CAN configs: two for the one-robot scenario, interfaces that do not add up, one
  // interface for two robots — each refused before any socket is opened.
  o = SimOptions(0.1);
  o.hal = "can";
  o.scenario = "one-robot-flat";
  o.can_config = "b1-z1,b1-z1";
  EXPECT_EQ(RunTeam(o), kExitFailure);
  o.can_config = "b1-z1";
  o.can_interfaces = "vcan0,vcan1";
  EXPECT_EQ(RunTeam(o), kExitFailure);
  o = SimOptions(0.1);
  o.hal = "can";
  o.can_config = "b1-z1,b1-z1";  // two robots, both on can0..can6
  EXPECT_EQ(RunTeam(o), kExitFailure);
  o = SimOptions(0.1);
  o.scenario = "no-such-scenario";
  EXPECT_EQ(RunTeam(o), kExitFailure);
  // --motion: a name it does not know, and a program for the reference source where the
  // distributed MPC plans (the default scenario has a payload).
  o = SimOptions(0.1);
  o.motion = "hop";
  EXPECT_EQ(RunTeam(o), kExitUsage);
  o = SimOptions(0.1);
  o.motion = "walk";
  EXPECT_EQ(RunTeam(o), kExitUsage);
  // Issue 13: a duration that does not fit the run's int64 ns clock is refused (1e10 s used
  // to wrap and end the run after one period with exit 0).
  o = SimOptions(1e10);
  EXPECT_EQ(RunTeam(o), kExitUsage);
  o = SimOptions(0.1);
  o.mpc_stop_after = 1e12;
  EXPECT_EQ(RunTeam(o), kExitUsage);
  // Issue 13: an output that cannot be written is refused before the run (no RT thread runs).
  o = SimOptions(0.1);
  o.log = "/nonexistent-dir/run.csv";
  RunResult r;
  EXPECT_EQ(RunTeam(o, &r), kExitFailure);
  EXPECT_EQ(r.wbc_iterations[0], 0);
}

// Issue 13: with --hal can, a failure to start LCM left the robots running with no command
// channel (telemetry was only "disabled"). It is refused before any CAN bus is opened.
TEST(TeamRuntime, CanRefusesToRunWithoutItsCommandChannel) {
  RunOptions o = SimOptions(0.1);
  o.hal = "can";
  o.allow_non_rt = true;   // past the RT check, which comes first
  o.lcm_url = "nope://";   // LCM cannot open this provider
  o.quiet = true;
  ::testing::internal::CaptureStderr();
  const int rc = RunTeam(o);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(rc, kExitFailure);
  EXPECT_NE(err.find("LCM failed to start"), std::string::npos) << err;
  EXPECT_NE(err.find("refusing to drive motors"), std::string::npos) << err;
}

// Issue 13: a thread that cannot be created used to end in std::terminate (an uncaught
// std::system_error from std::thread). It is a clean set-up failure now: exit 1, the threads
// already created joined, nothing ran.
TEST(TeamRuntime, ThreadCreationFailureIsACleanSetupError) {
  for (const int failing : {0, 1, 2}) {  // wbc-0, wbc-1, mpc
    RunOptions o = SimOptions(0.5);
    o.hooks.fail_thread_creation = failing;
    RunResult r;
    EXPECT_EQ(RunTeam(o, &r), kExitFailure) << "thread " << failing;
    EXPECT_EQ(r.wbc_iterations[0], 0);
    EXPECT_EQ(r.mpc_solves, 0);
  }
}

// Issue 13: between motor activation and the first loop tick the motors got no frame while
// the plan source was made (the MPC's workspaces and worker threads: far longer than the
// drivers' 25 ms watchdog, so they fell out of motor mode before the first command). The
// plan source is made before the motors are activated now, and the loops are released right
// after activation: nothing but the first reading lies between.
struct SetupSteps {
  std::array<const char*, 8> step{};
  int count = 0;
  static void Record(void* ctx, const char* s) {
    auto* self = static_cast<SetupSteps*>(ctx);
    if (self->count < static_cast<int>(self->step.size())) self->step[static_cast<std::size_t>(self->count)] = s;
    ++self->count;
  }
};

TEST(TeamRuntime, MotorsAreActivatedOnlyOnceThePlanSourceExists) {
  for (const char* planner : {"mpc", "reference"}) {
    RunOptions o = SimOptions(0.2);
    o.planner = planner;
    SetupSteps steps;
    o.hooks.ctx = &steps;
    o.hooks.setup_step = &SetupSteps::Record;
    RunResult r;
    ASSERT_EQ(RunTeam(o, &r), kExitOk) << planner;
    ASSERT_EQ(steps.count, 3) << planner;
    EXPECT_STREQ(steps.step[0], "plan source") << planner;
    EXPECT_STREQ(steps.step[1], "motors active") << planner;
    EXPECT_STREQ(steps.step[2], "go") << planner;
    EXPECT_GT(r.wbc_iterations[0], 0) << planner;  // the run went on to its loops
  }
}

// Issue 13: the simulator's own lockstep wait (SimWorld::WaitForAllCommands, the stepper
// waiting for every robot's command) had no timeout. A hung wbc thread is named by the
// stepper's wait now (the waits on the stepper get twice the limit, so the loop that waits
// for the hung one speaks first).
TEST(TeamRuntimeDeathTest, HungWbcThreadIsNamedByTheStepperWait) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        RunOptions o = SimOptions(3.0);
        o.hooks.stall_wbc_after_s = 0.5;
        o.lockstep_timeout_s = 1.0;
        (void)RunTeam(o);
      },
      "the stepper waited too long for a wbc thread's command");
}

// Issue 13: the lockstep waits had no timeout, so a hung loop froze the run for ever. Now a
// wait longer than lockstep_timeout_s ends in ACLM_DEMAND (the safe stop, then abort).
TEST(TeamRuntimeDeathTest, HungLoopEndsInTheSafeStopInsteadOfWaitingForever) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        RunOptions o = SimOptions(3.0);
        o.hooks.stall_mpc_after_s = 0.5;
        o.lockstep_timeout_s = 1.0;
        (void)RunTeam(o);
      },
      "lockstep wait timed out: the stepper waited too long for the MPC solve");
}

// SIGTERM to a running `aclm run`: every robot goes to damping, then the motors leave
// motor mode, then the process exits 0.
TEST(TeamRuntime, SigtermDampsThenDeactivatesThenExits) {
  const std::string exe = ACLM_EXE_PATH;
  ASSERT_EQ(access(exe.c_str(), X_OK), 0) << exe;
  const std::string out_path = exe + ".sigterm_test.out";
  std::remove(out_path.c_str());  // never read a previous run's output
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::FILE* f = std::freopen(out_path.c_str(), "w", stdout);
    (void)f;
    dup2(fileno(stdout), 2);
    execl(exe.c_str(), exe.c_str(), "run", "--clock", "sim", "--duration", "120", "--no-telemetry", "--no-outputs",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until the loops run (a progress line with the team carrying; progress is printed
  // on wall-clock intervals, so its simulated time varies), at most 120 s.
  const auto t0 = std::chrono::steady_clock::now();
  bool running = false;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    std::ifstream in(out_path);
    std::stringstream ss;
    ss << in.rdbuf();
    if (ss.str().find(" carry x ") != std::string::npos) {  // a progress line in carry
      running = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(running) << "no progress line from the child";
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  pid_t w = 0;
  const auto t1 = std::chrono::steady_clock::now();
  while ((w = waitpid(pid, &status, WNOHANG)) == 0 &&
         std::chrono::steady_clock::now() - t1 < std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (w == 0) kill(pid, SIGKILL);
  ASSERT_EQ(w, pid) << "the child did not exit after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::ifstream in(out_path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string out = ss.str();
  const std::size_t damp0 = out.find("robot 0: carry -> damping (operator stop)");
  const std::size_t damp1 = out.find("robot 1: carry -> damping (operator stop)");
  const std::size_t deact0 = out.find("robot 0: motors deactivated");
  const std::size_t deact1 = out.find("robot 1: motors deactivated");
  ASSERT_NE(damp0, std::string::npos) << out;
  ASSERT_NE(damp1, std::string::npos) << out;
  ASSERT_NE(deact0, std::string::npos) << out;
  ASSERT_NE(deact1, std::string::npos) << out;
  EXPECT_LT(damp0, deact0);
  EXPECT_LT(damp1, deact0);
  EXPECT_LT(deact0, deact1);
  EXPECT_NE(out.find("stopped by signal"), std::string::npos);
}

}  // namespace
}  // namespace aclm::firmware

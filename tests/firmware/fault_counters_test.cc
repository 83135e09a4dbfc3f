// Fault counters (firmware/src/core/fault_counters.cc): every kind of a wbc cycle is counted
// with its last time, its detail and the last cause, without allocating; the mpc kinds count
// on their own; the printed lines name each kind seen.
#include "aclm/firmware/core/fault_counters.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "aclm/firmware/runtime/black_box.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

TEST(FaultCounters, WbcCycleCountsEveryKindWithItsDetailAndTheLastCause) {
  FaultTelemetry c;
  WbcFaultDetail d;
  d.limit_joint = 5;
  d.limit_q = -2.812;
  d.limit_bound = -2.7;
  d.wbc_status = 3;
  const char detail[] = "ladder rung 3: motor 7 missed 10 replies, damping latched";
  d.hal_detail = detail;
  std::int64_t allocations = 0;
  {
    testing::AllocGuard guard;
    CountWbcFaults(kBbJointLimit, d, 1'000'000'000, &c);
    CountWbcFaults(kBbJointLimit | kBbWbcFallback, d, 1'002'000'000, &c);
    CountWbcFaults(kBbCanDamping, d, 1'004'000'000, &c);
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(c.kinds, kBlackBoxFaultBits);
  constexpr int kLimit = 6, kFallback = 7, kDamping = 5;
  EXPECT_EQ(c.number[kLimit], 2);
  EXPECT_EQ(c.last_t_ns[kLimit], 1'002'000'000);
  EXPECT_EQ(c.last_info[kLimit], 5);
  EXPECT_EQ(c.number[kFallback], 1);
  EXPECT_EQ(c.last_info[kFallback], 3);
  EXPECT_EQ(c.number[kDamping], 1);
  EXPECT_EQ(c.number[0], 0);
  EXPECT_EQ(c.last_t_ns[0], -1);
  EXPECT_EQ(c.last_cause_t_ns, 1'004'000'000);
  EXPECT_EQ(std::string(c.last_cause.data()), std::string("can_damping: ") + detail);
  EXPECT_STREQ(FaultKindName(0, kLimit), "joint_limit");
}

// The CAN backend's counters as loop can-i: each kind counts what was added since the last
// count, with the motor or bus that added most as its info; the ladder's rung is the cause of
// a damping; a counter that restarted (activation resets the ladder) counts its new total.
TEST(FaultCounters, CanBackendEventsCountAsTheirOwnLoop) {
  hal::can::CanCounters now;
  CanFaultTotals totals;
  FaultTelemetry c;
  EXPECT_FALSE(CountCanFaults(now, 1, &totals, &c));  // nothing seen yet
  now.motor[3].missing = 4;
  now.motor[7].missing = 9;
  now.bus[2].rx_unknown_id = 1;
  now.bus[2].rx_conflicting = 2;
  bool added = false;
  std::int64_t allocations = 0;
  {
    testing::AllocGuard guard;
    added = CountCanFaults(now, 2'000'000'000, &totals, &c);
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(added);
  EXPECT_EQ(c.kinds, kCanFaultKinds);
  EXPECT_EQ(c.number[kCanFaultMissingReply], 13);
  EXPECT_EQ(c.last_info[kCanFaultMissingReply], 7);  // motor 7 missed most
  EXPECT_EQ(c.number[kCanFaultRxMalformed], 1);
  EXPECT_EQ(c.number[kCanFaultRxConflicting], 2);
  EXPECT_EQ(c.last_info[kCanFaultRxConflicting], 2);  // bus 2
  EXPECT_EQ(c.number[kCanFaultDamping], 0);
  EXPECT_EQ(c.last_t_ns[kCanFaultDamping], -1);
  // Counted once: the same totals again add nothing.
  EXPECT_FALSE(CountCanFaults(now, 2'002'000'000, &totals, &c));
  EXPECT_EQ(c.number[kCanFaultMissingReply], 13);
  // The ladder latches damping: the cause is its rung.
  now.motor[7].missing = 19;
  now.damping_entries = 1;
  now.fault_motor = 7;
  std::snprintf(now.fault_detail.data(), now.fault_detail.size(), "rung missing: motor 7 10 consecutive ticks");
  EXPECT_TRUE(CountCanFaults(now, 2'004'000'000, &totals, &c));
  EXPECT_EQ(c.number[kCanFaultMissingReply], 23);
  EXPECT_EQ(c.number[kCanFaultDamping], 1);
  EXPECT_EQ(c.last_info[kCanFaultDamping], 7);
  EXPECT_STREQ(c.last_cause.data(), "damping: rung missing: motor 7 10 consecutive ticks");
  // Re-activation restarts the backend's counters: the new totals are new events.
  hal::can::CanCounters fresh;
  fresh.motor[1].missing = 2;
  EXPECT_TRUE(CountCanFaults(fresh, 3'000'000'000, &totals, &c));
  EXPECT_EQ(c.number[kCanFaultMissingReply], 25);
  EXPECT_EQ(c.last_info[kCanFaultMissingReply], 1);
  EXPECT_EQ(FaultLoopName(kCanLoopIdBase + 1), "can-1");
  EXPECT_STREQ(FaultKindName(kCanLoopIdBase, kCanFaultRxConflicting), "rx_conflicting");
  EXPECT_STREQ(FaultKindName(kMpcLoopIdForFaults, kMpcFaultOverrun), "overrun");
}

TEST(FaultCounters, JointLimitCauseNamesTheJointAndItsValue) {
  FaultTelemetry c;
  WbcFaultDetail d;
  d.limit_joint = 2;
  d.limit_q = -2.812;
  d.limit_bound = -2.7;
  CountWbcFaults(kBbJointLimit, d, 5, &c);
  EXPECT_STREQ(c.last_cause.data(), "joint_limit: joint 2 at -2.812 rad, limit -2.700 rad");
}

TEST(FaultCounters, PrintedLinesNameEveryKindSeen) {
  FaultTelemetry c;
  c.kinds = kMpcFaultKinds;
  CountFault(kMpcFaultRejectedObservation, 2'000'000'000, -1, "rejected_observation: not finite", &c);
  CountFault(kMpcFaultRejectedObservation, 2'010'000'000, -1, "rejected_observation: not finite", &c);
  const std::string path = ::testing::TempDir() + "/aclm_fault_counters.txt";
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr);
  PrintFaultCounters(kMpcLoopIdForFaults, c, f);
  std::fclose(f);
  f = std::fopen(path.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char buf[2048] = {};
  const std::size_t n = std::fread(buf, 1, sizeof(buf) - 1, f);
  std::fclose(f);
  const std::string text(buf, n);
  EXPECT_NE(text.find("mpc: at 2.010 s"), std::string::npos) << text;
  EXPECT_NE(text.find("rejected_observation          2  last 2.010 s"), std::string::npos) << text;
  EXPECT_NE(text.find("last cause at 2.010 s: rejected_observation: not finite"), std::string::npos) << text;
  EXPECT_EQ(text.find("solve_failed"), std::string::npos) << text;  // never seen: not listed
}

}  // namespace
}  // namespace aclm::firmware

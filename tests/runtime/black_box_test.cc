// The black-box recorder (firmware/src/runtime/black_box.cc, black_box_file.cc): the ring
// wraps around in order and keeps exactly the last 10 s, Push and the dump allocate nothing,
// a dump reads back with its header, a torn slot is dropped, a wrong header field is named,
// a part of a team records its own loops under its own name (and a version-1 file still
// reads), and a failed ACLM_DEMAND writes the box.
#include "aclm/firmware/runtime/black_box.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "aclm/base/check.h"
#include "aclm/firmware/core/output_path.h"
#include "aclm/firmware/runtime/black_box_file.h"
#include "aclm/firmware/runtime/runtime_role.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

constexpr std::int64_t kPeriod = 2'000'000;  // 500 Hz

// The box's rings that the test's box has (a missing one ends the test binary).
BlackBoxRing<WbcRecord>& Wbc(BlackBox& box, int robot) {
  BlackBoxRing<WbcRecord>* r = box.wbc(robot);
  if (r == nullptr) std::abort();
  return *r;
}
BlackBoxRing<MpcRecord>& Mpc(BlackBox& box) {
  BlackBoxRing<MpcRecord>* r = box.mpc();
  if (r == nullptr) std::abort();
  return *r;
}

WbcRecord Cycle(std::int64_t k) {
  WbcRecord r;
  r.t_ns = k * kPeriod;
  r.cycle = k;
  r.q[0] = static_cast<float>(k);
  return r;
}

TEST(BlackBoxRing, BeforeWrappingHoldsEveryRecordInOrder) {
  BlackBoxRing<WbcRecord> ring(BlackBox::CapacityFor(kPeriod));
  for (int k = 0; k < 10; ++k) ring.Push(Cycle(k));
  std::vector<WbcRecord> out(ring.capacity());
  ASSERT_EQ(ring.Snapshot(out.data()), 10u);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(out[static_cast<std::size_t>(k)].cycle, k);
}

TEST(BlackBoxRing, WrapsAroundInOrderAndKeepsExactlyTheLastTenSeconds) {
  BlackBoxRing<WbcRecord> ring(BlackBox::CapacityFor(kPeriod));
  ASSERT_EQ(ring.capacity(), 5002u);  // 10 s at 500 Hz, two to spare
  const std::int64_t n = 3 * static_cast<std::int64_t>(ring.capacity()) + 7;
  std::int64_t allocations = 0;
  {
    testing::AllocGuard guard;
    for (std::int64_t k = 0; k < n; ++k) ring.Push(Cycle(k));
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(ring.written(), static_cast<std::uint64_t>(n));
  std::vector<WbcRecord> out(ring.capacity());
  const std::size_t got = ring.Snapshot(out.data());
  ASSERT_EQ(got, ring.capacity());
  for (std::size_t i = 0; i < got; ++i) {
    EXPECT_EQ(out[i].cycle, n - static_cast<std::int64_t>(got) + static_cast<std::int64_t>(i)) << i;
  }
  const std::size_t kept = KeepLastWindow(out.data(), got, kBlackBoxWindowNs);
  ASSERT_EQ(kept, 5000u);  // 10 s / 2 ms
  EXPECT_EQ(out[kept - 1].cycle, n - 1);
  EXPECT_EQ(out[0].t_ns, out[kept - 1].t_ns - kBlackBoxWindowNs + kPeriod);
  EXPECT_EQ(out[0].q[0], static_cast<float>(n - 5000));
}

std::string TempPath(const char* name) { return ::testing::TempDir() + "/" + name; }

std::string ReadBytes(const std::string& path) {
  std::string bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return bytes;
  char buf[65536];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) bytes.append(buf, n);
  std::fclose(f);
  return bytes;
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  EXPECT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
  std::fclose(f);
}

// What `aclm blackbox` prints for `c` (through a file named `name` in the temp folder).
std::string Summary(const BlackBoxContents& c, const char* name) {
  const std::string out = TempPath(name);
  std::FILE* f = std::fopen(out.c_str(), "w");
  if (f == nullptr) return "cannot write " + out;
  PrintBlackBoxSummary(c, f);
  std::fclose(f);
  return ReadBytes(out);
}

// 12 s of two robots and 10 ms solves, a fault of robot 1 at 11 s.
void FillTwelveSeconds(BlackBox* box) {
  for (std::int64_t k = 0; k < 6000; ++k) {
    WbcRecord r = Cycle(k);
    Wbc(*box, 0).Push(r);
    r.faults = k >= 5500 ? kBbCommandNonFinite : 0u;
    Wbc(*box, 1).Push(r);
  }
  for (std::int64_t k = 0; k < 1200; ++k) {
    MpcRecord m;
    m.t_ns = k * 10'000'000;
    m.solve = k + 1;
    m.residual = 0.01 * static_cast<double>(k);
    Mpc(*box).Push(m);
  }
}

TEST(BlackBox, FaultDumpWaitsHalfASecondAndReadsBack) {
  BlackBoxConfig c;
  c.robots = 2;
  c.period_ns = kPeriod;
  c.mpc_period_ns = 10'000'000;
  c.path = TempPath("aclm_black_box_fault.bin");
  std::remove(c.path.c_str());
  BlackBox box(c);
  FillTwelveSeconds(&box);
  box.Trigger(BlackBoxReason::kFault, 1, 11'000'000'000, "NaN: robot 1 non-finite command");
  box.Trigger(BlackBoxReason::kSignal, -1, 11'100'000'000, "SIGINT");  // the first trigger wins
  std::string error;
  EXPECT_EQ(box.DumpPending(11'200'000'000, false, &error), "");  // 0.2 s after: not yet
  EXPECT_TRUE(box.pending());
  EXPECT_EQ(box.DumpPending(11'500'000'000, false, &error), c.path) << error;
  EXPECT_FALSE(box.pending());
  EXPECT_EQ(box.dumps(), 1);

  BlackBoxContents got;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  EXPECT_EQ(got.header.reason, static_cast<std::int32_t>(BlackBoxReason::kFault));
  EXPECT_EQ(got.header.robot, 1);
  EXPECT_EQ(got.header.trigger_t_ns, 11'000'000'000);
  EXPECT_STREQ(got.header.cause, "NaN: robot 1 non-finite command");
  ASSERT_EQ(got.wbc.size(), 2u);
  ASSERT_EQ(got.wbc[1].size(), 5000u);
  EXPECT_EQ(got.wbc[1].front().cycle, 1000);
  EXPECT_EQ(got.wbc[1].back().cycle, 5999);
  EXPECT_EQ(got.wbc[1][4499].faults, 0u);                   // cycle 5499
  EXPECT_EQ(got.wbc[1][4500].faults, kBbCommandNonFinite);  // cycle 5500: the fault
  ASSERT_EQ(got.mpc.size(), 1000u);
  EXPECT_EQ(got.mpc.front().solve, 201);
  EXPECT_DOUBLE_EQ(got.mpc.back().residual, 11.99);
  EXPECT_EQ(got.torn, 0);

  // The summary names the reason, the robot and the fault kind with its first time.
  const std::string text = Summary(got, "aclm_black_box_summary.txt");
  EXPECT_NE(text.find("reason fault, robot 1 at 11.000 s"), std::string::npos) << text;
  EXPECT_NE(text.find("fault command_nonfinite: 500 cycle(s), first 11.000 s"), std::string::npos) << text;
}

TEST(BlackBox, DumpAllocatesNothingAndATornSlotIsDropped) {
  BlackBoxConfig c;
  c.robots = 2;
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_torn.bin");
  BlackBox box(c);
  FillTwelveSeconds(&box);
  bool ok = false;
  std::int64_t allocations = 0;
  {
    testing::AllocGuard guard;
    ok = box.DumpNow(BlackBoxReason::kRequest, -1, 12'000'000'000, "operator");
    allocations = guard.allocations();
  }
  ASSERT_TRUE(ok) << std::strerror(errno);
  EXPECT_EQ(allocations, 0);
  // Make robot 0's slot of cycle 5999 look half-written (its end number differs).
  std::string bytes = ReadBytes(c.path);
  const std::size_t slot = sizeof(BlackBoxSlot<WbcRecord>);
  const std::size_t at = sizeof(BlackBoxHeader) + (5999 % Wbc(box, 0).capacity()) * slot +
                         offsetof(BlackBoxSlot<WbcRecord>, end);
  bytes[at] = static_cast<char>(bytes[at] ^ 0x1);
  WriteBytes(c.path, bytes);
  BlackBoxContents got;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  EXPECT_EQ(got.torn, 1);
  ASSERT_FALSE(got.wbc[0].empty());
  EXPECT_EQ(got.wbc[0].back().cycle, 5998);  // the newest complete record
  EXPECT_EQ(got.wbc[1].back().cycle, 5999);
}

TEST(BlackBox, AWrongHeaderFieldOrSizeIsNamed) {
  BlackBoxConfig c;
  c.robots = 1;
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_bad.bin");
  BlackBox box(c);
  Wbc(box, 0).Push(Cycle(0));
  ASSERT_TRUE(box.DumpNow(BlackBoxReason::kExit, -1, 0, "exit"));
  const std::string good = ReadBytes(c.path);
  BlackBoxContents got;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  ASSERT_EQ(got.wbc[0].size(), 1u);

  std::string bad = good;
  bad[offsetof(BlackBoxHeader, version)] = 9;
  WriteBytes(c.path, bad);
  EXPECT_FALSE(ReadBlackBox(c.path, &got, &error));
  EXPECT_NE(error.find("header field version is 9"), std::string::npos) << error;

  WriteBytes(c.path, good.substr(0, good.size() - 100));
  EXPECT_FALSE(ReadBlackBox(c.path, &got, &error));
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;

  bad = good;
  bad[0] = 'X';
  WriteBytes(c.path, bad);
  EXPECT_FALSE(ReadBlackBox(c.path, &got, &error));
  EXPECT_NE(error.find("magic"), std::string::npos) << error;

  EXPECT_FALSE(ReadBlackBox(TempPath("aclm_black_box_missing.bin"), &got, &error));
  EXPECT_NE(error.find("cannot be read"), std::string::npos) << error;
}

// Robot 2's part of a team in several processes: its own ring only, under its robot's index
// (the box, the file, the summary and the CSV), no MPC ring; the coordinator's trigger it
// takes over carries the same reason, robot, time and cause.
TEST(BlackBox, ARobotPartRecordsItsOwnRobotUnderItsIndexAndNoMpc) {
  BlackBoxConfig c;
  c.robots = 1;
  c.first_robot = 2;
  c.mpc = false;
  c.part = static_cast<int>(RuntimeRole::kRobot);
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_part.bin");
  BlackBox box(c);
  EXPECT_EQ(box.wbc(0), nullptr);
  EXPECT_EQ(box.wbc(1), nullptr);
  EXPECT_EQ(box.wbc(3), nullptr);
  EXPECT_EQ(box.mpc(), nullptr);
  BlackBoxRing<WbcRecord>* ring = box.wbc(2);
  ASSERT_NE(ring, nullptr);
  for (std::int64_t k = 0; k < 100; ++k) ring->Push(Cycle(k));
  BlackBox coordinator(BlackBoxConfig{});
  EXPECT_EQ(coordinator.pending_trigger().reason, static_cast<std::int32_t>(BlackBoxReason::kNone));
  coordinator.Trigger(BlackBoxReason::kFault, 0, 150'000'000, "HAL fault: robot 0");
  const BlackBoxTrigger t = coordinator.pending_trigger();
  box.Trigger(static_cast<BlackBoxReason>(t.reason), t.robot, t.t_ns, t.cause);
  std::string error;
  ASSERT_EQ(box.DumpPending(0, true, &error), c.path) << error;

  BlackBoxContents got;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  EXPECT_EQ(got.header.version, kBlackBoxVersion);
  EXPECT_EQ(got.header.first_robot, 2);
  EXPECT_EQ(got.header.part, static_cast<std::int32_t>(RuntimeRole::kRobot));
  EXPECT_EQ(got.header.mpc_capacity, 0);
  EXPECT_EQ(got.header.reason, static_cast<std::int32_t>(BlackBoxReason::kFault));
  EXPECT_EQ(got.header.robot, 0);
  EXPECT_EQ(got.header.trigger_t_ns, 150'000'000);
  EXPECT_STREQ(got.header.cause, "HAL fault: robot 0");
  ASSERT_EQ(got.wbc.size(), 1u);
  EXPECT_EQ(got.wbc[0].size(), 100u);
  EXPECT_TRUE(got.mpc.empty());
  const std::string text = Summary(got, "aclm_black_box_part.txt");
  EXPECT_NE(text.find("written by the robot part"), std::string::npos) << text;
  EXPECT_NE(text.find("robot 2: 100 cycles"), std::string::npos) << text;
  EXPECT_EQ(text.find("robot 0:"), std::string::npos) << text;
  EXPECT_NE(text.find("mpc: not recorded by this part"), std::string::npos) << text;
  const std::string prefix = TempPath("aclm_black_box_part");
  ASSERT_TRUE(WriteBlackBoxCsv(got, prefix, &error)) << error;
  const std::string csv = ReadBytes(prefix + ".wbc.csv");
  EXPECT_NE(csv.find("\n2,0.000000,0,"), std::string::npos) << csv.substr(0, 400);
}

// A file of version 1 (no first_robot, no part: a header 8 bytes shorter) still reads, as the
// whole team's, with the same records.
TEST(BlackBox, AVersionOneFileStillReads) {
  BlackBoxConfig c;
  c.robots = 2;
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_v1.bin");
  BlackBox box(c);
  FillTwelveSeconds(&box);
  ASSERT_TRUE(box.DumpNow(BlackBoxReason::kRequest, -1, 12'000'000'000, "operator"));
  std::string bytes = ReadBytes(c.path);
  BlackBoxHeader h;
  std::memcpy(static_cast<void*>(&h), bytes.data(), sizeof(h));
  h.version = 1;
  h.header_bytes = kBlackBoxHeaderBytesV1;
  std::string v1(reinterpret_cast<const char*>(&h), kBlackBoxHeaderBytesV1);
  v1 += bytes.substr(sizeof(BlackBoxHeader));
  WriteBytes(c.path, v1);
  BlackBoxContents got;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  EXPECT_EQ(got.header.version, 1u);
  EXPECT_EQ(got.header.first_robot, 0);
  EXPECT_EQ(got.header.part, 0);
  ASSERT_EQ(got.wbc.size(), 2u);
  EXPECT_EQ(got.wbc[1].back().cycle, 5999);
  EXPECT_EQ(got.mpc.size(), 1000u);
  // A version-1 header with version 2's size is named.
  const std::uint32_t v2_bytes = sizeof(BlackBoxHeader);
  std::memcpy(&v1[offsetof(BlackBoxHeader, header_bytes)], &v2_bytes, sizeof(v2_bytes));
  WriteBytes(c.path, v1);
  EXPECT_FALSE(ReadBlackBox(c.path, &got, &error));
  EXPECT_NE(error.find("header field header_bytes"), std::string::npos) << error;
}

TEST(PartOutputPath, ThePartsNameGoesBeforeTheExtensionOfTheFileName) {
  EXPECT_EQ(PartOutputPath("aclm-blackbox.bin", "robot-1"), "aclm-blackbox.robot-1.bin");
  EXPECT_EQ(PartOutputPath("out/box.bin", "coordinator"), "out/box.coordinator.bin");
  EXPECT_EQ(PartOutputPath("out.d/box", "robot-0"), "out.d/box.robot-0");
  EXPECT_EQ(PartOutputPath(".box", "robot-0"), ".box.robot-0");
  EXPECT_EQ(PartOutputPath("a/b.c.bin", "robot-7"), "a/b.c.robot-7.bin");
}

TEST(BlackBoxDeathTest, FailedDemandWritesTheBlackBox) {
  BlackBoxConfig c;
  c.robots = 1;
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_demand.bin");
  std::remove(c.path.c_str());
  EXPECT_DEATH(
      {
        BlackBox box(c);
        for (int k = 0; k < 100; ++k) Wbc(box, 0).Push(Cycle(k));
        box.InstallDemandRecorder();
        ACLM_DEMAND(box.dumps() < 0, "drill");
      },
      "black box written: .*aclm_black_box_demand.bin");
  BlackBoxContents got;
  std::string error;
  ASSERT_TRUE(ReadBlackBox(c.path, &got, &error)) << error;
  EXPECT_EQ(got.header.reason, static_cast<std::int32_t>(BlackBoxReason::kDemand));
  EXPECT_NE(std::string(got.header.cause).find("drill"), std::string::npos) << got.header.cause;
  ASSERT_EQ(got.wbc[0].size(), 100u);
  EXPECT_EQ(got.wbc[0].back().cycle, 99);
}

}  // namespace
}  // namespace aclm::firmware

// The black-box recorder (firmware/src/runtime/black_box.cc, black_box_file.cc): the ring
// wraps around in order and keeps exactly the last 10 s, Push and the dump allocate nothing,
// a dump reads back with its header, a torn slot is dropped, a wrong header field is named,
// and a failed ACLM_DEMAND writes the box.
#include "aclm/firmware/runtime/black_box.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "aclm/base/check.h"
#include "aclm/firmware/runtime/black_box_file.h"
#include "aclm/testing/alloc_guard.h"

namespace aclm::firmware {
namespace {

constexpr std::int64_t kPeriod = 2'000'000;  // 500 Hz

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

// 12 s of two robots and 10 ms solves, a fault of robot 1 at 11 s.
void FillTwelveSeconds(BlackBox* box) {
  for (std::int64_t k = 0; k < 6000; ++k) {
    WbcRecord r = Cycle(k);
    box->wbc(0)->Push(r);
    r.faults = k >= 5500 ? kBbCommandNonFinite : 0u;
    box->wbc(1)->Push(r);
  }
  for (std::int64_t k = 0; k < 1200; ++k) {
    MpcRecord m;
    m.t_ns = k * 10'000'000;
    m.solve = k + 1;
    m.residual = 0.01 * static_cast<double>(k);
    box->mpc()->Push(m);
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
  const std::string out = TempPath("aclm_black_box_summary.txt");
  std::FILE* f = std::fopen(out.c_str(), "w");
  ASSERT_NE(f, nullptr);
  PrintBlackBoxSummary(got, f);
  std::fclose(f);
  const std::string text = ReadBytes(out);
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
  const std::size_t at = sizeof(BlackBoxHeader) + (5999 % box.wbc(0)->capacity()) * slot +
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
  box.wbc(0)->Push(Cycle(0));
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

TEST(BlackBoxDeathTest, FailedDemandWritesTheBlackBox) {
  BlackBoxConfig c;
  c.robots = 1;
  c.period_ns = kPeriod;
  c.path = TempPath("aclm_black_box_demand.bin");
  std::remove(c.path.c_str());
  EXPECT_DEATH(
      {
        BlackBox box(c);
        for (int k = 0; k < 100; ++k) box.wbc(0)->Push(Cycle(k));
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

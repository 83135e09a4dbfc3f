#include "aclm/base/thread_setup.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mman.h>

#include <cstring>
#include <thread>

#include "aclm/base/memory_lock.h"

namespace aclm::base {
namespace {

TEST(ThreadSetup, NamesAndPinsAndReportsGrant) {
  ThreadGrant grant;
  std::thread t([&] { grant = ApplyToCurrentThread({"aclm-test-0", 0, false, 0}); });
  t.join();
  EXPECT_TRUE(grant.name_ok);
  EXPECT_STREQ(grant.name, "aclm-test-0");
  EXPECT_TRUE(grant.affinity_ok);
  EXPECT_EQ(grant.affinity_mask, 1u);
  EXPECT_EQ(grant.policy, SCHED_OTHER);
  EXPECT_TRUE(grant.all_granted());
  char line[256];
  FormatGrant(grant, line, sizeof(line));
  EXPECT_NE(std::strstr(line, "aclm-test-0"), nullptr);
  EXPECT_NE(std::strstr(line, "cpus {0}"), nullptr);
}

TEST(ThreadSetup, LongNameIsTruncatedToLinuxLimit) {
  ThreadGrant grant;
  std::thread t([&] { grant = ApplyToCurrentThread({"a-very-long-thread-name", -1, false, 0}); });
  t.join();
  EXPECT_EQ(std::strlen(grant.name), 15u);
}

TEST(ThreadSetup, RefusedCpuIsReported) {
  ThreadGrant grant;
  std::thread t([&] { grant = ApplyToCurrentThread({"bad-cpu", 63, false, 0}); });
  t.join();
  if (std::thread::hardware_concurrency() < 64) {
    EXPECT_FALSE(grant.affinity_ok);
    EXPECT_FALSE(grant.all_granted());
    EXPECT_NE(grant.error, 0);
    char line[256];
    FormatGrant(grant, line, sizeof(line));
    EXPECT_NE(std::strstr(line, "REFUSED"), nullptr);
  }
}

TEST(ThreadSetup, FifoGrantIsReadBack) {
  ThreadGrant grant;
  std::thread t([&] { grant = ApplyToCurrentThread({"fifo", -1, true, 10}); });
  t.join();
  EXPECT_TRUE(grant.fifo_requested);
  // Granted or not depends on the machine's privileges; what is reported must match.
  if (grant.fifo_ok) {
    EXPECT_EQ(grant.policy, SCHED_FIFO);
    EXPECT_EQ(grant.priority, 10);
  } else {
    EXPECT_NE(grant.policy, SCHED_FIFO);
    EXPECT_NE(grant.error, 0);
  }
}

TEST(ParseCpuList, ListsAndRanges) {
  int cpus[16];
  ASSERT_EQ(ParseCpuList("0,1", cpus, 16), 2);
  EXPECT_EQ(cpus[0], 0);
  EXPECT_EQ(cpus[1], 1);
  ASSERT_EQ(ParseCpuList("0-3,6", cpus, 16), 5);
  EXPECT_EQ(cpus[3], 3);
  EXPECT_EQ(cpus[4], 6);
}

TEST(ParseCpuList, RejectsBadSyntax) {
  int cpus[4];
  EXPECT_EQ(ParseCpuList("", cpus, 4), -1);
  EXPECT_EQ(ParseCpuList("a", cpus, 4), -1);
  EXPECT_EQ(ParseCpuList("3-1", cpus, 4), -1);
  EXPECT_EQ(ParseCpuList("0,", cpus, 4), -1);
  EXPECT_EQ(ParseCpuList("64", cpus, 4), -1);
  EXPECT_EQ(ParseCpuList("0-7", cpus, 4), -1);  // more than capacity
}

TEST(MemoryLock, LockAndPrefault) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "mlockall would try to fault in AddressSanitizer's shadow memory";
#endif
  PrefaultStack(256 * 1024);
  const RtStatus s = LockAllMemory();
  if (s == RtStatus::kOk) {
    EXPECT_TRUE(MemoryIsLocked());
    munlockall();
  } else {
    EXPECT_EQ(s, RtStatus::kNotPermitted);
  }
}

}  // namespace
}  // namespace aclm::base

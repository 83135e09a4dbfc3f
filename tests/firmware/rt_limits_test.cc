#include "aclm/firmware/core/rt_limits.h"

#include <gtest/gtest.h>

#include <string>

namespace aclm::firmware {
namespace {

bool Contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

// What aclm.service gives its non-root user: LimitRTPRIO=95, LimitMEMLOCK=infinity.
RtLimits ServiceLimits() {
  RtLimits l;
  l.rtprio = 95;
  l.memlock_unlimited = true;
  return l;
}

TEST(RtLimits, ServiceLimitsPassWithoutCapabilities) {
  const auto r = JudgeRtLimits(ServiceLimits(), 80);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].name, "rt limit RTPRIO");
  EXPECT_TRUE(r[0].pass) << r[0].detail;
  EXPECT_TRUE(Contains(r[0].detail, "RLIMIT_RTPRIO 95")) << r[0].detail;
  EXPECT_EQ(r[1].name, "rt limit MEMLOCK");
  EXPECT_TRUE(r[1].pass) << r[1].detail;
  EXPECT_TRUE(Contains(r[1].detail, "unlimited")) << r[1].detail;
}

TEST(RtLimits, DebianDefaultsFailNamingTheUnitSetting) {
  RtLimits l;  // a plain user's defaults on Debian 12: rtprio 0, memlock 8 MiB
  l.rtprio = 0;
  l.memlock = 8u << 20;
  const auto r = JudgeRtLimits(l, 80);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_FALSE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "RLIMIT_RTPRIO 0 < 80")) << r[0].detail;
  EXPECT_TRUE(Contains(r[0].fix, "LimitRTPRIO=95")) << r[0].fix;
  EXPECT_FALSE(r[1].pass);
  EXPECT_TRUE(Contains(r[1].detail, "8388608 bytes")) << r[1].detail;
  EXPECT_TRUE(Contains(r[1].fix, "LimitMEMLOCK=infinity")) << r[1].fix;
}

TEST(RtLimits, PriorityAboveTheLimitFails) {
  RtLimits l = ServiceLimits();
  l.rtprio = 50;
  EXPECT_TRUE(JudgeRtLimits(l, 50)[0].pass);
  EXPECT_FALSE(JudgeRtLimits(l, 51)[0].pass);
}

TEST(RtLimits, CapabilitiesOverrideLowLimits) {
  RtLimits l;
  l.cap_sys_nice = true;
  l.cap_ipc_lock = true;
  const auto r = JudgeRtLimits(l, 80);
  EXPECT_TRUE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "CAP_SYS_NICE")) << r[0].detail;
  EXPECT_TRUE(r[1].pass);
  EXPECT_TRUE(Contains(r[1].detail, "CAP_IPC_LOCK")) << r[1].detail;
}

TEST(RtLimits, ReadsThisProcessLimits) {
  const RtLimits l = ReadRtLimits();
  // Whatever this machine grants, the judgement must agree with the values read.
  const auto r = JudgeRtLimits(l, 1);
  EXPECT_EQ(r[0].pass, l.rtprio >= 1 || l.cap_sys_nice);
  EXPECT_EQ(r[1].pass, l.memlock_unlimited || l.cap_ipc_lock);
  if (!l.memlock_unlimited) {
    EXPECT_GT(l.memlock, 0u);  // Linux always grants some locked memory (64 KiB at least)
  }
}

}  // namespace
}  // namespace aclm::firmware

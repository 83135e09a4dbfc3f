#include "aclm/firmware/core/doctor.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace aclm::firmware {
namespace {

bool Contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

TEST(Doctor, MissingCanInterfaceFailsWithFix) {
  const auto r = CheckCanInterface("aclmnosuch0", 1000000);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_FALSE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "no such network interface")) << r[0].detail;
  EXPECT_TRUE(Contains(r[0].fix, "aclmnosuch0")) << r[0].fix;
}

TEST(Doctor, NonCanInterfaceFails) {
  const auto r = CheckCanInterface("lo", 1000000);  // loopback always exists
  ASSERT_EQ(r.size(), 1u);
  EXPECT_FALSE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "not CAN")) << r[0].detail;
}

TEST(Doctor, UnsafeInterfaceNameIsRefusedBeforeAnyShellUse) {
  const auto r = CheckCanInterface("can0;rm -rf x", 1000000);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_FALSE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "not a valid interface name"));
}

TEST(Doctor, BadLcmProviderFails) {
  const CheckResult r = CheckLcmRoute("bogus://nowhere");
  EXPECT_FALSE(r.pass);
  EXPECT_FALSE(r.fix.empty());
}

TEST(Doctor, MemqLcmRoutePasses) {
  const CheckResult r = CheckLcmRoute("memq://");
  EXPECT_TRUE(r.pass) << r.detail;
}

TEST(Doctor, UnknownScenarioFailsNamingIt) {
  const char* src = std::getenv("ACLM_SOURCE_DIR");
  ASSERT_NE(src, nullptr);
  const CheckResult bad = CheckScenarioConfig({std::string(src) + "/firmware/config"}, "no-such");
  EXPECT_FALSE(bad.pass);
  EXPECT_TRUE(Contains(bad.detail, "no-such")) << bad.detail;
  const CheckResult good =
      CheckScenarioConfig({std::string(src) + "/firmware/config"}, "two-robots-flat-box");
  EXPECT_TRUE(good.pass) << good.detail;
}

TEST(Doctor, MissingCanConfigFails) {
  const auto r = CheckCanMotors("/nonexistent/can.toml", 1);
  ASSERT_FALSE(r.empty());
  EXPECT_FALSE(r[0].pass);
  EXPECT_TRUE(Contains(r[0].detail, "/nonexistent/can.toml")) << r[0].detail;
}

TEST(Doctor, RtChecksReportEitherWay) {
  const auto r = CheckRtPermissions(10);
  ASSERT_EQ(r.size(), 2u);
  for (const CheckResult& c : r) {
    EXPECT_FALSE(c.detail.empty());
    if (!c.pass) {
      EXPECT_FALSE(c.fix.empty());
    }
  }
}

TEST(Doctor, PrintCountsFailures) {
  testing::internal::CaptureStdout();
  const int failures = PrintChecks({{"a", true, "fine", ""}, {"b", false, "bad", "do x"}});
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_EQ(failures, 1);
  EXPECT_TRUE(Contains(out, "PASS a: fine"));
  EXPECT_TRUE(Contains(out, "FAIL b: bad"));
  EXPECT_TRUE(Contains(out, "fix: do x"));
}

}  // namespace
}  // namespace aclm::firmware

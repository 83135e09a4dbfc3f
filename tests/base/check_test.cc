#include "aclm/base/check.h"

#include <gtest/gtest.h>

#include <csetjmp>
#include <cstring>

namespace aclm::base {
namespace {

// The handler must not return; a test handler escapes with longjmp to observe the call.
std::jmp_buf g_jump;
const char* g_expr = nullptr;
const char* g_what = nullptr;

[[noreturn]] void RecordingHandler(const char* expr, const char* what, const char*, int) {
  g_expr = expr;
  g_what = what;
  std::longjmp(g_jump, 1);
}

TEST(Check, DemandPassesWhenTrue) {
  const SafeStopHandler prev = SetSafeStopHandler(&RecordingHandler);
  g_expr = nullptr;
  if (setjmp(g_jump) == 0) {
    ACLM_DEMAND(1 + 1 == 2, "arithmetic");
  }
  EXPECT_EQ(g_expr, nullptr);
  SetSafeStopHandler(prev);
}

TEST(Check, DemandRoutesToSafeStopHandler) {
  const SafeStopHandler prev = SetSafeStopHandler(&RecordingHandler);
  volatile int x = 3;
  if (setjmp(g_jump) == 0) {
    ACLM_DEMAND(x < 2, "x below two");
    ADD_FAILURE() << "handler was not called";
  }
  ASSERT_NE(g_expr, nullptr);
  EXPECT_STREQ(g_expr, "x < 2");
  EXPECT_STREQ(g_what, "x below two");
  SetSafeStopHandler(prev);
}

TEST(CheckDeathTest, DefaultHandlerAbortsWithMessage) {
  EXPECT_DEATH(ACLM_DEMAND(false, "always fails"), "ACLM_DEMAND failed: false \\(always fails\\)");
}

TEST(Check, AssertCompiledOutInRelease) {
  int evaluated = 0;
  ACLM_ASSERT((++evaluated, true));
#ifdef NDEBUG
  EXPECT_EQ(evaluated, 0);
#else
  EXPECT_EQ(evaluated, 1);
#endif
}

}  // namespace
}  // namespace aclm::base

// Every test binary finds the source and build trees through ACLM_SOURCE_DIR and
// ACLM_BINARY_DIR. ctest's per-test ENVIRONMENT cannot carry two variables through
// gtest_discover_tests' PROPERTIES, and a binary run by hand has none, so the values the
// build was configured with are set here at start-up unless the environment already has them.
#include <cstdlib>

namespace {
struct TestEnvironment {
  TestEnvironment() {
#if defined(ACLM_TEST_SOURCE_DIR) && defined(ACLM_TEST_BINARY_DIR)
    setenv("ACLM_SOURCE_DIR", ACLM_TEST_SOURCE_DIR, /*overwrite=*/0);
    setenv("ACLM_BINARY_DIR", ACLM_TEST_BINARY_DIR, /*overwrite=*/0);
#endif
  }
} test_environment;
}  // namespace

#pragma once
// Allocation guard for tests: counts malloc/calloc/realloc/free (and, separately,
// operator new/delete) made by the calling thread while a guard is alive.
//
//   aclm::testing::AllocGuard guard;
//   const auto status = solver.Solve(...);          // the RT entry point under test
//   EXPECT_EQ(guard.allocations(), 0);
//   EXPECT_EQ(status, Status::kOk);                 // and prove it did its full work
//
// Also switches Eigen's runtime check off for the guard's lifetime (every TU is compiled
// with EIGEN_RUNTIME_NO_MALLOC in test builds), so in builds with assertions an Eigen
// allocation stops at the offending line.
//
// Mechanism: in normal builds the test binary defines malloc & co. itself (forwarding to
// glibc's __libc_* functions); under AddressSanitizer it registers ASan's malloc/free hooks
// instead, so ASan keeps its own allocator. Link `aclm_alloc_guard` into the test binary.

#include <cstdint>

namespace aclm::testing {

struct AllocCounts {
  std::int64_t mallocs = 0;   // malloc + calloc + realloc + aligned variants
  std::int64_t frees = 0;     // free (non-null)
  std::int64_t news = 0;      // operator new (all forms)
  std::int64_t deletes = 0;   // operator delete (all forms, non-null)
};

class AllocGuard {
 public:
  explicit AllocGuard(bool eigen_check = true) noexcept;
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;

  // Counts since construction, this thread only.
  AllocCounts counts() const noexcept;
  // Everything that acquires or releases heap memory: mallocs + frees + news + deletes.
  std::int64_t allocations() const noexcept;

 private:
  AllocCounts start_;
  bool eigen_check_;
  bool previous_eigen_allowed_ = true;
};

// Process-wide counters for threads that opted in with CountThisThread() — used for "no RT
// thread allocates after start-up" over a whole run.
void CountThisThread(bool enable) noexcept;
AllocCounts ThreadCounts() noexcept;  // the calling thread's running totals

// True when the counting hooks are live in this binary (a sanity check the tests assert).
bool HooksInstalled() noexcept;

}  // namespace aclm::testing

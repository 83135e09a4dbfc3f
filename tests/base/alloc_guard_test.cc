#include "aclm/testing/alloc_guard.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <atomic>
#include <memory>
#include <thread>
#include <vector>

namespace aclm::testing {
namespace {

// Keeps the optimizer from removing an allocation whose result is unused.
template <typename T>
void Escape(T* p) {
  asm volatile("" : : "g"(p) : "memory");
}

TEST(AllocGuard, HooksAreInstalled) { EXPECT_TRUE(HooksInstalled()); }

TEST(AllocGuard, CatchesMalloc) {
  AllocGuard guard(/*eigen_check=*/false);
  void* p = std::malloc(64);
  Escape(p);
  std::free(p);
  EXPECT_GE(guard.counts().mallocs, 1);
  EXPECT_GE(guard.counts().frees, 1);
  EXPECT_GE(guard.allocations(), 2);
}

TEST(AllocGuard, CatchesNewAndVector) {
  AllocGuard guard(false);
  auto v = std::make_unique<std::vector<double>>(100, 1.0);
  Escape(v.get());
  v.reset();
  EXPECT_GE(guard.allocations(), 4);  // new vector, its buffer, and both frees
}

TEST(AllocGuard, CatchesDynamicEigen) {
  AllocGuard guard(false);  // Eigen's own check would abort here in a debug build
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(8, 8);
  Escape(a.data());
  EXPECT_GE(guard.allocations(), 1);
}

// A call that does real work without the heap passes, and the test proves the work ran.
int FixedSizeWork(Eigen::Matrix<double, 6, 6>* out, int iterations) {
  Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Identity() * 2.0;
  int done = 0;
  for (int i = 0; i < iterations; ++i) {
    out->noalias() = m * (*out);
    ++done;
  }
  return done;
}

TEST(AllocGuard, PassesNonAllocatingCallThatDidItsWork) {
  Eigen::Matrix<double, 6, 6> x = Eigen::Matrix<double, 6, 6>::Identity();
  int done = 0;
  {
    AllocGuard guard;  // Eigen check on: any Eigen heap use would also trip it
    done = FixedSizeWork(&x, 3);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(done, 3);
  EXPECT_DOUBLE_EQ(x(0, 0), 8.0);
}

TEST(AllocGuard, CountsOnlyTheGuardedThread) {
  std::atomic<int> stage{0};
  std::atomic<bool> other_allocated{false};
  // Started before the guard: launching a std::thread allocates on the launching thread.
  std::thread other([&] {
    while (stage.load() == 0) {
    }
    void* p = std::malloc(128);
    Escape(p);
    std::free(p);
    other_allocated.store(true);
  });
  {
    AllocGuard guard(false);
    stage.store(1);
    while (!other_allocated.load()) {
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  other.join();
  EXPECT_TRUE(other_allocated.load());
}

TEST(AllocGuard, NestedGuardsCountIndependently) {
  AllocGuard outer(false);
  void* p = std::malloc(16);
  Escape(p);
  {
    AllocGuard inner(false);
    EXPECT_EQ(inner.allocations(), 0);
  }
  std::free(p);
  EXPECT_GE(outer.allocations(), 2);
}

}  // namespace
}  // namespace aclm::testing

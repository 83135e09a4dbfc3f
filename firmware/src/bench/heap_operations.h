#pragma once
// Heap operations of the calling thread so far (the allocation guard's counters; 0 where the
// binary is built without them). The benches' "allocations" column is a difference of two.

#include <cstdint>

#if defined(ACLM_HAVE_ALLOC_COUNTER)
#include "aclm/testing/alloc_guard.h"
#endif

namespace aclm::firmware {

inline std::int64_t ThreadHeapOperations() {
#if defined(ACLM_HAVE_ALLOC_COUNTER)
  const aclm::testing::AllocCounts c = aclm::testing::ThreadCounts();
  return c.mallocs + c.frees + c.news + c.deletes;
#else
  return 0;
#endif
}

}  // namespace aclm::firmware

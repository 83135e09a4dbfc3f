#include "aclm/testing/alloc_guard.h"

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(EIGEN_RUNTIME_NO_MALLOC)
#include <Eigen/Core>
#endif

#if defined(__SANITIZE_ADDRESS__)
#define ACLM_ALLOC_GUARD_ASAN 1
// From the sanitizer runtime's public interface (GCC does not ship the header).
extern "C" int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void*, std::size_t),
    void (*free_hook)(const volatile void*));
#endif

namespace aclm::testing {
namespace {

// Counting is per thread and lock-free: initial-exec TLS never allocates on access.
struct ThreadCounters {
  std::int64_t mallocs;
  std::int64_t frees;
  std::int64_t news;
  std::int64_t deletes;
  int depth;  // guards alive on this thread + CountThisThread
};
thread_local ThreadCounters t_counters __attribute__((tls_model("initial-exec"))) = {0, 0, 0, 0, 0};
bool g_hooks_live = false;

inline void CountMalloc() noexcept {
  if (t_counters.depth > 0) ++t_counters.mallocs;
}
inline void CountFree(const void* p) noexcept {
  if (p != nullptr && t_counters.depth > 0) ++t_counters.frees;
}

}  // namespace

AllocGuard::AllocGuard(bool eigen_check) noexcept : eigen_check_(eigen_check) {
  ++t_counters.depth;
  start_ = ThreadCounts();
#if defined(EIGEN_RUNTIME_NO_MALLOC)
  if (eigen_check_) {
    previous_eigen_allowed_ = Eigen::internal::is_malloc_allowed();
    Eigen::internal::set_is_malloc_allowed(false);
  }
#endif
}

AllocGuard::~AllocGuard() {
#if defined(EIGEN_RUNTIME_NO_MALLOC)
  if (eigen_check_) Eigen::internal::set_is_malloc_allowed(previous_eigen_allowed_);
#endif
  --t_counters.depth;
}

AllocCounts AllocGuard::counts() const noexcept {
  const AllocCounts now = ThreadCounts();
  return {now.mallocs - start_.mallocs, now.frees - start_.frees, now.news - start_.news,
          now.deletes - start_.deletes};
}

std::int64_t AllocGuard::allocations() const noexcept {
  const AllocCounts c = counts();
  return c.mallocs + c.frees + c.news + c.deletes;
}

void CountThisThread(bool enable) noexcept {
  if (enable) ++t_counters.depth;
  else if (t_counters.depth > 0) --t_counters.depth;
}

AllocCounts ThreadCounts() noexcept {
  return {t_counters.mallocs, t_counters.frees, t_counters.news, t_counters.deletes};
}

bool HooksInstalled() noexcept { return g_hooks_live; }

}  // namespace aclm::testing

// ---------------------------------------------------------------------------------------
// The hooks.
using aclm::testing::g_hooks_live;

#if defined(ACLM_ALLOC_GUARD_ASAN)
namespace {
void AsanMallocHook(const volatile void*, std::size_t) { aclm::testing::CountMalloc(); }
void AsanFreeHook(const volatile void* p) { aclm::testing::CountFree(const_cast<const void*>(p)); }
struct InstallAsanHooks {
  InstallAsanHooks() {
    g_hooks_live = __sanitizer_install_malloc_and_free_hooks(&AsanMallocHook, &AsanFreeHook) != 0;
  }
} install_asan_hooks;
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) noexcept {
  aclm::testing::CountMalloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) noexcept {
  aclm::testing::CountMalloc();
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) noexcept {
  aclm::testing::CountMalloc();
  return __libc_realloc(p, n);
}
void free(void* p) noexcept {
  aclm::testing::CountFree(p);
  __libc_free(p);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  aclm::testing::CountMalloc();
  return __libc_memalign(a, n);
}
void* memalign(std::size_t a, std::size_t n) noexcept {
  aclm::testing::CountMalloc();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  aclm::testing::CountMalloc();
  void* p = __libc_memalign(a, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}  // extern "C"
namespace {
struct MarkHooks {
  MarkHooks() { g_hooks_live = true; }
} mark_hooks;
}  // namespace
#endif

// operator new/delete: counted separately, storage from malloc (so it is also counted as a
// malloc outside ASan; inside ASan the sanitizer replaces these and its hook counts them).
#if !defined(ACLM_ALLOC_GUARD_ASAN)
namespace {
inline void CountNew() noexcept {
  if (aclm::testing::t_counters.depth > 0) ++aclm::testing::t_counters.news;
}
inline void CountDelete(void* p) noexcept {
  if (p != nullptr && aclm::testing::t_counters.depth > 0) ++aclm::testing::t_counters.deletes;
}
void* NewImpl(std::size_t n) {
  CountNew();
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* NewAlignedImpl(std::size_t n, std::size_t a) {
  CountNew();
  void* p = __libc_memalign(a, n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace
void* operator new(std::size_t n) { return NewImpl(n); }
void* operator new[](std::size_t n) { return NewImpl(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  CountNew();
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  CountNew();
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new(std::size_t n, std::align_val_t a) { return NewAlignedImpl(n, static_cast<std::size_t>(a)); }
void* operator new[](std::size_t n, std::align_val_t a) { return NewAlignedImpl(n, static_cast<std::size_t>(a)); }
void operator delete(void* p) noexcept { CountDelete(p); std::free(p); }
void operator delete[](void* p) noexcept { CountDelete(p); std::free(p); }
void operator delete(void* p, std::size_t) noexcept { CountDelete(p); std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { CountDelete(p); std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { CountDelete(p); std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { CountDelete(p); std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { CountDelete(p); std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { CountDelete(p); std::free(p); }
#endif

#pragma once
// Two assertion levels (as Drake's DRAKE_ASSERT / DRAKE_DEMAND):
//   ACLM_ASSERT(cond)        developer assumption; compiled out when NDEBUG is defined.
//   ACLM_DEMAND(cond, what)  always on; a violation calls the safe-stop handler, which on a
//                            robot puts the motors into damping before the process ends.
// Neither allocates or throws, so both may sit on RT paths.

namespace aclm::base {

// Called with the failed expression, a static message, file and line. Must not return;
// if it does, the process aborts. Installed once at start-up (not thread-safe to change).
using SafeStopHandler = void (*)(const char* expr, const char* what, const char* file, int line);

// Installs `handler` and returns the previous one. nullptr restores the default handler,
// which writes one line to stderr with write(2) and calls abort().
SafeStopHandler SetSafeStopHandler(SafeStopHandler handler) noexcept;

[[noreturn]] void DemandFailed(const char* expr, const char* what, const char* file, int line) noexcept;

}  // namespace aclm::base

#define ACLM_DEMAND(cond, what)                                                      \
  do {                                                                               \
    if (!(cond)) [[unlikely]] {                                                      \
      ::aclm::base::DemandFailed(#cond, (what), __FILE__, __LINE__);                 \
    }                                                                                \
  } while (0)

#ifdef NDEBUG
#define ACLM_ASSERT(cond) \
  do {                    \
  } while (0)
#else
#define ACLM_ASSERT(cond) ACLM_DEMAND(cond, "debug assertion")
#endif

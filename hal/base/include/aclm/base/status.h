#pragma once
// Project-wide status convention (STYLE.md "Errors"): every RT entry point returns a
// [[nodiscard]] enum class with stable numeric values (logged and published, so never
// renumbered), 0 meaning success, and a ToString() for messages. Each module defines its own
// enum next to its API; this header holds the pieces they share.

#include <cstdint>

namespace aclm::base {

// Status of the RT primitives in this folder.
enum class [[nodiscard]] RtStatus : std::int32_t {
  kOk = 0,
  kEmpty = 1,          // nothing to read (ring empty, buffer never written)
  kFull = 2,           // ring full: the record was dropped and counted
  kTimeout = 3,        // a wait ran out
  kInterrupted = 4,    // a wait was interrupted by a signal
  kSystemError = 5,    // a system call failed; errno was recorded by the caller
  kNotPermitted = 6,   // the OS refused a privilege (SCHED_FIFO, mlockall)
  kInvalidArgument = 7,
};

constexpr const char* ToString(RtStatus s) noexcept {
  switch (s) {
    case RtStatus::kOk: return "ok";
    case RtStatus::kEmpty: return "empty";
    case RtStatus::kFull: return "full";
    case RtStatus::kTimeout: return "timeout";
    case RtStatus::kInterrupted: return "interrupted";
    case RtStatus::kSystemError: return "system error";
    case RtStatus::kNotPermitted: return "not permitted";
    case RtStatus::kInvalidArgument: return "invalid argument";
  }
  return "unknown";
}

// True for the success value of any project status enum (0 by convention).
template <typename StatusEnum>
constexpr bool IsOk(StatusEnum s) noexcept {
  return static_cast<std::int32_t>(s) == 0;
}

}  // namespace aclm::base

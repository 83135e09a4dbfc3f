#include "aclm/base/memory_lock.h"

#include <sys/mman.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace aclm::base {

RtStatus LockAllMemory() noexcept {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return RtStatus::kOk;
  return (errno == EPERM || errno == ENOMEM) ? RtStatus::kNotPermitted : RtStatus::kSystemError;
}

bool MemoryIsLocked() noexcept {
  // Start-up diagnostics only (stdio).
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return false;
  char line[256];
  long kb = 0;
  while (std::fgets(line, sizeof(line), f) != nullptr) {
    if (std::strncmp(line, "VmLck:", 6) == 0) {
      kb = std::strtol(line + 6, nullptr, 10);
      break;
    }
  }
  std::fclose(f);
  return kb > 0;
}

void PrefaultStack(std::size_t bytes) noexcept {
  // A variable-length touch would need alloca; touch fixed 64 KiB chunks recursively
  // instead, one write per page, so the compiler cannot elide the frames.
  constexpr std::size_t kChunk = 64 * 1024;
  volatile unsigned char chunk[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) chunk[i] = 0;
  if (bytes > kChunk) PrefaultStack(bytes - kChunk);
  chunk[0] = chunk[kChunk - 1];
}

}  // namespace aclm::base

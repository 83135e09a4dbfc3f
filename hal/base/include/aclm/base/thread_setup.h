#pragma once
// Naming, CPU pinning and optional SCHED_FIFO for the calling thread, reporting what the
// OS actually granted (a request can be refused: no root, no such CPU, a container).
// Start-up code: may be called on RT threads before their loop begins.

#include <cstddef>
#include <cstdint>

#include "aclm/base/status.h"

namespace aclm::base {

struct ThreadRequest {
  const char* name = "";  // ≤ 15 characters (Linux limit); longer names are truncated
  int cpu = -1;           // -1: leave affinity alone
  bool fifo = false;      // SCHED_FIFO at `priority`; false: SCHED_OTHER
  int priority = 0;       // 1..99 with fifo
};

struct ThreadGrant {
  char name[16] = {};
  bool name_ok = false;
  bool affinity_requested = false;
  bool affinity_ok = false;
  std::uint64_t affinity_mask = 0;  // CPUs 0..63 the thread may run on, as granted
  bool fifo_requested = false;
  bool fifo_ok = false;
  int policy = 0;    // SCHED_OTHER / SCHED_FIFO / ... as read back
  int priority = 0;  // as read back
  int error = 0;     // errno of the first refused request
  // True when every requested setting was granted.
  bool all_granted() const noexcept {
    return name_ok && (!affinity_requested || affinity_ok) && (!fifo_requested || fifo_ok);
  }
};

ThreadGrant ApplyToCurrentThread(const ThreadRequest& request) noexcept;

// One line, e.g. "wbc-0: policy SCHED_FIFO prio 80, cpus {1}, granted". Writes at most
// `size` bytes including the terminator.
void FormatGrant(const ThreadGrant& grant, char* out, std::size_t size) noexcept;

// Parses a CPU list such as "0,1" or "0-3,6" into `cpus` (at most `capacity` entries, in
// order). Returns the count, or -1 on a syntax error / CPU ≥ 64 / too many entries.
int ParseCpuList(const char* text, int* cpus, int capacity) noexcept;

}  // namespace aclm::base

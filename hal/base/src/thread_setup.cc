#include "aclm/base/thread_setup.h"

#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace aclm::base {

ThreadGrant ApplyToCurrentThread(const ThreadRequest& request) noexcept {
  ThreadGrant g;
  const pthread_t self = pthread_self();

  char name[16] = {};
  std::strncpy(name, request.name != nullptr ? request.name : "", sizeof(name) - 1);
  if (pthread_setname_np(self, name) == 0) g.name_ok = true;
  else if (g.error == 0) g.error = errno;
  pthread_getname_np(self, g.name, sizeof(g.name));

  if (request.cpu >= 0) {
    g.affinity_requested = true;
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(request.cpu, &set);
    const int r = pthread_setaffinity_np(self, sizeof(set), &set);
    if (r != 0 && g.error == 0) g.error = r;
  }
  cpu_set_t now;
  CPU_ZERO(&now);
  if (pthread_getaffinity_np(self, sizeof(now), &now) == 0) {
    for (int c = 0; c < 64; ++c) {
      if (CPU_ISSET(c, &now)) g.affinity_mask |= (std::uint64_t{1} << c);
    }
  }
  if (g.affinity_requested) {
    g.affinity_ok = request.cpu < 64 && g.affinity_mask == (std::uint64_t{1} << request.cpu);
  }

  if (request.fifo) {
    g.fifo_requested = true;
    sched_param p{};
    p.sched_priority = request.priority;
    const int r = pthread_setschedparam(self, SCHED_FIFO, &p);
    if (r != 0 && g.error == 0) g.error = r;
  }
  sched_param p{};
  int policy = 0;
  if (pthread_getschedparam(self, &policy, &p) == 0) {
    g.policy = policy;
    g.priority = p.sched_priority;
  }
  g.fifo_ok = g.fifo_requested && g.policy == SCHED_FIFO && g.priority == request.priority;
  return g;
}

void FormatGrant(const ThreadGrant& g, char* out, std::size_t size) noexcept {
  if (size == 0) return;
  const char* policy = g.policy == SCHED_FIFO ? "SCHED_FIFO"
                       : g.policy == SCHED_RR ? "SCHED_RR"
                                              : "SCHED_OTHER";
  char cpus[200] = {};
  std::size_t used = 0;
  for (int c = 0; c < 64 && used + 4 < sizeof(cpus); ++c) {
    if ((g.affinity_mask >> c) & 1U) {
      const int n = std::snprintf(cpus + used, sizeof(cpus) - used, used ? ",%d" : "%d", c);
      if (n > 0) used += static_cast<std::size_t>(n);
    }
  }
  std::snprintf(out, size, "%-14s policy %s prio %d, cpus {%s}%s%s", g.name, policy, g.priority,
                cpus, g.all_granted() ? ", granted" : ", REFUSED: ",
                g.all_granted() ? "" : std::strerror(g.error != 0 ? g.error : EPERM));
}

int ParseCpuList(const char* text, int* cpus, int capacity) noexcept {
  if (text == nullptr || *text == '\0') return -1;
  int count = 0;
  const char* p = text;
  while (*p != '\0') {
    auto read_int = [&p](int* v) {
      if (*p < '0' || *p > '9') return false;
      long x = 0;
      while (*p >= '0' && *p <= '9') {
        x = x * 10 + (*p - '0');
        if (x > 63) return false;
        ++p;
      }
      *v = static_cast<int>(x);
      return true;
    };
    int lo = 0;
    if (!read_int(&lo)) return -1;
    int hi = lo;
    if (*p == '-') {
      ++p;
      if (!read_int(&hi) || hi < lo) return -1;
    }
    for (int c = lo; c <= hi; ++c) {
      if (count >= capacity) return -1;
      cpus[count++] = c;
    }
    if (*p == ',') {
      ++p;
      if (*p == '\0') return -1;
    } else if (*p != '\0') {
      return -1;
    }
  }
  return count;
}

}  // namespace aclm::base

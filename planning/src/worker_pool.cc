#include "aclm/planning/worker_pool.h"

#include <cstdio>

#include <pthread.h>
#include <sched.h>

namespace aclm::planning {

WorkerPool::WorkerPool(int workers, const char* prefix, const int* cpus)
    : n_(workers < 0 ? 0 : (workers > kMaxWorkers ? kMaxWorkers : workers)) {
  for (int i = 0; i < n_; ++i) {
    std::thread& t = threads_[static_cast<std::size_t>(i)];
    t = std::thread([this, i] { Loop(i); });
    char name[16];
    std::snprintf(name, sizeof(name), "%s%d", prefix, i);
    pthread_setname_np(t.native_handle(), name);
    if (cpus != nullptr && cpus[i] >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpus[i], &set);
      pthread_setaffinity_np(t.native_handle(), sizeof(set), &set);  // best effort
    }
  }
}

WorkerPool::~WorkerPool() {
  stop_.store(true, std::memory_order_release);
  start_.Signal();
  for (int i = 0; i < n_; ++i) {
    if (threads_[static_cast<std::size_t>(i)].joinable()) threads_[static_cast<std::size_t>(i)].join();
  }
}

void WorkerPool::Loop(int slot) {
  std::uint32_t seen = 0;
  for (;;) {
    (void)start_.WaitForChange(seen);
    seen = start_.generation();
    if (stop_.load(std::memory_order_acquire)) return;
    // The ticket is consumed once, so a late or spurious wake never runs a job twice.
    if (pending_[static_cast<std::size_t>(slot)].exchange(0, std::memory_order_acq_rel) != 0) {
      fn_(ctx_, slot);
      done_.Arrive();
    }
  }
}

void WorkerPool::Run(JobFn fn, void* ctx, int jobs) {
  if (jobs > n_) jobs = n_;
  if (jobs <= 0) return;
  fn_ = fn;
  ctx_ = ctx;
  done_.Reset(static_cast<std::uint32_t>(jobs));
  for (int i = 0; i < jobs && i < n_; ++i) pending_[static_cast<std::size_t>(i)].store(1, std::memory_order_release);
  start_.Signal();
  (void)done_.Wait();
}

}  // namespace aclm::planning

#include "aclm/planning/worker_pool.h"

#include <cstdio>

#include "aclm/base/memory_lock.h"


namespace aclm::planning {

WorkerPool::WorkerPool(int workers, const char* prefix, const int* cpus, bool fifo, int priority)
    : n_(workers < 0 ? 0 : (workers > kMaxWorkers ? kMaxWorkers : workers)) {
  ready_.Reset(static_cast<std::uint32_t>(n_));
  for (int i = 0; i < n_; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    std::snprintf(names_[ui].data(), names_[ui].size(), "%s%d", prefix, i);
    requests_[ui].name = names_[ui].data();
    requests_[ui].cpu = cpus != nullptr ? cpus[i] : -1;
    requests_[ui].fifo = fifo;
    requests_[ui].priority = priority;
    threads_[ui] = std::thread([this, i] {
      const auto k = static_cast<std::size_t>(i);
      grants_[k] = base::ApplyToCurrentThread(requests_[k]);
      base::PrefaultStack(256 * 1024);
      ready_.Arrive();
      Loop(i);
    });
  }
  if (n_ > 0) (void)ready_.Wait();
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

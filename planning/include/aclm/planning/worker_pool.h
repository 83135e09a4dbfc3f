#pragma once
// Fixed pool of workers created at start-up (named, optionally pinned), handed work without
// allocation or locks: the coordinator writes the job table, then one WakeEvent generation
// wakes every worker, each runs its own slot and arrives on a CompletionCounter. Idle
// workers sleep in the kernel (futex) — never spin, so a pool larger than the core count is
// fine (DESIGN.md "Clocks, threads and determinism").

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>

#include "aclm/base/thread_setup.h"
#include "aclm/base/wake_event.h"

namespace aclm::planning {

class WorkerPool {
 public:
  static constexpr int kMaxWorkers = 8;
  using JobFn = void (*)(void* ctx, int slot);

  // Start-up: creates `workers` threads named "<prefix><i>" (≤ 15 chars), pinned to
  // cpus[i] when cpus is non-null and cpus[i] ≥ 0, SCHED_FIFO at `priority` when `fifo`;
  // each pre-faults its stack, records what the OS granted, and is ready on return.
  WorkerPool(int workers, const char* prefix, const int* cpus = nullptr, bool fifo = false, int priority = 0);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Runs fn(ctx, slot) for slot = 0..jobs−1 on workers 0..jobs−1 and waits. RT-safe:
  // no allocation, no lock. jobs ≤ size().
  void Run(JobFn fn, void* ctx, int jobs);
  int size() const { return n_; }
  // What the OS granted worker i (name, policy, priority, affinity).
  const base::ThreadGrant& grant(int i) const { return grants_[static_cast<std::size_t>(i)]; }

 private:
  void Loop(int slot);
  int n_;
  std::array<std::thread, kMaxWorkers> threads_;
  base::WakeEvent start_;
  base::CompletionCounter done_;
  std::atomic<bool> stop_{false};
  JobFn fn_ = nullptr;
  void* ctx_ = nullptr;
  std::array<std::atomic<int>, kMaxWorkers> pending_{};  // one ticket per slot and Run
  std::array<base::ThreadGrant, kMaxWorkers> grants_{};
  std::array<base::ThreadRequest, kMaxWorkers> requests_{};
  std::array<std::array<char, 16>, kMaxWorkers> names_{};
  base::CompletionCounter ready_;
};

}  // namespace aclm::planning

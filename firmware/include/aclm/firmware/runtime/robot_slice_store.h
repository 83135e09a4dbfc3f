#pragma once
// Robot i's own plan slices in robot i's process (docs/runtime.md, "The team in several
// processes"): the subproblem thread puts the slice of each answer here, keyed by the ADMM
// stamp (solve, iteration) it answered; the robot's wbc thread takes the one the
// coordinator's plan names (RobotPlanMsg::own_slice). So a robot's plan never crosses from
// the coordinator back to the robot that made it: only which solve and iteration won does.
//
// A fixed ring of the newest kSlots slices, one writer, one reader, no lock: each slot's key
// is a seqlock word — the writer sets it to 0 (busy) before it fills the slot and to the
// slot's key after; the reader copies a slot whose key is the one asked for and keeps the copy
// only if the key is still that afterwards (the black box's slots work alike). The
// coordinator publishes a solve's plan before the next window opens (lockstep) or at once
// (--clock wall), and a solve has a few iterations, so the slice asked for is always among the
// newest kSlots. Reserve, Publish and Take are RT entry points: no allocation, no lock, no throw.

#include <atomic>
#include <cstdint>
#include <memory>

#include "aclm/control/plan.h"

namespace aclm::firmware {

class RobotSliceStore {
 public:
  static constexpr int kSlots = 8;

  RobotSliceStore() : slots_(new Slot[kSlots]) {}
  RobotSliceStore(const RobotSliceStore&) = delete;
  RobotSliceStore& operator=(const RobotSliceStore&) = delete;

  // Writer (the subproblem thread): the next slot, marked busy; fill it, then Publish.
  control::RobotPlan& Reserve() noexcept {
    Slot& s = slots_[next_ % kSlots];
    s.key.store(0, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    return s.slice;
  }
  // Writer: the reserved slot holds the slice of the answer to (solve, iteration).
  void Publish(std::int64_t solve, std::int32_t iteration) noexcept {
    slots_[next_ % kSlots].key.store(Key(solve, iteration), std::memory_order_release);
    ++next_;
  }

  // Reader (robot i's wbc thread): copies the slice of (solve, iteration) into *out. False when
  // it is not among the newest kSlots, or was being overwritten while it was copied.
  bool Take(std::int64_t solve, std::int32_t iteration, control::RobotPlan* out) const noexcept {
    const std::uint64_t key = Key(solve, iteration);
    for (int k = 0; k < kSlots; ++k) {
      const Slot& s = slots_[k];
      if (s.key.load(std::memory_order_acquire) != key) continue;
      *out = s.slice;
      std::atomic_thread_fence(std::memory_order_acquire);
      return s.key.load(std::memory_order_relaxed) == key;
    }
    return false;
  }

 private:
  // (solve, iteration) as one nonzero word: solve ≥ 1, iteration ≥ −1.
  static std::uint64_t Key(std::int64_t solve, std::int32_t iteration) noexcept {
    return (static_cast<std::uint64_t>(solve) << 16) | static_cast<std::uint16_t>(iteration + 2);
  }
  struct Slot {
    std::atomic<std::uint64_t> key{0};
    control::RobotPlan slice;
  };
  std::unique_ptr<Slot[]> slots_;
  std::uint64_t next_ = 0;  // writer-owned
};

}  // namespace aclm::firmware

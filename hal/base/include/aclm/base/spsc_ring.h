#pragma once
// Fixed-capacity single-producer / single-consumer ring of trivially copyable records.
// RT threads push fixed-size records (telemetry, log rows); one non-RT thread pops them.
// A push into a full ring drops the record and counts it: the producer never waits.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "aclm/base/status.h"

namespace aclm::base {

template <typename T, std::size_t kCapacity>
class SpscRing {
  static_assert(kCapacity >= 2 && (kCapacity & (kCapacity - 1)) == 0,
                "capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "records are copied bytewise");

 public:
  SpscRing() = default;
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer thread only.
  RtStatus Push(const T& record) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= kCapacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= kCapacity) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return RtStatus::kFull;
      }
    }
    slots_[head & (kCapacity - 1)] = record;
    head_.store(head + 1, std::memory_order_release);
    return RtStatus::kOk;
  }

  // Consumer thread only.
  RtStatus Pop(T* out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return RtStatus::kEmpty;
    }
    *out = slots_[tail & (kCapacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return RtStatus::kOk;
  }

  // Approximate from any thread; exact from the consumer when the producer is idle.
  std::size_t size() const noexcept {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) -
                                    tail_.load(std::memory_order_acquire));
  }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  static constexpr std::size_t capacity() noexcept { return kCapacity; }

 private:
  alignas(64) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;  // producer's copy of tail_
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;  // consumer's copy of head_
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::array<T, kCapacity> slots_{};
};

}  // namespace aclm::base

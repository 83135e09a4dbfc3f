#pragma once
// Lock-free triple buffer: one writer, one reader, latest value wins. Neither side ever
// waits for the other. Used for the MPC → WBC plan hand-off and for state snapshots.
//
// Three slots; the writer owns one, the reader owns one, and the third ("middle") is
// exchanged atomically together with a "fresh" bit. Write: fill the back slot, then swap it
// with the middle and set fresh. Read: if fresh, swap the front slot with the middle and
// clear fresh. No allocation after construction; T must be copyable or filled in place.

#include <atomic>
#include <cstdint>

namespace aclm::base {

template <typename T>
class TripleBuffer {
 public:
  TripleBuffer() = default;
  explicit TripleBuffer(const T& init) : slots_{init, init, init} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  // Writer side. Fill WriteSlot() in place, then Publish(). Only the writer thread calls these.
  T& WriteSlot() noexcept { return slots_[back_]; }
  void Publish() noexcept {
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                               std::memory_order_acq_rel);
    back_ = prev & kIndexMask;
    ++published_;
  }
  void Write(const T& value) noexcept {
    WriteSlot() = value;
    Publish();
  }

  // Reader side. Returns true and switches to the newest value if one was published since
  // the last call; the current value stays readable through Read() either way.
  bool Update() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(front_),
                                               std::memory_order_acq_rel);
    front_ = prev & kIndexMask;
    return true;
  }
  // The reader's current value (the newest at the last Update()).
  const T& Read() const noexcept { return slots_[front_]; }

  // True once anything was published and taken by the reader.
  std::uint64_t published_count() const noexcept { return published_; }  // writer thread only

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndexMask = 0x3;

  alignas(64) T slots_[3]{};
  alignas(64) std::atomic<std::uint8_t> middle_{1};
  alignas(64) std::uint8_t back_ = 0;  // writer-owned
  std::uint64_t published_ = 0;        // writer-owned
  alignas(64) std::uint8_t front_ = 2;  // reader-owned
};

}  // namespace aclm::base

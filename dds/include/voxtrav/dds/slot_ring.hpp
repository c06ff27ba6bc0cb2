// SlotRing<T>: a wait-free single-producer / single-consumer hand-off of preallocated slots that
// drops the OLDEST published slot when the consumer falls behind, and counts the drop.
//
// Theory of operation
//   There are capacity + 3 slots of T, allocated and initialised once in the constructor (Plan).
//   Every slot is, at any instant, in exactly one of four places:
//     - the producer's write slot (exactly one, filled in place, e.g. by a DDS take),
//     - the consumer's read slot (zero or one),
//     - the `filled` ring (published, not yet consumed; at most `capacity`),
//     - the `free` ring (consumed, returned to the producer).
//   Publish() moves the write slot into `filled`. If `filled` was full, the producer first pops
//   the oldest entry itself (a compare-and-swap on the shared tail, which the consumer also pops
//   with) and reuses it as its next write slot: that is the drop. Otherwise it takes its next
//   write slot from `free`, which by the count above is never empty at that point
//   (capacity + 3 slots = 1 being published + at most 2 held by the consumer + at most capacity in
//   `filled` + the rest in `free`). Acquire() first returns the consumer's previous slot to `free`
//   (so it holds at most one), then pops the oldest `filled` entry with a compare-and-swap.
//   AcquireNewest() holds two slots for a moment (the newest so far and the one just popped,
//   before it returns the older): that is the third spare slot.
//   Indices are 64-bit and monotonically increasing, so there is no ABA.
//
// Contract
//   - Exactly one producer thread calls write_slot()/Publish(); exactly one consumer thread calls
//     Acquire()/AcquireNewest()/Release(). Counters may be read from any thread.
//   - write_slot(), Publish(), Acquire(), AcquireNewest(), Release() never allocate, never lock,
//     never throw, and finish in a bounded number of steps.
//   - A slot returned by Acquire() stays valid and untouched by the producer until the consumer's
//     next Acquire()/AcquireNewest()/Release().
#pragma once

#include <atomic>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace voxtrav::dds {

template <typename T>
class SlotRing {
 public:
  // Plan: allocates capacity + 3 default-constructed slots, then calls init(slot) on each (e.g. to
  // reserve a message's buffers for the worst case). capacity must be >= 1.
  template <typename Init>
  SlotRing(std::size_t capacity, Init&& init)
      : capacity_(capacity < 1 ? 1 : capacity),
        slots_(capacity_ + kSpareSlots),
        filled_(new std::atomic<std::uint32_t>[capacity_]),
        free_(new std::atomic<std::uint32_t>[slots_.size()]) {
    for (T& s : slots_) init(s);
    for (std::size_t i = 0; i < capacity_; ++i) filled_[i].store(0, std::memory_order_relaxed);
    // Slot 0 is the first write slot; slots 1 .. capacity + 2 start in the free ring.
    for (std::size_t i = 0; i < slots_.size(); ++i) free_[i].store(0, std::memory_order_relaxed);
    for (std::size_t i = 1; i < slots_.size(); ++i) {
      free_[i - 1].store(static_cast<std::uint32_t>(i), std::memory_order_relaxed);
    }
    free_head_.store(slots_.size() - 1, std::memory_order_relaxed);
  }
  explicit SlotRing(std::size_t capacity) : SlotRing(capacity, [](T&) {}) {}

  SlotRing(const SlotRing&) = delete;
  SlotRing& operator=(const SlotRing&) = delete;

  std::size_t capacity() const noexcept { return capacity_; }

  // --- producer side ---------------------------------------------------------------------------

  // The slot the producer fills next. Same object until Publish().
  T& write_slot() noexcept { return slots_[write_idx_]; }

  // Publishes write_slot() and moves to a fresh one. Returns false when the oldest unconsumed slot
  // had to be dropped to make room (counted in dropped()).
  bool Publish() noexcept {
    const std::uint32_t published_idx = write_idx_;
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    std::uint64_t tail = tail_.load(std::memory_order_acquire);
    bool dropped = false;
    std::uint32_t next = kNone;
    if (head - tail >= capacity_) {
      const std::uint32_t oldest = filled_[tail % capacity_].load(std::memory_order_relaxed);
      if (tail_.compare_exchange_strong(tail, tail + 1, std::memory_order_acq_rel,
                                        std::memory_order_acquire)) {
        next = oldest;
        dropped = true;
        dropped_.fetch_add(1, std::memory_order_relaxed);
      }
      // Otherwise the consumer popped concurrently, after returning its slot to `free`.
    }
    filled_[head % capacity_].store(published_idx, std::memory_order_relaxed);
    head_.store(head + 1, std::memory_order_release);
    published_.fetch_add(1, std::memory_order_relaxed);
    if (!dropped) next = PopFree();
    assert(next != kNone && "SlotRing invariant broken: no free slot");
    write_idx_ = next;
    return !dropped;
  }

  // --- consumer side ---------------------------------------------------------------------------

  // Releases the previously acquired slot (if any) and returns the oldest published slot, or
  // nullptr when none is pending.
  T* Acquire() noexcept {
    Release();
    const std::uint32_t idx = PopFilled();
    if (idx == kNone) return nullptr;
    read_idx_ = idx;
    return &slots_[idx];
  }

  // Like Acquire(), but skips to the newest published slot; the older ones are returned to the
  // producer and counted in skipped().
  T* AcquireNewest() noexcept {
    Release();
    std::uint32_t newest = kNone;
    for (std::size_t n = 0; n <= capacity_ + 1; ++n) {
      const std::uint32_t idx = PopFilled();
      if (idx == kNone) break;
      if (newest != kNone) {
        PushFree(newest);
        skipped_.fetch_add(1, std::memory_order_relaxed);
      }
      newest = idx;
    }
    if (newest == kNone) return nullptr;
    read_idx_ = newest;
    return &slots_[newest];
  }

  // Returns the acquired slot to the producer. Idempotent.
  void Release() noexcept {
    if (read_idx_ != kNone) {
      PushFree(read_idx_);
      read_idx_ = kNone;
    }
  }

  // Published slots not yet acquired (a snapshot; exact only on the consumer thread).
  std::size_t pending() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(head - tail);
  }

  // --- counters (any thread) -------------------------------------------------------------------
  std::uint64_t published() const noexcept { return published_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t skipped() const noexcept { return skipped_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  // Slots beyond `capacity`: the producer's write slot and up to two held by the consumer.
  static constexpr std::size_t kSpareSlots = 3;

  std::uint32_t PopFilled() noexcept {
    std::uint64_t tail = tail_.load(std::memory_order_acquire);
    // The producer moves tail at most once per Publish(), so a retry loop this long is plenty; the
    // bound keeps the consumer wait-free even against a producer publishing without pause.
    for (std::size_t attempt = 0; attempt < 2 * capacity_ + 4; ++attempt) {
      const std::uint64_t head = head_.load(std::memory_order_acquire);
      if (tail == head) return kNone;
      const std::uint32_t idx = filled_[tail % capacity_].load(std::memory_order_relaxed);
      if (tail_.compare_exchange_weak(tail, tail + 1, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
        return idx;
      }
    }
    return kNone;
  }

  void PushFree(std::uint32_t idx) noexcept {
    const std::uint64_t h = free_head_.load(std::memory_order_relaxed);
    free_[h % slots_.size()].store(idx, std::memory_order_relaxed);
    free_head_.store(h + 1, std::memory_order_release);
  }

  std::uint32_t PopFree() noexcept {
    const std::uint64_t t = free_tail_.load(std::memory_order_relaxed);
    if (t == free_head_.load(std::memory_order_acquire)) return kNone;
    const std::uint32_t idx = free_[t % slots_.size()].load(std::memory_order_relaxed);
    free_tail_.store(t + 1, std::memory_order_release);
    return idx;
  }

  const std::size_t capacity_;
  std::vector<T> slots_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> filled_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> free_;

  alignas(64) std::atomic<std::uint64_t> head_{0};  // written by the producer
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // popped by the consumer, and by a dropping producer
  alignas(64) std::atomic<std::uint64_t> free_head_{0};  // written by the consumer
  alignas(64) std::atomic<std::uint64_t> free_tail_{0};  // written by the producer
  alignas(64) std::uint32_t write_idx_ = 0;              // producer-private
  alignas(64) std::uint32_t read_idx_ = kNone;           // consumer-private
  alignas(64) std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> skipped_{0};
};

}  // namespace voxtrav::dds

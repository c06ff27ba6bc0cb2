// Fixed-capacity buffers and the arena they are carved from: the memory model of Load -> Plan -> Run.
//
// Theory of operation
// -------------------
// A Plan step describes every buffer its Run needs for the configured worst case, as a sequence of
// `Take<T>(count)` calls on an ArenaCarver, and runs that sequence twice: first on a measuring
// carver (which hands out empty buffers and adds up the bytes), then, after one allocation of the
// measured size, on a carving carver over that block, which hands out the same buffers in the same
// order, now backed by memory. Every span starts on a 64-byte boundary (a cache line, and enough
// for any SIMD load the kernels issue).
//
// A FixedBuffer is a span with a size: its capacity is fixed when it is made and it has no member
// that allocates (only the named set-up factory Owning() does). So a Run path that holds only
// FixedBuffers cannot grow memory by construction; going past a capacity is a reported failure
// (Resize / PushBack return false), never a reallocation.
//
// Thread-safety: none; a buffer, carver or arena is used by one thread at a time (or read-only by
// many). Elements must be trivially copyable (the arena is raw memory, moved as bytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>

namespace voxtrav {

// Alignment of every span an ArenaCarver hands out and of an Arena's block.
constexpr std::size_t kArenaAlign = 64;

// A contiguous array of at most capacity() elements, of which the first size() are in use.
// Non-copyable (a copy would alias the memory); moving transfers the memory and leaves the source
// empty. Either borrows arena memory (an ArenaCarver made it; the Arena owns the memory and must
// outlive the buffer) or owns its memory (Owning()).
template <typename T>
class FixedBuffer {
  static_assert(std::is_trivially_copyable<T>::value, "FixedBuffer holds trivially copyable elements");

 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  FixedBuffer() = default;
  // A view of `capacity` elements at `data` (not owned), size 0.
  FixedBuffer(T* data, std::size_t capacity) noexcept : data_(data), capacity_(capacity) {}
  // A buffer owning memory for `capacity` value-initialised elements (allocates: set-up only).
  static FixedBuffer Owning(std::size_t capacity) {
    FixedBuffer b;
    b.owned_.reset(new T[capacity == 0 ? 1 : capacity]());
    b.data_ = b.owned_.get();
    b.capacity_ = capacity;
    return b;
  }

  FixedBuffer(FixedBuffer&& o) noexcept { *this = std::move(o); }
  FixedBuffer& operator=(FixedBuffer&& o) noexcept {
    if (this != &o) {
      owned_ = std::move(o.owned_);
      data_ = o.data_;
      size_ = o.size_;
      capacity_ = o.capacity_;
      o.data_ = nullptr;
      o.size_ = o.capacity_ = 0;
    }
    return *this;
  }
  FixedBuffer(const FixedBuffer&) = delete;
  FixedBuffer& operator=(const FixedBuffer&) = delete;

  T* data() noexcept { return data_; }
  const T* data() const noexcept { return data_; }
  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  bool empty() const noexcept { return size_ == 0; }
  T& operator[](std::size_t i) noexcept { return data_[i]; }
  const T& operator[](std::size_t i) const noexcept { return data_[i]; }
  T* begin() noexcept { return data_; }
  T* end() noexcept { return data_ + size_; }
  const T* begin() const noexcept { return data_; }
  const T* end() const noexcept { return data_ + size_; }

  // Sets the size to n (new elements keep whatever the memory holds). False, unchanged, if n
  // exceeds the capacity.
  [[nodiscard]] bool Resize(std::size_t n) noexcept {
    if (n > capacity_) return false;
    size_ = n;
    return true;
  }
  void Clear() noexcept { size_ = 0; }
  // Appends v; false, unchanged, if full.
  [[nodiscard]] bool PushBack(const T& v) noexcept {
    if (size_ == capacity_) return false;
    data_[size_++] = v;
    return true;
  }
  // Copies [first, first + n) in place of the contents; false, unchanged, if n exceeds the capacity.
  [[nodiscard]] bool Assign(const T* first, std::size_t n) noexcept {
    if (n > capacity_) return false;
    if (n != 0) std::memcpy(static_cast<void*>(data_), first, n * sizeof(T));
    size_ = n;
    return true;
  }

 private:
  std::unique_ptr<T[]> owned_;  // null for arena views
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

// Element-wise equality of the elements in use.
template <typename T>
bool operator==(const FixedBuffer<T>& a, const FixedBuffer<T>& b) noexcept {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!(a[i] == b[i])) return false;
  }
  return true;
}

// One heap block, 64-byte aligned and zeroed, that ArenaCarvers cut into FixedBuffers.
class Arena {
 public:
  // Replaces the block with one of `bytes` bytes (allocates: Plan only). Buffers carved from the
  // old block dangle afterwards.
  void Allocate(std::size_t bytes) {
    block_.reset(static_cast<unsigned char*>(::operator new(bytes == 0 ? 1 : bytes, std::align_val_t{kArenaAlign})));
    std::memset(block_.get(), 0, bytes);
    bytes_ = bytes;
  }
  unsigned char* data() noexcept { return block_.get(); }
  std::size_t bytes() const noexcept { return bytes_; }

 private:
  struct Free {
    void operator()(unsigned char* p) const noexcept { ::operator delete(p, std::align_val_t{kArenaAlign}); }
  };
  std::unique_ptr<unsigned char, Free> block_;
  std::size_t bytes_ = 0;
};

// Hands out consecutive 64-byte aligned spans. A measuring carver (default-constructed) only adds
// up bytes() and hands out empty buffers; a carving carver cuts the spans from an Arena that holds
// at least the measured size. Neither allocates.
class ArenaCarver {
 public:
  ArenaCarver() = default;
  explicit ArenaCarver(Arena* arena) noexcept : arena_(arena) {}

  // The next span of `count` elements, or (measuring, or past the arena's end) an empty buffer.
  template <typename T>
  FixedBuffer<T> Take(std::size_t count) noexcept {
    static_assert(alignof(T) <= kArenaAlign, "over-aligned arena element");
    const std::size_t at = (offset_ + kArenaAlign - 1) / kArenaAlign * kArenaAlign;
    offset_ = at + count * sizeof(T);
    if (arena_ == nullptr || offset_ > arena_->bytes()) return FixedBuffer<T>();
    T* first = reinterpret_cast<T*>(arena_->data() + at);
    for (std::size_t i = 0; i < count; ++i) new (first + i) T();  // begins the elements' lifetimes
    return FixedBuffer<T>(first, count);
  }
  // Bytes taken so far (the arena size a measuring pass asks for).
  std::size_t bytes() const noexcept { return offset_; }
  // True once a carving pass has taken more than its arena holds (a bug in the caller's Plan).
  bool overflowed() const noexcept { return arena_ != nullptr && offset_ > arena_->bytes(); }

 private:
  Arena* arena_ = nullptr;
  std::size_t offset_ = 0;
};

}  // namespace voxtrav

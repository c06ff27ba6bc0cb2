// Sparse tensor coordinates on a (usually bounded) voxel grid, and the index that maps a
// coordinate to its row.
//
// Units and levels: a coordinate is an integer cell index *at its level*. Level 0 is the finest
// grid (0.1 m voxels in the runtime); a cell c at level s+1 covers the 2 x 2 x 2 cells 2c + {0,1}^3
// at level s. So a level-s coordinate is floor(level-0 coordinate / 2^s), not multiplied by the
// tensor stride as MinkowskiEngine prints it.
//
// A sparse tensor is a CoordSet (the N sorted unique coordinates) plus an N x C row-major feature
// matrix held by its user: row i holds the features of coords[i]. Sorting is lexicographic in
// (x, y, z), which for a bounded grid is the order of the linear cell index (x * ny + y) * nz + z.
//
// Bounded grid (the 80 x 80 x 40 window): level-0 coordinates lie in [0,nx) x [0,ny) x [0,nz), at
// level s in [0,ceil(nx/2^s)) x ... . The index is then a dense volume (one int32 per cell, -1 =
// empty) plus a bitmap used to build sorted sets without sorting. Unbounded grid (any extent 0):
// coordinates lie in [-2^20, 2^20) per axis and the index is an open-addressing hash table.
#pragma once

#include <cstdint>
#include "voxtrav/common/arena.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::kernels {

struct Coord {
  std::int32_t x = 0, y = 0, z = 0;
};
inline bool operator==(const Coord& a, const Coord& b) noexcept {
  return a.x == b.x && a.y == b.y && a.z == b.z;
}
inline bool operator!=(const Coord& a, const Coord& b) noexcept { return !(a == b); }
inline bool operator<(const Coord& a, const Coord& b) noexcept {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}

// Coordinates of unbounded grids must lie in [-kUnboundedLimit, kUnboundedLimit) per axis.
constexpr std::int32_t kUnboundedLimit = 1 << 20;
// A bounded level with more cells than this is indexed by the hash table instead of a dense volume
// (16M cells = 64 MB of int32); the 80 x 80 x 40 window has 256k.
constexpr std::int64_t kMaxDenseCells = std::int64_t{1} << 24;
// Deepest level a builder supports (2^7 = 128 level-0 cells per coarse cell).
constexpr int kMaxLevel = 7;

// Extent of the level-0 grid in cells. All three > 0: bounded (each at most kUnboundedLimit);
// otherwise unbounded.
struct GridBounds {
  std::int32_t nx = 0, ny = 0, nz = 0;

  bool bounded() const noexcept { return nx > 0 && ny > 0 && nz > 0; }
  // The extent at `level`: ceil(n / 2^level) per axis (unbounded stays unbounded).
  GridBounds AtLevel(int level) const noexcept;
  // For a bounded grid: inside [0,n) on every axis. For an unbounded grid: inside the limits.
  bool Contains(const Coord& c) const noexcept {
    if (bounded()) {
      return static_cast<std::uint32_t>(c.x) < static_cast<std::uint32_t>(nx) &&
             static_cast<std::uint32_t>(c.y) < static_cast<std::uint32_t>(ny) &&
             static_cast<std::uint32_t>(c.z) < static_cast<std::uint32_t>(nz);
    }
    const auto in = [](std::int32_t v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(v) + kUnboundedLimit) <
             static_cast<std::uint64_t>(2 * kUnboundedLimit);
    };
    return in(c.x) && in(c.y) && in(c.z);
  }
};

// The coordinates of one sparse tensor: sorted ascending, unique, all at `level`. The storage has a
// fixed capacity (an arena span of a planned executor, or owned memory from Owning / Copy); the
// builders below fail with kBudgetExceeded rather than write past it. Move-only.
struct CoordSet {
  int level = 0;
  FixedBuffer<Coord> coords;
  std::int32_t size() const noexcept { return static_cast<std::int32_t>(coords.size()); }

  // An empty set at `level` owning room for `capacity` coordinates (allocates: set-up and tools).
  static CoordSet Owning(int level, std::size_t capacity);
  // An owning copy of the n coordinates at `first`, with room for max(n, capacity) (allocates).
  static CoordSet Copy(int level, const Coord* first, std::size_t n, std::size_t capacity = 0);
};

// Checks the CoordSet invariants (sorted, unique, inside `bounds` at the set's level).
Status ValidateCoordSet(const CoordSet& set, const GridBounds& bounds) noexcept;

// Maps a coordinate at one level to its row. Reused across frames: Reset once, then Build or
// BeginUnique/Add/FinishUnique every frame.
//
// Allocation: Reset allocates every buffer, for the worst case (dense: the level's volume, bitmap
// and cell list; hash: a table for `expected_voxels` and room for 8 candidates per expected voxel,
// i.e. a strided map's). Building and Find never allocate: more fails with kBudgetExceeded.
// Thread-safety: Find is const and may run concurrently; building needs exclusive access.
class CoordIndex {
 public:
  // Dense if `bounds` is bounded and the level has at most kMaxDenseCells cells, else hash (with
  // the bounds still enforced by Find / Add / Build).
  void Reset(const GridBounds& bounds, int level, std::int32_t expected_voxels);

  // Indexes `n` unique coordinates: Find(coords[i]) == i afterwards. Fails (kOutOfRange) if a
  // coordinate is outside the bounds, (kBudgetExceeded) for more than a hash index was Reset for;
  // the index is then empty.
  Status Build(const Coord* coords, std::int32_t n) noexcept;

  // Streaming construction of a sorted unique set: BeginUnique(), Add() any number of candidates
  // (duplicates allowed, candidates outside the bounds are dropped), then FinishUnique() writes the
  // sorted unique set to *out and indexes it. Dense: bitmap marking and an ordered scan, no sort.
  // FinishUnique fails (kBudgetExceeded; *out and the index then empty) if the set exceeds out's
  // capacity or, hash mode, more candidates were added than Reset made room for.
  void BeginUnique() noexcept;
  void Add(const Coord& c) {
    if (!ext_.Contains(c)) return;
    if (dense_) {
      const std::int32_t cell = (c.x * ext_.ny + c.y) * ext_.nz + c.z;
      marks_[static_cast<std::size_t>(cell) >> 6] |= std::uint64_t{1} << (cell & 63);
    } else if (!pending_.PushBack(c)) {
      pending_overflow_ = true;
    }
  }
  Status FinishUnique(FixedBuffer<Coord>* out) noexcept;

  // Row of `c`, or -1 if it is not in the indexed set (or outside the bounds).
  std::int32_t Find(const Coord& c) const noexcept {
    if (!ext_.Contains(c)) return -1;
    if (dense_) return volume_[static_cast<std::size_t>((c.x * ext_.ny + c.y) * ext_.nz + c.z)];
    if (keys_.size() == 0) return -1;
    const std::uint64_t key = PackKey(c);
    std::uint64_t h = (key * 0x9E3779B97F4A7C15ull) >> hash_shift_;
    while (keys_[h] != kEmptyKey) {
      if (keys_[h] == key) return values_[h];
      h = (h + 1) & hash_mask_;
    }
    return -1;
  }

  bool dense() const noexcept { return dense_; }
  // Dense mode only: the volume (row or -1 per cell, linear index (x * ny + y) * nz + z) and its
  // extent, for callers that inline the lookup. Valid until the next Reset.
  const std::int32_t* dense_volume() const noexcept { return volume_.data(); }
  const GridBounds& extent() const noexcept { return ext_; }
  int level() const noexcept { return level_; }
  std::int32_t size() const noexcept { return size_; }

 private:
  static constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};
  // 21 bits per axis after offsetting by kUnboundedLimit; never equals kEmptyKey.
  static std::uint64_t PackKey(const Coord& c) noexcept {
    const auto u = [](std::int32_t v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(v) + kUnboundedLimit);
    };
    return (u(c.x) << 42) | (u(c.y) << 21) | u(c.z);
  }
  void Clear() noexcept;
  void HashInsert(std::uint64_t key, std::int32_t value) noexcept;

  bool dense_ = true;
  int level_ = 0;
  GridBounds ext_;  // extent at level_
  std::int32_t size_ = 0;
  // Dense: volume_[cell] = row or -1; marks_ one bit per cell for BeginUnique; cells_ = the cells
  // currently set (so Clear touches only them).
  FixedBuffer<std::int32_t> volume_;
  FixedBuffer<std::uint64_t> marks_;
  FixedBuffer<std::int32_t> cells_;
  // Hash: keys_ (kEmptyKey = free) and values_, a power of two >= 2 * expected_voxels slots.
  FixedBuffer<std::uint64_t> keys_;
  FixedBuffer<std::int32_t> values_;
  std::uint64_t hash_mask_ = 0;
  int hash_shift_ = 64;
  FixedBuffer<Coord> pending_;  // hash-mode candidates between BeginUnique and FinishUnique
  bool pending_overflow_ = false;
};

}  // namespace voxtrav::kernels

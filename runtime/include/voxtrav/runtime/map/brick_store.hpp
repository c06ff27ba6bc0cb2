// BrickStore: the occupancy map's storage. A fixed pool of bricks (8 x 8 x 8 voxels each), the
// hash from brick key to pool slot, eviction of the bricks farthest from a centre, and the
// read-only queries (Reader, ForEachBrick, ForEachKnownVoxel). What goes into the bricks is the
// scan integrator's business (scan_integrator.hpp); OccupancyMap (occupancy_map.hpp) composes the
// two and splits the memory budget between them.
//
// Units and frames
//  - Voxel (x, y, z) (VoxelKey) covers [x r, (x+1) r) x ... in the odom frame, r the resolution in
//    metres. Its brick is (x >> 3, y >> 3, z >> 3) (floor division by 8); the brick's centre, used
//    for eviction, is ((b + 0.5) 8 r) per axis, metres, odom.
//  - Voxels hold fixed-point log-odds (int16 units of 1 / kLogOddsScale) or kUnknownLogOdds.
//
// Theory of operation: bricks, hash, eviction
//  - Storage is a pool of bricks (BrickData: 512 int16 log-odds and a 64-byte occupied-column
//    mask). Only observed bricks take a pool slot, so there is no fixed z extent: tall and
//    multi-floor scenes cost only what is seen. Free slots are a stack; after Plan or Clear they
//    are handed out in slot order 0, 1, 2, ...
//  - Brick coordinates (voxel >> 3, 21 bits per axis) are packed into 63 bits (PackBrick) and
//    found through an open-addressing hash table (power-of-two capacity >= 2x the pool,
//    multiplicative hash, linear probing, backward-shift deletion so there are no tombstones and
//    probe lengths stay short). Reader caches the last brick it found (runs of queries, window
//    extraction and exports touch the same brick many times in a row).
//  - EvictFarthest frees the `wanted` bricks farthest (3D Euclidean distance of the brick centre)
//    from the current centre (set_center), ties broken by the larger brick key first; bricks
//    carrying the protected stamp (the scan being integrated) are never evicted. Every slot carries
//    a stamp (Stamp; 0 after Allocate and Clear) for that purpose.
//
// Memory (Load -> Plan -> Run): SizeFor (no allocation) says how many bricks and hash slots fit
// a byte count; Plan allocates and touches them once and empties the store. Everything else never
// allocates, locks or throws, and runs bounded loops (at most the pool size or hash capacity).
//
// Thread-safety: one owner thread calls every non-const member; const members may run
// concurrently with each other but not with a non-const call. Exception: the data of distinct
// slots (brick(index)) may be written by several threads at once while no other member runs (the
// integrator's apply phase). A Reader is valid while the store is not modified.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/map/voxel_key.hpp"

namespace voxtrav::map {

inline constexpr int kBrickShift = 3;
inline constexpr int kBrickEdge = 1 << kBrickShift;                        // 8 voxels
inline constexpr int kBrickVoxels = kBrickEdge * kBrickEdge * kBrickEdge;  // 512
// Fixed-point log-odds: stored value = round(l * kLogOddsScale).
inline constexpr double kLogOddsScale = 4096.0;
inline constexpr std::int16_t kUnknownLogOdds = INT16_MIN;
// |voxel coordinate| must stay below this (about 419 km at 0.1 m); rays outside are skipped.
inline constexpr std::int32_t kMaxVoxelCoord = 1 << 22;

enum class VoxelState : std::uint8_t { kUnknown = 0, kFree, kOccupied };

// Storage of one brick. Voxel (lx, ly, lz) (0..7 each) is v[lx + 8 ly + 64 lz]; bit lz of
// occupied_columns[lx + 8 ly] is set iff that voxel is occupied.
struct BrickData {
  std::int16_t v[kBrickVoxels];
  std::uint8_t occupied_columns[kBrickEdge * kBrickEdge];
};

class BrickStore {
 private:
  struct EvictCandidate {
    double d2;
    std::uint64_t key;
    std::int32_t index;
  };

 public:
  // Plan's accounting: per pool slot (data, key, stamp, free-list entry, eviction candidate) and
  // per hash slot (key, value).
  static constexpr std::size_t kBytesPerBrick =
      sizeof(BrickData) + 8 + 4 + 4 + sizeof(EvictCandidate);
  static constexpr std::size_t kBytesPerHashSlot = 12;
  static constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};

  struct Sizing {
    std::size_t bricks = 0;
    std::size_t hash_capacity = 0;  // power of two >= 2 * bricks
  };
  // The most bricks (and their hash table) that fit `bytes`. Never allocates.
  static Sizing SizeFor(std::size_t bytes) noexcept;
  // Bytes Plan allocates for `sizing`.
  static std::size_t BytesFor(const Sizing& sizing) noexcept {
    return sizing.bricks * kBytesPerBrick + sizing.hash_capacity * kBytesPerHashSlot;
  }

  BrickStore();
  ~BrickStore();
  BrickStore(const BrickStore&) = delete;
  BrickStore& operator=(const BrickStore&) = delete;

  // Plan: allocates and initialises `sizing` (from SizeFor; bricks >= 1); the store is empty, its
  // centre at the odom origin. `resolution_m` (metres) places brick centres for eviction;
  // `threshold_q` (fixed point) is the occupancy threshold of State. kUnavailable when out of
  // memory (the store is then unplanned). May be called again. Allocates.
  Status Plan(const Sizing& sizing, double resolution_m, std::int16_t threshold_q);
  // Frees everything; planned() is false afterwards (every query answers unknown).
  void Release() noexcept;
  bool planned() const noexcept { return hash_capacity_ != 0; }

  // Empties the store (every voxel unknown, every slot free), keeping the storage.
  void Clear() noexcept;

  // Brick key of brick coordinates (voxel >> kBrickShift, |b| < 2^20) and back.
  static std::uint64_t PackBrick(std::int32_t bx, std::int32_t by, std::int32_t bz) noexcept {
    constexpr std::int32_t kOff = 1 << 20;
    return (static_cast<std::uint64_t>(bx + kOff) << 42) |
           (static_cast<std::uint64_t>(by + kOff) << 21) | static_cast<std::uint64_t>(bz + kOff);
  }
  static void UnpackBrick(std::uint64_t key, std::int32_t* b) noexcept {
    constexpr std::int32_t kOff = 1 << 20;
    constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;
    b[0] = static_cast<std::int32_t>((key >> 42) & kMask) - kOff;
    b[1] = static_cast<std::int32_t>((key >> 21) & kMask) - kOff;
    b[2] = static_cast<std::int32_t>(key & kMask) - kOff;
  }

  // The pool slot of `key`, or -1. O(1) expected.
  std::int32_t Find(std::uint64_t key) const noexcept;
  // Requests the cache lines of `key`'s home hash slot (before a run of Find calls).
  void PrefetchHome(std::uint64_t key) const noexcept;
  // Takes a free slot for `key` (not present yet): every voxel unknown, stamp 0. -1 if no slot is
  // free (never evicts).
  std::int32_t Allocate(std::uint64_t key) noexcept;
  // Evicts the `wanted` bricks farthest from center() (fewer if fewer are allocated and not
  // stamped `protect_stamp`; 0 protects nothing). Returns the number evicted.
  std::size_t EvictFarthest(std::size_t wanted, std::uint32_t protect_stamp) noexcept;

  BrickData& brick(std::int32_t index) noexcept { return bricks_[static_cast<std::size_t>(index)]; }
  const BrickData& brick(std::int32_t index) const noexcept {
    return bricks_[static_cast<std::size_t>(index)];
  }
  void Stamp(std::int32_t index, std::uint32_t stamp) noexcept {
    stamps_[static_cast<std::size_t>(index)] = stamp;
  }

  // Eviction centre, metres, odom.
  void set_center(const Eigen::Vector3d& center_odom) noexcept { center_ = center_odom; }
  Eigen::Vector3d center() const noexcept { return center_; }

  std::size_t capacity() const noexcept { return pool_size_; }
  std::size_t used() const noexcept { return pool_size_ - free_count_; }
  std::size_t free_count() const noexcept { return free_count_; }
  std::int16_t threshold_q() const noexcept { return threshold_q_; }

  // Cached brick lookups for runs of nearby queries. Valid while the store is not modified.
  class Reader {
   public:
    explicit Reader(const BrickStore& store) noexcept : store_(&store) {}
    // Stored fixed-point value (kUnknownLogOdds if never observed or outside kMaxVoxelCoord).
    std::int16_t RawLogOdds(const VoxelKey& key) noexcept;
    VoxelState State(const VoxelKey& key) noexcept;
    // Brick data of brick coordinate (bx, by, bz) = voxel >> 3, or nullptr if not allocated.
    const BrickData* Brick(std::int32_t bx, std::int32_t by, std::int32_t bz) noexcept;

   private:
    const BrickStore* store_;
    std::uint64_t last_key_ = ~std::uint64_t{0};
    const BrickData* last_ = nullptr;
  };

  // Calls fn(const VoxelKey&, std::int16_t raw) for every known voxel, brick by brick in pool
  // order (not sorted). Never allocates itself.
  template <typename Fn>
  void ForEachKnownVoxel(Fn&& fn) const noexcept;

  // Calls fn(std::int32_t bx, std::int32_t by, std::int32_t bz, const BrickData&) for every
  // allocated brick (brick coordinates = voxel >> kBrickShift), in pool order. Never allocates
  // itself; O(pool size).
  template <typename Fn>
  void ForEachBrick(Fn&& fn) const noexcept;

 private:
  void Erase(std::int32_t index) noexcept;
  std::size_t Home(std::uint64_t key) const noexcept;

  double brick_m_ = 0.8;  // brick edge, metres
  std::int16_t threshold_q_ = 0;
  std::size_t pool_size_ = 0;
  std::size_t free_count_ = 0;
  std::unique_ptr<BrickData[]> bricks_;
  std::unique_ptr<std::uint64_t[]> keys_;      // kEmptyKey for a free slot
  std::unique_ptr<std::uint32_t[]> stamps_;    // Stamp's value, 0 after Allocate / Clear
  std::unique_ptr<std::int32_t[]> free_list_;  // stack of free slots
  std::unique_ptr<EvictCandidate[]> candidates_;
  std::size_t hash_capacity_ = 0;  // power of two; 0 before Plan
  int hash_shift_ = 64;
  std::unique_ptr<std::uint64_t[]> hash_keys_;
  std::unique_ptr<std::int32_t[]> hash_values_;
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
};

template <typename Fn>
void BrickStore::ForEachKnownVoxel(Fn&& fn) const noexcept {
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (keys_[i] == kEmptyKey) continue;
    std::int32_t b[3];
    UnpackBrick(keys_[i], b);
    const BrickData& brick = bricks_[i];
    for (int j = 0; j < kBrickVoxels; ++j) {
      if (brick.v[j] == kUnknownLogOdds) continue;
      const VoxelKey k{b[0] * kBrickEdge + (j & 7), b[1] * kBrickEdge + ((j >> 3) & 7),
                       b[2] * kBrickEdge + (j >> 6)};
      fn(k, brick.v[j]);
    }
  }
}

template <typename Fn>
void BrickStore::ForEachBrick(Fn&& fn) const noexcept {
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (keys_[i] == kEmptyKey) continue;
    std::int32_t b[3];
    UnpackBrick(keys_[i], b);
    fn(b[0], b[1], b[2], bricks_[i]);
  }
}

}  // namespace voxtrav::map

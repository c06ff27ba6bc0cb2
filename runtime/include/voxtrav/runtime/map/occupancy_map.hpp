// OccupancyMap: a fixed-budget, sparse, robot-centric probabilistic occupancy map.
//
// Units and frames
//  - Every position is in the odom frame (the odometry frame the poses are given in), metres,
//    +z up (gravity-aligned). A sensor pose is named T_odom_sensor: it maps sensor-frame points
//    into the odom frame; its translation is the sensor origin in odom.
//  - Voxels are cubes of edge `resolution_m`. Voxel (x, y, z) (VoxelKey, integers) covers
//    [x r, (x+1) r) x [y r, (y+1) r) x [z r, (z+1) r): a point p lies in voxel floor(p / r),
//    exactly as OctoMap's keys (OctoMap key = voxel index + 32768). Voxel centre: (x + 0.5) r.
//  - Occupancy is log-odds l = ln(p / (1 - p)) stored in fixed point: int16 units of
//    1 / kLogOddsScale. A voxel never observed is kUnknownLogOdds, distinct from every value.
//    Occupied: l >= logit(occupancy_threshold); free: known and below it.
//
// Update semantics (probabilistic occupancy mapping, OctoMap-compatible)
//  - A scan is an array of ScanRay: each carries its own sensor origin (deskewed scans: the
//    origin at the point's firing time) and its end point.
//  - Each ray is walked with exact voxel traversal (voxel_traversal.hpp) from the origin's voxel to
//    the end point's voxel. A return within max_range_m: the end voxel gets a HIT, every voxel
//    before it a MISS. A return beyond max_range_m: the ray is cut at max_range_m and every voxel
//    from the origin's up to (excluding) the voxel of the cut point gets a MISS, no hit
//    (OctoMap's insertPointCloud with maxrange does exactly this). A no-return beam (flag set)
//    clears like a cut ray up to no_return_clear_range_m when that is > 0, else is ignored.
//  - Within one Integrate call every voxel is updated at most once; a hit wins over a miss.
//    Then l <- clamp(l + l_hit) or clamp(l + l_miss), with an unknown voxel starting from l = 0.
//  - Optional load shedding (Voxblox "max consecutive ray collisions"): rays are walked from the
//    end point back towards the origin and stop after more than shed_after_voxels consecutive
//    voxels already updated in this scan by the same thread. Off by default; every shortened ray
//    is counted (ScanStats::shed_rays / shed_voxels). With shedding on and num_threads > 1 the
//    result depends on scheduling (see the threaded integration below).
//
// Memory (Load -> Plan -> Run)
//  - Validate(config) checks the configuration (Load). Plan(config) validates, sizes EVERY
//    buffer for the worst case, allocates and touches them once, starts the worker threads, and
//    fails with kBudgetExceeded if the fixed parts alone do not fit memory_budget_bytes. What
//    remains of the budget becomes the brick pool. memory_bytes() never changes after Plan (it
//    exceeds the budget by the scratch of the threads beyond MapConfig::budget_threads, if set).
//  - Integrate, Recenter, the queries and the voxel setters never allocate, lock or throw, and
//    run bounded loops.
//
// Theory of operation: bricks, hash, eviction
//  - Storage is a pool of bricks of 8 x 8 x 8 voxels (BrickData: 512 int16 log-odds and a
//    64-byte occupied-column mask). Only observed bricks take a pool slot, so there is no fixed
//    z extent: tall and multi-floor scenes cost only what is seen.
//  - Brick coordinates (voxel >> 3, 21 bits per axis) are packed into 63 bits and found through an
//    open-addressing hash table (power-of-two capacity >= 2x the pool, multiplicative hash,
//    linear probing, backward-shift deletion so there are no tombstones and probe lengths stay
//    short). Reader caches the last brick it found (runs of queries, window extraction and
//    exports touch the same brick many times in a row). Integrate does not hash per voxel at all:
//    its ray walks write a per-scan dense scratch (below) and each touched brick is hashed once.
//  - Budget: memory_budget_bytes covers everything Plan allocates (scratch, hash, bookkeeping,
//    pool); the default 40 MiB gives about 30,000 bricks (15,000 m^3 of observed space at
//    0.1 m: a disc of 20 m radius around the robot, 12 m tall).
//  - When a scan needs more bricks than are free, the bricks farthest (3D Euclidean distance of
//    the brick centre) from the current centre (the robot position given to Integrate or
//    Recenter) are evicted in one batch (at least 1/32 of the pool, so eviction is rare), ties
//    broken by brick key; bricks touched by the current scan are never evicted. Evictions are
//    counted; a brick that still does not fit is dropped for this scan and counted.
//
// Theory of operation: threaded integration (num_threads, default 2), identical to one thread
//  - Rays of a scan end within max_range_m of their origins, and the origins of one scan lie in a
//    box of at most max_origin_spread_m per axis. So every voxel a scan touches lies in a cube
//    around the scan, and each thread owns a dense scratch bitmap pair over that cube (one "miss"
//    bit and one "hit" bit per voxel, brick-aligned, x fastest, one byte = one 8-voxel brick row).
//  - Work distribution of phases 1 and 4: the items are split into one contiguous part per
//    thread; a thread claims from the front of its own part, then from the back of the others'
//    (claims of at most 2048 rays / 64 bricks, halving as a part empties; runtime/src/map/
//    work_parts.hpp). So each thread walks a contiguous block of rays (neighbouring beams of an
//    organised scan), its bitmap marks stay in its own cache, and phase 4 hands it back the
//    bricks only it marked.
//  - Phase 1 (parallel): threads claim blocks of rays, prepare the rays' walks with the ray-walk
//    kernels' PrepChains (kernels/ray_walk.hpp: the range cut and the SegmentWalker state,
//    several rays per SIMD step), and hand batches of up to 256 chains
//    to their MarkChains (SIMD lanes walk several rays at once, same bits as the scalar walk),
//    which ORs bits into the thread's OWN bitmaps (one bit per voxel, no hashing, no sharing).
//    This is the per-scan dedup: a voxel crossed by many rays is one bit.
//  - Phase 2 (parallel, one z slab of scratch bricks per chunk): the union of the threads'
//    bitmaps is scanned, only inside the box of the voxels the threads marked (tracked per ray
//    from its first and last voxel); each slab lists its touched bricks, in scratch order, into
//    its own slot range, with the set of threads that marked each.
//  - Phase 3 (serial, a few thousand bricks): the touched bricks are looked up in the hash and
//    new ones taken from the pool (evicting if needed), in scratch order (slab by slab). Then the
//    apply order: part t is the bricks only thread t marked, then its share of those several
//    threads marked.
//  - Phase 4 (parallel, claims of touched bricks): each brick's bits are ORed over the threads
//    that marked it (hit wins), applied to its voxels once (8 voxels of a brick row at a time,
//    without branches), and the scratch bits are cleared.
//  Each claim is processed by exactly one thread and writes only its own bitmap (phase 1) or its
//    bricks and their scratch bits (phase 4); phases are separated by release/acquire on the
//    pool's job state; OR is order-independent, phase 2's lists are per slab and read in slab
//    order, and phase 3 (the only step whose order matters: pool slots, eviction) is serial and
//    in scratch order, whichever thread marked what.
//    So the map content is bit-identical for any thread count and any scheduling. Work is
//    claimed dynamically, so a worker the OS has not scheduled costs nothing: the calling thread
//    takes its part. No mutex anywhere: idle workers spin briefly and then park on a futex;
//    Integrate wakes them on entry, so that they wake up while it computes the origin box.
//  - Exception: with load_shedding on, a ray stops on bits set by earlier rays of the same thread,
//    so the result depends on which thread walked which chunk; it is reproducible only with
//    num_threads = 1.
//
// Thread-safety: one owner thread calls every non-const member; const members may run
// concurrently with each other but not with a non-const call. Integrate uses the map's own
// worker threads internally.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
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

// One ray of a scan (odom frame, metres): origin ox, oy, oz at the point's firing time, return
// point ex, ey, ez (for a no-return beam any point != origin along the beam), no_return. Defined
// with the ray-walk kernels, which read it.
using ScanRay = kernels::ScanRay;

struct MapConfig {
  double resolution_m = 0.1;                                // voxel edge, metres (0.01 .. 1)
  std::size_t memory_budget_bytes = std::size_t{40} << 20;  // everything Plan allocates
  double prob_hit = 0.7;                                    // OctoMap defaults
  double prob_miss = 0.4;
  double clamp_min = 0.12;
  double clamp_max = 0.97;
  double occupancy_threshold = 0.5;
  double max_range_m = 10.0;             // free-space range; returns beyond clear up to it, no hit
  double no_return_clear_range_m = 0.0;  // clear along no-return beams up to this; 0 = off
  bool load_shedding = false;            // Voxblox-style early ray termination (see above)
  int shed_after_voxels = 2;             // consecutive already-updated voxels before stopping
  double max_origin_spread_m = 2.0;      // extent of one scan's sensor origins, per axis
  std::size_t max_rays_per_scan = 131072;
  int num_threads = 2;  // 1 .. kMaxThreads, including the calling thread
  // The thread count memory_budget_bytes is split for (0: num_threads): the brick pool is what
  // the budget leaves after this many threads' integration scratch, and the scratch of threads
  // beyond it is allocated on top of the budget. So maps planned with the same budget_threads
  // have the same pool (and, integration being identical on any number of threads, the same
  // content) whatever num_threads runs them: the replay (pipeline/replay_driver.hpp) plans for
  // the configuration's map.threads and integrates with --threads.
  int budget_threads = 0;  // 0 .. kMaxThreads
  static constexpr int kMaxThreads = 16;
};

// Result of one Integrate call.
struct ScanStats {
  std::uint64_t rays = 0;               // rays given
  std::uint64_t rays_skipped = 0;       // non-finite, outside kMaxVoxelCoord, or no-return with
                                        // clearing off (or a zero direction)
  std::uint64_t rays_cut = 0;           // returns beyond max_range_m (cleared up to it)
  std::uint64_t no_return_cleared = 0;  // no-return beams used for clearing
  std::uint64_t voxels_hit = 0;         // voxels updated as hit (once each)
  std::uint64_t voxels_missed = 0;      // voxels updated as miss (once each)
  std::uint64_t bricks_touched = 0;
  std::uint64_t bricks_allocated = 0;  // new bricks taken from the pool
  std::uint64_t bricks_evicted = 0;
  std::uint64_t bricks_dropped = 0;  // touched bricks that found no pool slot (updates lost)
  std::uint64_t shed_rays = 0;       // rays stopped early by load shedding
  std::uint64_t shed_voxels = 0;     // voxels those rays did not update
};

// Counters since Plan; plain values, read by the owner thread.
struct MapCounters {
  std::uint64_t scans = 0;
  std::uint64_t scans_rejected = 0;
  std::uint64_t rays = 0;
  std::uint64_t rays_skipped = 0;
  std::uint64_t bricks_evicted = 0;
  std::uint64_t bricks_dropped = 0;
  std::uint64_t shed_rays = 0;
  std::uint64_t shed_voxels = 0;
};

// Storage of one brick. Voxel (lx, ly, lz) (0..7 each) is v[lx + 8 ly + 64 lz]; bit lz of
// occupied_columns[lx + 8 ly] is set iff that voxel is occupied.
struct BrickData {
  std::int16_t v[kBrickVoxels];
  std::uint8_t occupied_columns[kBrickEdge * kBrickEdge];
};

class OccupancyMap {
 public:
  OccupancyMap();
  ~OccupancyMap();  // stops the worker threads
  OccupancyMap(const OccupancyMap&) = delete;
  OccupancyMap& operator=(const OccupancyMap&) = delete;

  // Load: checks ranges and consistency of every field. Never allocates.
  static Status Validate(const MapConfig& config) noexcept;

  // Plan: validates (kInvalidArgument, as Validate), allocates and initialises everything for
  // the worst case (the map is empty afterwards), starts num_threads - 1 worker threads; on
  // failure planned() is false. kBudgetExceeded if the fixed parts
  // (scratch per thread, hash, bookkeeping) leave room for fewer than kMinBricks bricks;
  // kUnavailable if a thread cannot be started; kUnsupported if `variant` (the ray-walk kernel,
  // kernels/ray_walk.hpp; default: the process-wide dispatch) cannot run here. Every variant gives
  // the same map. May be called again (re-plans from scratch). Allocates.
  static constexpr std::size_t kMinBricks = 64;
  Status Plan(const MapConfig& config, kernels::Variant variant = kernels::ActiveVariant());
  bool planned() const noexcept;
  // The ray-walk code Plan chose (avx2 for avx512vnni, neon for neondot); scalar before Plan.
  kernels::Variant walk_variant() const noexcept;

  // Run: integrates one scan (see the header comment for the semantics). `center_odom` is the
  // robot position (metres, odom) used to choose bricks to evict. Fails without changing the map
  // with kInvalidArgument if not planned, center is not finite or rays is null with count > 0,
  // kBudgetExceeded if count > max_rays_per_scan or the finite origins spread over more than
  // max_origin_spread_m on an axis, kOutOfRange if an origin lies outside kMaxVoxelCoord.
  // `stats` may be null. Never allocates, locks or throws; bounded by count * sqrt(3) *
  // max_range_m / resolution_m voxel steps. Uses the map's worker threads (the caller is one).
  Status Integrate(const ScanRay* rays, std::size_t count, const Eigen::Vector3d& center_odom,
                   ScanStats* stats = nullptr) noexcept;

  // Run: sets the eviction centre (metres, odom) and evicts the farthest bricks until at least
  // `min_free_bricks` (capped at the pool size) are free. Returns the number evicted. Bricks near
  // the centre keep their voxels exactly. Never allocates.
  std::size_t Recenter(const Eigen::Vector3d& center_odom, std::size_t min_free_bricks) noexcept;

  // Empties the map (every voxel unknown), keeping the storage. Never allocates.
  void Clear() noexcept;

  // Sets voxel `key` to max(current, quantized log_odds) (unknown counts as below everything),
  // clamped to the configured range; log_odds is quantized with floor so the occupancy test of
  // the default threshold (0) is preserved exactly. Used by importers (Load-time). Takes a brick
  // from the pool when needed, never evicts: kBudgetExceeded when the pool is full, kOutOfRange
  // outside kMaxVoxelCoord. Never allocates.
  Status MergeMaxLogOdds(const VoxelKey& key, float log_odds) noexcept;

  // Queries. Never allocate; O(1) expected.
  VoxelState State(const VoxelKey& key) const noexcept;
  // Stored fixed-point value (kUnknownLogOdds if never observed).
  std::int16_t RawLogOdds(const VoxelKey& key) const noexcept;
  // Voxel of an odom point (metres): floor(p / resolution).
  VoxelKey KeyOf(const Eigen::Vector3d& p_odom) const noexcept;
  Eigen::Vector3d CenterOf(const VoxelKey& key) const noexcept;  // metres, odom

  // Cached brick lookups for runs of nearby queries. Valid while the map is not modified.
  class Reader {
   public:
    explicit Reader(const OccupancyMap& map) noexcept : map_(&map) {}
    std::int16_t RawLogOdds(const VoxelKey& key) noexcept;
    VoxelState State(const VoxelKey& key) noexcept;
    // Brick data of brick coordinate (bx, by, bz) = voxel >> 3, or nullptr if not allocated.
    const BrickData* Brick(std::int32_t bx, std::int32_t by, std::int32_t bz) noexcept;

   private:
    const OccupancyMap* map_;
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

  // Fixed-point parameters in use (valid after Plan).
  std::int16_t hit_q() const noexcept { return hit_q_; }
  std::int16_t miss_q() const noexcept { return miss_q_; }
  std::int16_t clamp_min_q() const noexcept { return clamp_min_q_; }
  std::int16_t clamp_max_q() const noexcept { return clamp_max_q_; }
  std::int16_t threshold_q() const noexcept { return threshold_q_; }
  // One fixed-point update, as Integrate applies it (unknown starts at 0).
  std::int16_t Updated(std::int16_t v, bool hit) const noexcept {
    const std::int32_t base = v == kUnknownLogOdds ? 0 : v;
    std::int32_t n = base + (hit ? hit_q_ : miss_q_);
    n = n < clamp_min_q_ ? clamp_min_q_ : (n > clamp_max_q_ ? clamp_max_q_ : n);
    return static_cast<std::int16_t>(n);
  }

  const MapConfig& config() const noexcept { return config_; }
  double resolution() const noexcept { return config_.resolution_m; }
  std::size_t brick_capacity() const noexcept { return pool_size_; }
  std::size_t bricks_used() const noexcept { return pool_size_ - free_count_; }
  std::size_t memory_bytes() const noexcept { return memory_bytes_; }  // fixed after Plan
  const MapCounters& counters() const noexcept { return counters_; }
  Eigen::Vector3d center() const noexcept { return center_; }

 private:
  struct Impl;
  friend struct Impl;

  // Hash of brick keys. Returns the pool index or -1.
  std::int32_t FindBrick(std::uint64_t key) const noexcept;
  std::int32_t AllocateBrick(std::uint64_t key) noexcept;  // -1 if the pool is empty
  void EraseBrick(std::int32_t index) noexcept;
  std::size_t EvictFarthest(std::size_t wanted, std::uint32_t protect_stamp) noexcept;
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
  static constexpr std::uint64_t kEmptyKey = ~std::uint64_t{0};

  MapConfig config_;
  double inv_res_ = 10.0;
  std::int16_t hit_q_ = 0, miss_q_ = 0, clamp_min_q_ = 0, clamp_max_q_ = 0, threshold_q_ = 0;

  // Pool.
  std::size_t pool_size_ = 0;
  std::size_t free_count_ = 0;
  std::unique_ptr<BrickData[]> bricks_;
  std::unique_ptr<std::uint64_t[]> brick_keys_;   // kEmptyKey for a free slot
  std::unique_ptr<std::uint32_t[]> brick_stamp_;  // scan id that last touched the brick
  std::unique_ptr<std::int32_t[]> free_list_;     // stack of free slots
  // Hash table.
  std::size_t hash_capacity_ = 0;  // power of two
  int hash_shift_ = 64;
  std::unique_ptr<std::uint64_t[]> hash_keys_;
  std::unique_ptr<std::int32_t[]> hash_values_;

  std::unique_ptr<Impl> impl_;  // scratch, threads, eviction buffers
  std::uint32_t scan_id_ = 0;
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
  std::size_t memory_bytes_ = 0;
  MapCounters counters_;
};

template <typename Fn>
void OccupancyMap::ForEachKnownVoxel(Fn&& fn) const noexcept {
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (brick_keys_[i] == kEmptyKey) continue;
    std::int32_t b[3];
    UnpackBrick(brick_keys_[i], b);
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
void OccupancyMap::ForEachBrick(Fn&& fn) const noexcept {
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (brick_keys_[i] == kEmptyKey) continue;
    std::int32_t b[3];
    UnpackBrick(brick_keys_[i], b);
    fn(b[0], b[1], b[2], bricks_[i]);
  }
}

}  // namespace voxtrav::map

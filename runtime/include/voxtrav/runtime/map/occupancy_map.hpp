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
//    result depends on scheduling (scan_integrator.hpp).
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
// Structure: OccupancyMap composes a BrickStore (brick_store.hpp: the pool of bricks, the hash,
// eviction, the queries) and a ScanIntegrator (scan_integrator.hpp: the threaded integration of a
// scan into the store), whose headers hold the theory of operation of each; OccupancyMap holds the
// configuration, splits the budget between the two and counts.
//  - Budget: memory_budget_bytes covers everything Plan allocates (scratch, hash, bookkeeping,
//    pool); the default 40 MiB gives about 30,000 bricks (15,000 m^3 of observed space at
//    0.1 m: a disc of 20 m radius around the robot, 12 m tall).
//  - When a scan needs more bricks than are free, the bricks farthest (3D Euclidean distance of
//    the brick centre) from the current centre (the robot position given to Integrate or
//    Recenter) are evicted in one batch (at least 1/32 of the pool, so eviction is rare), ties
//    broken by brick key; bricks touched by the current scan are never evicted. Evictions are
//    counted; a brick that still does not fit is dropped for this scan and counted.
//  - Integration on num_threads threads (default 2) gives a bit-identical map for any thread
//    count and scheduling, except with load_shedding on (reproducible only with one thread).
//
// Thread-safety: one owner thread calls every non-const member; const members may run
// concurrently with each other but not with a non-const call. Integrate uses the map's own
// worker threads internally.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/map/brick_store.hpp"
#include "voxtrav/runtime/map/scan_integrator.hpp"
#include "voxtrav/runtime/map/voxel_key.hpp"

namespace voxtrav::map {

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

  // Cached brick lookups for runs of nearby queries (BrickStore::Reader). Valid while the map is
  // not modified.
  class Reader : public BrickStore::Reader {
   public:
    explicit Reader(const OccupancyMap& map) noexcept : BrickStore::Reader(map.store_) {}
  };

  // Calls fn(const VoxelKey&, std::int16_t raw) for every known voxel, brick by brick in pool
  // order (not sorted). Never allocates itself.
  template <typename Fn>
  void ForEachKnownVoxel(Fn&& fn) const noexcept {
    store_.ForEachKnownVoxel(std::forward<Fn>(fn));
  }

  // Calls fn(std::int32_t bx, std::int32_t by, std::int32_t bz, const BrickData&) for every
  // allocated brick (brick coordinates = voxel >> kBrickShift), in pool order. Never allocates
  // itself; O(pool size).
  template <typename Fn>
  void ForEachBrick(Fn&& fn) const noexcept {
    store_.ForEachBrick(std::forward<Fn>(fn));
  }

  // Fixed-point parameters in use (valid after Plan).
  std::int16_t hit_q() const noexcept { return q_.hit; }
  std::int16_t miss_q() const noexcept { return q_.miss; }
  std::int16_t clamp_min_q() const noexcept { return q_.clamp_min; }
  std::int16_t clamp_max_q() const noexcept { return q_.clamp_max; }
  std::int16_t threshold_q() const noexcept { return q_.threshold; }
  // One fixed-point update, as Integrate applies it (unknown starts at 0).
  std::int16_t Updated(std::int16_t v, bool hit) const noexcept {
    const std::int32_t base = v == kUnknownLogOdds ? 0 : v;
    std::int32_t n = base + (hit ? q_.hit : q_.miss);
    n = n < q_.clamp_min ? q_.clamp_min : (n > q_.clamp_max ? q_.clamp_max : n);
    return static_cast<std::int16_t>(n);
  }

  const MapConfig& config() const noexcept { return config_; }
  double resolution() const noexcept { return config_.resolution_m; }
  std::size_t brick_capacity() const noexcept { return store_.capacity(); }
  std::size_t bricks_used() const noexcept { return store_.used(); }
  std::size_t memory_bytes() const noexcept { return memory_bytes_; }  // fixed after Plan
  const MapCounters& counters() const noexcept { return counters_; }
  Eigen::Vector3d center() const noexcept { return store_.center(); }
  // The storage, read-only (queries, pool and hash state).
  const BrickStore& store() const noexcept { return store_; }

 private:
  MapConfig config_;
  double inv_res_ = 10.0;
  UpdateParams q_;
  BrickStore store_;
  ScanIntegrator integrator_;
  std::size_t memory_bytes_ = 0;
  MapCounters counters_;
};

}  // namespace voxtrav::map

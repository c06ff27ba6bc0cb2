// ScanIntegrator: integrates one scan (an array of ScanRay, odom frame) into a BrickStore
// (brick_store.hpp) on the map's worker threads: ray walking, the per-scan dedup, brick
// resolution (with eviction) and the log-odds update. It owns the integration scratch and the
// worker threads; the update semantics are OccupancyMap's (occupancy_map.hpp, which composes the
// two and is what callers use).
//
// Units and frames: rays and centres in the odom frame, metres; voxel keys as in brick_store.hpp.
//
// Memory (Load -> Plan -> Run): LayoutFor (no allocation) sizes the scratch for a configuration;
// Plan allocates it for config.num_threads threads, touches it once and starts num_threads - 1
// worker threads. Integrate never allocates, locks or throws, and runs bounded loops.
//
// Theory of operation: threaded integration (num_threads, default 2), identical to one thread
//  - Rays of a scan end within max_range_m of their origins, and the origins of one scan lie in a
//    box of at most max_origin_spread_m per axis. So every voxel a scan touches lies in a cube
//    around the scan, and each thread owns a dense scratch bitmap pair over that cube (one "miss"
//    bit and one "hit" bit per voxel, brick-aligned, x fastest, one byte = one 8-voxel brick row).
//    The ray walks write this scratch instead of hashing per voxel; each touched brick is hashed
//    once per scan.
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
//  - Phase 3 (serial, a few thousand bricks): the touched bricks are looked up in the store and
//    new ones taken from its pool (evicting if needed), in scratch order (slab by slab). Then the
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
// Thread-safety: one owner thread calls every non-const member (and owns the store during
// Integrate); const members may run concurrently with each other but not with a non-const call.
// Integrate uses the integrator's own worker threads internally.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/ray_walk.hpp"
#include "voxtrav/runtime/map/brick_store.hpp"

namespace voxtrav::map {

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
  bool load_shedding = false;            // Voxblox-style early ray termination (occupancy_map.hpp)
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

// The fixed-point update (kLogOddsScale units): log-odds added by a hit and a miss, the clamp
// range, the occupancy threshold.
struct UpdateParams {
  std::int16_t hit = 0, miss = 0, clamp_min = 0, clamp_max = 0, threshold = 0;
};

class ScanIntegrator {
 public:
  // The scratch cube of one configuration (see "threaded integration").
  struct Layout {
    std::int32_t nx = 0, ny = 0, nz = 0;  // voxels per axis; nx a multiple of 64, ny, nz of 8
    std::int32_t range_vox = 0;           // ceil(max_range_m / resolution_m)
    std::size_t words = 0;                // 64-bit words per bitmap
    std::size_t scratch_bricks = 0;       // bricks of the cube
    std::size_t per_thread_bytes = 0;     // scratch of each integration thread
    std::size_t shared_bytes = 0;         // scratch shared by the threads
  };
  // Plan, sizing only: the scratch of a validated `config` (OccupancyMap::Validate).
  // kInvalidArgument if its cube would exceed 4096 voxels per axis. Never allocates.
  static Status LayoutFor(const MapConfig& config, Layout* layout) noexcept;

  ScanIntegrator();
  ~ScanIntegrator();  // stops the worker threads
  ScanIntegrator(const ScanIntegrator&) = delete;
  ScanIntegrator& operator=(const ScanIntegrator&) = delete;

  // Plan: allocates `layout` (from LayoutFor(config)) for config.num_threads threads and starts
  // the workers; `update` is the quantized update, `walk` the resolved ray-walk kernel.
  // kUnavailable when out of memory or a thread cannot be started (unplanned then). Allocates.
  Status Plan(const MapConfig& config, const UpdateParams& update,
              const kernels::RayWalkKernel& walk, const Layout& layout);
  // Stops the workers and frees the scratch; planned() is false afterwards.
  void Release() noexcept;
  bool planned() const noexcept { return scratch_ != nullptr; }
  // The ray-walk code Plan was given; scalar before Plan.
  kernels::Variant walk_variant() const noexcept;

  // Run: integrates one scan into `store` (planned). `center_odom` (metres, odom) becomes the
  // store's eviction centre. Fails without changing the store with kInvalidArgument if not
  // planned, center is not finite or rays is null with count > 0, kBudgetExceeded if count >
  // max_rays_per_scan or the finite origins spread over more than max_origin_spread_m on an
  // axis, kOutOfRange if an origin lies outside kMaxVoxelCoord. Adds to *counters (evictions
  // included); `stats` may be null. Never allocates, locks or throws; bounded by count *
  // sqrt(3) * max_range_m / resolution_m voxel steps.
  Status Integrate(const ScanRay* rays, std::size_t count, const Eigen::Vector3d& center_odom,
                   BrickStore* store, ScanStats* stats, MapCounters* counters) noexcept;

 private:
  struct Scratch;

  std::unique_ptr<Scratch> scratch_;  // scratch, threads, the scan being integrated
  std::uint32_t scan_id_ = 0;         // the stamp of the bricks this scan touched (never 0)
};

}  // namespace voxtrav::map

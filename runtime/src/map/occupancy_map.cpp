#include "voxtrav/runtime/map/occupancy_map.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>

#include "voxtrav/runtime/map/voxel_traversal.hpp"
#include "work_parts.hpp"
#include "worker_pool.hpp"

namespace voxtrav::map {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the scratch bitmaps are read as bytes and as 64-bit words: little endian only");

namespace {

constexpr std::uint64_t kHashMultiplier = 0x9E3779B97F4A7C15ull;
// Rays prepared per ray-walk kernel call (each thread's chain buffer).
constexpr std::size_t kChainBatch = 256;
// Claim sizes of the parallel phases (WorkParts: halving from the largest to the smallest as a
// part empties): rays of the walk, touched bricks of the apply.
constexpr std::uint32_t kRayClaimMax = 2048;
constexpr std::uint32_t kRayClaimMin = kChainBatch;
constexpr std::uint32_t kBrickClaimMax = 64;
constexpr std::uint32_t kBrickClaimMin = 8;
// Largest scratch cube edge, voxels.
constexpr std::int32_t kMaxScratchEdge = 4096;

inline bool Finite3(float x, float y, float z) noexcept {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}

inline double Logit(double p) noexcept { return std::log(p / (1.0 - p)); }

inline std::int16_t Quantize(double l) noexcept {
  return static_cast<std::int16_t>(std::lround(l * kLogOddsScale));
}

inline std::int32_t FloorDiv8(std::int32_t v) noexcept { return v >> kBrickShift; }

std::size_t RoundUp(std::size_t v, std::size_t m) noexcept { return (v + m - 1) / m * m; }

// Per-thread counters, one cache line each.
struct alignas(64) ThreadStats {
  std::uint64_t skipped = 0;
  std::uint64_t cut = 0;
  std::uint64_t no_return_cleared = 0;
  std::uint64_t hits = 0;
  std::uint64_t misses = 0;
  std::uint64_t shed_rays = 0;
  std::uint64_t shed_voxels = 0;
  // Box of every voxel this thread marked, scratch voxel coordinates (empty: lo > hi).
  std::int32_t box_lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX};
  std::int32_t box_hi[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
};

static_assert(detail::WorkParts::kMaxParts >= MapConfig::kMaxThreads,
              "one work part per integration thread");

struct EvictCandidate {
  double d2;
  std::uint64_t key;
  std::int32_t index;
};

}  // namespace

// Scratch of the threaded integration (see "threaded integration" in the header).
struct OccupancyMap::Impl {
  // Scratch cube, voxels per axis; nx is a multiple of 64, ny and nz of 8.
  std::int32_t nx = 0, ny = 0, nz = 0;
  std::int32_t nbx = 0, nby = 0, nbz = 0;  // bricks per axis
  std::size_t words = 0;                   // 64-bit words per bitmap (one guard word more is
                                           // allocated: the ray-walk kernel's junk bit)
  std::size_t scratch_bricks = 0;
  std::int32_t range_vox = 0;
  int threads = 1;

  std::unique_ptr<std::uint64_t[]> miss[MapConfig::kMaxThreads];
  std::unique_ptr<std::uint64_t[]> hit[MapConfig::kMaxThreads];
  std::unique_ptr<kernels::WalkChain[]> chains[MapConfig::kMaxThreads];  // kChainBatch each
  kernels::RayWalkKernel walk;
  // Touched bricks found in phase 2, per z slab of bricks: slab bz writes entries
  // [bz * nbx * nby, ...) and its count into slab_count[bz]; slab_mask has, per entry, bit t set
  // if thread t marked a voxel of the brick.
  std::unique_ptr<std::int32_t[]> slab_touched;
  std::unique_ptr<std::uint16_t[]> slab_mask;
  std::unique_ptr<std::uint32_t[]> slab_count;
  // Chunk counter of phase 2 (see WorkerPool::Run).
  alignas(64) std::atomic<std::size_t> next_chunk{0};
  // Work of phases 1 and 4: rays, then touched bricks (see "threaded integration").
  detail::WorkParts parts;
  std::unique_ptr<ThreadStats[]> stats;
  // Touched bricks, scratch order: scratch brick index, the threads that marked it (slab_mask),
  // pool index (-1: dropped). order lists them in apply order (see phase 3).
  std::unique_ptr<std::int32_t[]> touched;
  std::unique_ptr<std::uint16_t[]> mask;
  std::unique_ptr<std::int32_t[]> target;
  std::unique_ptr<std::uint32_t[]> order;
  std::size_t touched_count = 0;
  std::unique_ptr<EvictCandidate[]> candidates;

  detail::WorkerPool pool;

  // The scan being integrated.
  OccupancyMap* map = nullptr;
  const ScanRay* rays = nullptr;
  std::size_t ray_count = 0;
  std::int32_t lo[3] = {0, 0, 0};  // scratch origin, voxels (multiple of 8)
  // Scratch bricks that can hold marks this scan (the union of the threads' boxes), inclusive.
  std::int32_t brick_lo[3] = {0, 0, 0};
  std::int32_t brick_hi[3] = {-1, -1, -1};

  static void WalkJob(void* ctx, int t) noexcept;
  static void FindTouchedJob(void* ctx, int t) noexcept;
  static void ApplyJob(void* ctx, int t) noexcept;

  void WalkRange(std::size_t begin, std::size_t end, int t) noexcept;
  // Hash key of scratch brick `sb` (its index in the scratch cube) in this scan.
  std::uint64_t BrickKey(std::int32_t sb) const noexcept {
    return OccupancyMap::PackBrick(sb % nbx + (lo[0] >> kBrickShift),
                                   (sb / nbx) % nby + (lo[1] >> kBrickShift),
                                   sb / (nbx * nby) + (lo[2] >> kBrickShift));
  }
};

OccupancyMap::OccupancyMap() = default;
OccupancyMap::~OccupancyMap() = default;

bool OccupancyMap::planned() const noexcept { return impl_ != nullptr; }

kernels::Variant OccupancyMap::walk_variant() const noexcept {
  return impl_ ? impl_->walk.variant : kernels::Variant::kScalar;
}

static_assert(SegmentWalker::kNever == kernels::kNeverSteps,
              "the ray-walk kernels take SegmentWalker's never-stepping t as is");

Status OccupancyMap::Validate(const MapConfig& c) noexcept {
  auto bad = [](const char* what, double v) {
    return Status::Error(StatusCode::kInvalidArgument, "map config: {} = {} is out of range", what,
                         v);
  };
  if (!(c.resolution_m >= 0.01 && c.resolution_m <= 1.0))
    return bad("resolution_m", c.resolution_m);
  if (!(c.prob_hit > 0.5 && c.prob_hit < 1.0)) return bad("prob_hit", c.prob_hit);
  if (!(c.prob_miss > 0.0 && c.prob_miss < 0.5)) return bad("prob_miss", c.prob_miss);
  if (!(c.clamp_min > 0.0 && c.clamp_min < 0.5)) return bad("clamp_min", c.clamp_min);
  if (!(c.clamp_max > 0.5 && c.clamp_max < 1.0)) return bad("clamp_max", c.clamp_max);
  if (!(c.occupancy_threshold > c.clamp_min && c.occupancy_threshold < c.clamp_max)) {
    return bad("occupancy_threshold", c.occupancy_threshold);
  }
  // Fixed-point range: |log-odds| * scale must fit int16 with room for one update.
  const double lmax = std::max(std::fabs(Logit(c.clamp_min)), std::fabs(Logit(c.clamp_max)));
  if (lmax * kLogOddsScale > 30000.0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map config: clamp range [{}, {}] too wide for fixed point (|log-odds| "
                         "<= {:.3f})",
                         c.clamp_min, c.clamp_max, 30000.0 / kLogOddsScale);
  }
  const double lupdate = std::max(std::fabs(Logit(c.prob_hit)), std::fabs(Logit(c.prob_miss)));
  if (lupdate * kLogOddsScale > 30000.0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map config: prob_hit {} / prob_miss {} too far from 0.5 for fixed point "
                         "(|log-odds| <= {:.3f})",
                         c.prob_hit, c.prob_miss, 30000.0 / kLogOddsScale);
  }
  if (std::lround(Logit(c.prob_hit) * kLogOddsScale) == 0 ||
      std::lround(Logit(c.prob_miss) * kLogOddsScale) == 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map config: prob_hit / prob_miss too close to 0.5 for fixed point");
  }
  if (!(c.max_range_m > 0.0 && c.max_range_m <= 100.0)) return bad("max_range_m", c.max_range_m);
  if (c.max_range_m / c.resolution_m > 2000.0) {
    return bad("max_range_m / resolution_m", c.max_range_m / c.resolution_m);
  }
  if (!(c.no_return_clear_range_m >= 0.0 && c.no_return_clear_range_m <= c.max_range_m)) {
    return bad("no_return_clear_range_m (0 .. max_range_m)", c.no_return_clear_range_m);
  }
  if (c.shed_after_voxels < 0 || c.shed_after_voxels > 1000) {
    return bad("shed_after_voxels", c.shed_after_voxels);
  }
  if (!(c.max_origin_spread_m >= 0.0 && c.max_origin_spread_m <= 100.0)) {
    return bad("max_origin_spread_m", c.max_origin_spread_m);
  }
  if (c.max_rays_per_scan < 1 || c.max_rays_per_scan > (std::size_t{1} << 26)) {
    return bad("max_rays_per_scan", static_cast<double>(c.max_rays_per_scan));
  }
  if (c.num_threads < 1 || c.num_threads > MapConfig::kMaxThreads) {
    return bad("num_threads", c.num_threads);
  }
  if (c.budget_threads < 0 || c.budget_threads > MapConfig::kMaxThreads) {
    return bad("budget_threads", c.budget_threads);
  }
  return Status::Ok();
}

Status OccupancyMap::Plan(const MapConfig& config, kernels::Variant variant) {
  impl_.reset();
  VOXTRAV_RETURN_IF_ERROR(Validate(config));
  kernels::RayWalkKernel walk;
  VOXTRAV_RETURN_IF_ERROR(kernels::ResolveRayWalk(variant, &walk).WithContext("map plan"));
  config_ = config;
  inv_res_ = 1.0 / config.resolution_m;
  hit_q_ = Quantize(Logit(config.prob_hit));
  miss_q_ = Quantize(Logit(config.prob_miss));
  clamp_min_q_ = Quantize(Logit(config.clamp_min));
  clamp_max_q_ = Quantize(Logit(config.clamp_max));
  threshold_q_ = Quantize(Logit(config.occupancy_threshold));

  auto impl = std::make_unique<Impl>();
  Impl& s = *impl;
  s.threads = config.num_threads;
  s.walk = walk;
  s.range_vox = static_cast<std::int32_t>(std::ceil(config.max_range_m * inv_res_));
  const std::int32_t spread_vox =
      static_cast<std::int32_t>(std::ceil(config.max_origin_spread_m * inv_res_));
  // Origins' floors span <= spread_vox + 1; 2 voxels of margin each side; 8 for alignment.
  const std::size_t span = static_cast<std::size_t>(spread_vox + 1 + 2 * (s.range_vox + 2) + 8);
  if (span > static_cast<std::size_t>(kMaxScratchEdge)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "map plan: (2 max_range_m + max_origin_spread_m) / resolution_m = {} "
                         "voxels exceeds {}",
                         span, kMaxScratchEdge);
  }
  s.nx = static_cast<std::int32_t>(RoundUp(span, 64));
  s.ny = static_cast<std::int32_t>(RoundUp(span, 8));
  s.nz = s.ny;
  s.nbx = s.nx / kBrickEdge;
  s.nby = s.ny / kBrickEdge;
  s.nbz = s.nz / kBrickEdge;
  s.words = static_cast<std::size_t>(s.nx) * static_cast<std::size_t>(s.ny) *
            static_cast<std::size_t>(s.nz) / 64;
  s.scratch_bricks = static_cast<std::size_t>(s.nbx) * s.nby * s.nbz;

  const std::size_t T = static_cast<std::size_t>(s.threads);
  const std::size_t per_thread =
      2 * (s.words + 1) * 8 + kChainBatch * sizeof(kernels::WalkChain) + sizeof(ThreadStats);
  const std::size_t shared = s.scratch_bricks * 20 + static_cast<std::size_t>(s.nbz) * 4;
  const std::size_t fixed_bytes = T * per_thread + shared;
  // The budget is split for budget_threads (MapConfig): the pool does not depend on T then.
  const std::size_t TB =
      config.budget_threads > 0 ? static_cast<std::size_t>(config.budget_threads) : T;
  const std::size_t budget_fixed = TB * per_thread + shared;
  // Per brick: data, key, stamp, free-list entry, eviction candidate, and (at most) 4 hash slots
  // of 12 bytes (capacity is the power of two >= 2x the pool).
  const std::size_t per_brick = sizeof(BrickData) + 8 + 4 + 4 + sizeof(EvictCandidate);
  if (config.memory_budget_bytes <= budget_fixed) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "map plan: budget {} B does not cover the integration scratch ({} B for "
                         "{} threads, max range {} m)",
                         config.memory_budget_bytes, budget_fixed, TB, config.max_range_m);
  }
  std::size_t pool = (config.memory_budget_bytes - budget_fixed) / (per_brick + 24);
  std::size_t cap = 1;
  while (cap < 2 * pool) cap <<= 1;
  // Use what the power-of-two rounding left over, keeping cap >= 2 * pool.
  const std::size_t room = config.memory_budget_bytes - budget_fixed - cap * 12;
  pool = std::min(room / per_brick, cap / 2);
  if (pool < kMinBricks) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "map plan: budget {} B leaves room for {} bricks (need >= {}); the "
                         "integration scratch takes {} B",
                         config.memory_budget_bytes, pool, kMinBricks, budget_fixed);
  }

  try {
    for (std::size_t t = 0; t < T; ++t) {
      s.miss[t].reset(new std::uint64_t[s.words + 1]());
      s.hit[t].reset(new std::uint64_t[s.words + 1]());
      s.chains[t].reset(new kernels::WalkChain[kChainBatch]());
    }
    s.stats.reset(new ThreadStats[T]());
    s.slab_touched.reset(new std::int32_t[s.scratch_bricks]());
    s.slab_mask.reset(new std::uint16_t[s.scratch_bricks]());
    s.slab_count.reset(new std::uint32_t[static_cast<std::size_t>(s.nbz)]());
    s.touched.reset(new std::int32_t[s.scratch_bricks]());
    s.mask.reset(new std::uint16_t[s.scratch_bricks]());
    s.order.reset(new std::uint32_t[s.scratch_bricks]());
    s.target.reset(new std::int32_t[s.scratch_bricks]());
    s.candidates.reset(new EvictCandidate[pool]());
    bricks_.reset(new BrickData[pool]());
    brick_keys_.reset(new std::uint64_t[pool]());
    brick_stamp_.reset(new std::uint32_t[pool]());
    free_list_.reset(new std::int32_t[pool]());
    hash_keys_.reset(new std::uint64_t[cap]());
    hash_values_.reset(new std::int32_t[cap]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "map plan: out of memory for {} bricks", pool);
  }
  pool_size_ = pool;
  hash_capacity_ = cap;
  hash_shift_ = 64;
  for (std::size_t c = cap; c > 1; c >>= 1) --hash_shift_;
  memory_bytes_ = fixed_bytes + pool * per_brick + cap * 12;
  s.map = this;
  VOXTRAV_RETURN_IF_ERROR(s.pool.Start(s.threads).WithContext("map plan"));
  impl_ = std::move(impl);
  scan_id_ = 0;
  counters_ = MapCounters{};
  center_ = Eigen::Vector3d::Zero();
  Clear();
  return Status::Ok();
}

void OccupancyMap::Clear() noexcept {
  if (!impl_) return;
  for (std::size_t i = 0; i < hash_capacity_; ++i) {
    hash_keys_[i] = kEmptyKey;
    hash_values_[i] = -1;
  }
  for (std::size_t i = 0; i < pool_size_; ++i) {
    brick_keys_[i] = kEmptyKey;
    brick_stamp_[i] = 0;
    // Pop order 0, 1, 2, ...: the stack holds the highest index at the bottom.
    free_list_[i] = static_cast<std::int32_t>(pool_size_ - 1 - i);
    std::fill(std::begin(bricks_[i].v), std::end(bricks_[i].v), kUnknownLogOdds);
    std::memset(bricks_[i].occupied_columns, 0, sizeof(bricks_[i].occupied_columns));
  }
  free_count_ = pool_size_;
}

// ---------------------------------------------------------------------------------------------
// Hash and pool.

std::int32_t OccupancyMap::FindBrick(std::uint64_t key) const noexcept {
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = static_cast<std::size_t>((key * kHashMultiplier) >> hash_shift_);
  for (std::size_t probe = 0; probe < hash_capacity_; ++probe) {
    const std::uint64_t k = hash_keys_[i];
    if (k == key) return hash_values_[i];
    if (k == kEmptyKey) return -1;
    i = (i + 1) & mask;
  }
  return -1;
}

std::int32_t OccupancyMap::AllocateBrick(std::uint64_t key) noexcept {
  if (free_count_ == 0) return -1;
  const std::int32_t index = free_list_[--free_count_];
  BrickData& b = bricks_[static_cast<std::size_t>(index)];
  std::fill(std::begin(b.v), std::end(b.v), kUnknownLogOdds);
  std::memset(b.occupied_columns, 0, sizeof(b.occupied_columns));
  brick_keys_[static_cast<std::size_t>(index)] = key;
  brick_stamp_[static_cast<std::size_t>(index)] = 0;
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = static_cast<std::size_t>((key * kHashMultiplier) >> hash_shift_);
  // The table is at most half full, so an empty slot exists.
  while (hash_keys_[i] != kEmptyKey) i = (i + 1) & mask;
  hash_keys_[i] = key;
  hash_values_[i] = index;
  return index;
}

void OccupancyMap::EraseBrick(std::int32_t index) noexcept {
  const std::uint64_t key = brick_keys_[static_cast<std::size_t>(index)];
  const std::size_t mask = hash_capacity_ - 1;
  std::size_t i = static_cast<std::size_t>((key * kHashMultiplier) >> hash_shift_);
  for (std::size_t probe = 0; probe < hash_capacity_ && hash_keys_[i] != key; ++probe) {
    i = (i + 1) & mask;
  }
  // Backward-shift deletion: move later entries of the probe run into the hole unless their home
  // slot lies cyclically in (hole, j].
  std::size_t j = i;
  for (std::size_t probe = 0; probe < hash_capacity_; ++probe) {
    j = (j + 1) & mask;
    const std::uint64_t k = hash_keys_[j];
    if (k == kEmptyKey) break;
    const std::size_t home = static_cast<std::size_t>((k * kHashMultiplier) >> hash_shift_);
    const bool stays = i <= j ? (i < home && home <= j) : (i < home || home <= j);
    if (stays) continue;
    hash_keys_[i] = k;
    hash_values_[i] = hash_values_[j];
    i = j;
  }
  hash_keys_[i] = kEmptyKey;
  hash_values_[i] = -1;
  brick_keys_[static_cast<std::size_t>(index)] = kEmptyKey;
  free_list_[free_count_++] = index;
}

std::size_t OccupancyMap::EvictFarthest(std::size_t wanted, std::uint32_t protect_stamp) noexcept {
  EvictCandidate* cand = impl_->candidates.get();
  std::size_t n = 0;
  const double brick_m = kBrickEdge * config_.resolution_m;
  for (std::size_t i = 0; i < pool_size_; ++i) {
    if (brick_keys_[i] == kEmptyKey) continue;
    if (protect_stamp != 0 && brick_stamp_[i] == protect_stamp) continue;
    std::int32_t b[3];
    UnpackBrick(brick_keys_[i], b);
    const double dx = (b[0] + 0.5) * brick_m - center_.x();
    const double dy = (b[1] + 0.5) * brick_m - center_.y();
    const double dz = (b[2] + 0.5) * brick_m - center_.z();
    cand[n++] =
        EvictCandidate{dx * dx + dy * dy + dz * dz, brick_keys_[i], static_cast<std::int32_t>(i)};
  }
  const std::size_t k = std::min(n, wanted);
  if (k == 0) return 0;
  auto farther = [](const EvictCandidate& a, const EvictCandidate& b) {
    return a.d2 != b.d2 ? a.d2 > b.d2 : a.key > b.key;
  };
  if (k < n) std::nth_element(cand, cand + (k - 1), cand + n, farther);
  for (std::size_t i = 0; i < k; ++i) EraseBrick(cand[i].index);
  counters_.bricks_evicted += k;
  return k;
}

std::size_t OccupancyMap::Recenter(const Eigen::Vector3d& center_odom,
                                   std::size_t min_free_bricks) noexcept {
  if (!impl_ || !center_odom.allFinite()) return 0;
  center_ = center_odom;
  const std::size_t want = std::min(min_free_bricks, pool_size_);
  if (free_count_ >= want) return 0;
  return EvictFarthest(want - free_count_, 0);
}

// ---------------------------------------------------------------------------------------------
// Queries.

VoxelKey OccupancyMap::KeyOf(const Eigen::Vector3d& p) const noexcept {
  return VoxelKey{static_cast<std::int32_t>(std::floor(p.x() * inv_res_)),
                  static_cast<std::int32_t>(std::floor(p.y() * inv_res_)),
                  static_cast<std::int32_t>(std::floor(p.z() * inv_res_))};
}

Eigen::Vector3d OccupancyMap::CenterOf(const VoxelKey& k) const noexcept {
  const double r = config_.resolution_m;
  return Eigen::Vector3d((k.x + 0.5) * r, (k.y + 0.5) * r, (k.z + 0.5) * r);
}

std::int16_t OccupancyMap::RawLogOdds(const VoxelKey& key) const noexcept {
  Reader r(*this);
  return r.RawLogOdds(key);
}

VoxelState OccupancyMap::State(const VoxelKey& key) const noexcept {
  Reader r(*this);
  return r.State(key);
}

const BrickData* OccupancyMap::Reader::Brick(std::int32_t bx, std::int32_t by,
                                             std::int32_t bz) noexcept {
  const std::uint64_t key = PackBrick(bx, by, bz);
  if (key == last_key_) return last_;
  last_key_ = key;
  last_ = nullptr;
  if (!map_->impl_) return nullptr;
  const std::int32_t i = map_->FindBrick(key);
  if (i >= 0) last_ = &map_->bricks_[static_cast<std::size_t>(i)];
  return last_;
}

std::int16_t OccupancyMap::Reader::RawLogOdds(const VoxelKey& k) noexcept {
  if (std::abs(k.x) >= kMaxVoxelCoord || std::abs(k.y) >= kMaxVoxelCoord ||
      std::abs(k.z) >= kMaxVoxelCoord) {
    return kUnknownLogOdds;
  }
  const BrickData* b = Brick(FloorDiv8(k.x), FloorDiv8(k.y), FloorDiv8(k.z));
  if (b == nullptr) return kUnknownLogOdds;
  return b->v[(k.x & 7) + 8 * (k.y & 7) + 64 * (k.z & 7)];
}

VoxelState OccupancyMap::Reader::State(const VoxelKey& k) noexcept {
  const std::int16_t v = RawLogOdds(k);
  if (v == kUnknownLogOdds) return VoxelState::kUnknown;
  return v >= map_->threshold_q_ ? VoxelState::kOccupied : VoxelState::kFree;
}

Status OccupancyMap::MergeMaxLogOdds(const VoxelKey& k, float log_odds) noexcept {
  if (!impl_) return Status::Error(StatusCode::kInvalidArgument, "map: not planned");
  if (std::abs(k.x) >= kMaxVoxelCoord || std::abs(k.y) >= kMaxVoxelCoord ||
      std::abs(k.z) >= kMaxVoxelCoord) {
    return Status::Error(StatusCode::kOutOfRange, "map: voxel ({}, {}, {}) outside the grid", k.x,
                         k.y, k.z);
  }
  if (!std::isfinite(log_odds)) {
    return Status::Error(StatusCode::kInvalidArgument, "map: non-finite log-odds");
  }
  double q = std::floor(static_cast<double>(log_odds) * kLogOddsScale);
  q = std::min<double>(std::max<double>(q, clamp_min_q_), clamp_max_q_);
  const std::uint64_t key = PackBrick(FloorDiv8(k.x), FloorDiv8(k.y), FloorDiv8(k.z));
  std::int32_t index = FindBrick(key);
  if (index < 0) {
    index = AllocateBrick(key);
    if (index < 0) {
      return Status::Error(StatusCode::kBudgetExceeded, "map: brick pool full ({} bricks)",
                           pool_size_);
    }
  }
  BrickData& b = bricks_[static_cast<std::size_t>(index)];
  const int lx = k.x & 7, ly = k.y & 7, lz = k.z & 7;
  std::int16_t& v = b.v[lx + 8 * ly + 64 * lz];
  const auto nq = static_cast<std::int16_t>(q);
  if (v == kUnknownLogOdds || nq > v) v = nq;
  const auto bit = static_cast<std::uint8_t>(1u << lz);
  if (v >= threshold_q_) {
    b.occupied_columns[lx + 8 * ly] =
        static_cast<std::uint8_t>(b.occupied_columns[lx + 8 * ly] | bit);
  } else {
    b.occupied_columns[lx + 8 * ly] =
        static_cast<std::uint8_t>(b.occupied_columns[lx + 8 * ly] & ~bit);
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Integration.

namespace {

inline void SetBit(std::uint8_t* bits, std::int64_t lin) noexcept {
  bits[lin >> 3] = static_cast<std::uint8_t>(bits[lin >> 3] | (1u << (lin & 7)));
}
inline bool TestBit(const std::uint8_t* bits, std::int64_t lin) noexcept {
  return (bits[lin >> 3] >> (lin & 7)) & 1u;
}

struct UpdateParams {
  std::int16_t hit, miss, clamp_min, clamp_max, threshold;
};

// kLaneMasks.lane[b][i] = -1 if bit i of b is set, else 0: a row's bit mask as 8 int16 lanes.
struct LaneMasks {
  std::int16_t lane[256][kBrickEdge];
};
constexpr LaneMasks MakeLaneMasks() {
  LaneMasks m{};
  for (int b = 0; b < 256; ++b) {
    for (int i = 0; i < kBrickEdge; ++i) m.lane[b][i] = ((b >> i) & 1) != 0 ? -1 : 0;
  }
  return m;
}
constexpr LaneMasks kLaneMasks = MakeLaneMasks();

// Applies one scan's marks to one 8-voxel brick row: bit lx of `miss_mask` marks voxel lx as
// updated, bit lx of `hit_mask` (a subset) as a hit. Updates the log-odds (v[lx]) and bit `zbit`
// of the occupied-column bytes (cols[lx]) of every marked voxel; the others are rewritten
// unchanged. Written as element-wise loops over the 8 voxels without branches (a row's marks are
// as good as random, so a per-voxel branch mispredicts), which compilers vectorize (SSE2, NEON)
// when the function is compiled on its own; inlined into the apply loop, GCC 12 unrolls it to
// scalar code first, so it is kept out of line.
[[gnu::noinline]] void ApplyRow(unsigned miss_mask, unsigned hit_mask, std::uint8_t zbit,
                                const UpdateParams& q, std::int16_t* v,
                                std::uint8_t* cols) noexcept {
  const std::int16_t* marked = kLaneMasks.lane[miss_mask & 0xFFu];
  const std::int16_t* hit = kLaneMasks.lane[hit_mask & 0xFFu];
  // Local copies: the compiler cannot prove v and cols apart, and would not vectorize in place.
  std::int16_t old[kBrickEdge], now[kBrickEdge], occupied[kBrickEdge];
  std::uint8_t col[kBrickEdge], col_now[kBrickEdge];
  std::memcpy(old, v, sizeof old);
  std::memcpy(col, cols, sizeof col);
  for (int lx = 0; lx < kBrickEdge; ++lx) {
    const std::int16_t base = old[lx] == kUnknownLogOdds ? 0 : old[lx];
    const auto add = static_cast<std::int16_t>((hit[lx] & q.hit) | (~hit[lx] & q.miss));
    const std::int32_t n = std::min<std::int32_t>(
        std::max<std::int32_t>(static_cast<std::int32_t>(base) + add, q.clamp_min), q.clamp_max);
    const auto n16 = static_cast<std::int16_t>(n);
    now[lx] = static_cast<std::int16_t>((n16 & marked[lx]) | (old[lx] & ~marked[lx]));
    occupied[lx] = n16 >= q.threshold ? -1 : 0;
  }
  for (int lx = 0; lx < kBrickEdge; ++lx) {
    const auto updated = static_cast<std::uint8_t>((col[lx] & ~zbit) | (zbit & occupied[lx]));
    col_now[lx] = static_cast<std::uint8_t>((updated & marked[lx]) | (col[lx] & ~marked[lx]));
  }
  std::memcpy(v, now, sizeof now);
  std::memcpy(cols, col_now, sizeof col_now);
}

// Requests every cache line of a brick for writing.
inline void PrefetchBrick(const BrickData* brick) noexcept {
  const char* bytes = reinterpret_cast<const char*>(brick);
  for (std::size_t off = 0; off < sizeof(BrickData); off += 64) __builtin_prefetch(bytes + off, 1);
  __builtin_prefetch(bytes + sizeof(BrickData) - 1, 1);
}

}  // namespace

void OccupancyMap::Impl::WalkRange(std::size_t begin, std::size_t end, int t) noexcept {
  const MapConfig& c = map->config_;
  std::uint8_t* miss_bits = reinterpret_cast<std::uint8_t*>(miss[t].get());
  std::uint8_t* hit_bits = reinterpret_cast<std::uint8_t*>(hit[t].get());
  ThreadStats& st = stats[t];
  kernels::RayPrepParams prep;
  prep.inv_res = map->inv_res_;
  prep.range_m = c.max_range_m;
  prep.clear_range_m = c.no_return_clear_range_m;
  prep.grid_limit = static_cast<double>(kMaxVoxelCoord);
  for (int i = 0; i < 3; ++i) prep.lo[i] = lo[i];
  prep.nx = nx;
  prep.ny = ny;
  // Counts and the box of every chain's first and last voxel (odom voxels here; turned into
  // scratch voxels, minus lo, once at the end).
  kernels::RayPrepStats ps;
  if (!c.load_shedding) {
    // Rays are prepared straight into the chain buffer, as many at a time as it has room for,
    // and the buffer is walked when nearly full (a nearly empty call would leave SIMD lanes idle).
    kernels::WalkChain* const batch = chains[t].get();
    const kernels::WalkBitmaps bitmaps{miss_bits, hit_bits, static_cast<std::int64_t>(words) * 64};
    std::size_t pending = 0;
    for (std::size_t r = begin; r < end;) {
      const std::size_t n = std::min(end - r, kChainBatch - pending);
      pending += walk.prep(rays + r, n, prep, batch + pending, &ps);
      r += n;
      if (pending > kChainBatch - kChainBatch / 4 || (r == end && pending > 0)) {
        walk.mark(batch, pending, bitmaps);
        pending = 0;
      }
    }
  } else {
    // Walk from the end back to the origin (Voxblox order): the voxels near the end point are
    // always updated; the converging part near the sensor is where rays stop.
    const int shed_after = c.shed_after_voxels;
    const std::int64_t stride_axis[3] = {1, nx, static_cast<std::int64_t>(nx) * ny};
    SegmentWalker w;
    for (std::size_t r = begin; r < end; ++r) {
      double a[3], b[3];
      bool is_hit = false;
      if (!kernels::PrepareSegment(rays[r], prep, a, b, &is_hit, &ps)) continue;
      w.Init(b[0], b[1], b[2], a[0], a[1], a[2]);
      kernels::GrowBox(w, &ps);
      const kernels::WalkChain chain =
          ToWalkChain(w, kernels::BitIndex(prep, w.start()), stride_axis, is_hit);
      std::int64_t lin = chain.lin;
      const std::int64_t* const stride = chain.stride;
      if (is_hit) {
        SetBit(miss_bits, lin);
        SetBit(hit_bits, lin);
      }
      const std::uint32_t n = w.steps();
      int consecutive = 0;
      for (std::uint32_t i = 1; i <= n; ++i) {
        lin += stride[w.Advance()];
        if (TestBit(miss_bits, lin)) {
          if (++consecutive > shed_after) {
            ++st.shed_rays;
            st.shed_voxels += n - i;
            break;
          }
        } else {
          consecutive = 0;
          SetBit(miss_bits, lin);
        }
      }
    }
  }
  st.skipped += ps.skipped;
  st.cut += ps.cut;
  st.no_return_cleared += ps.no_return_cleared;
  if (ps.box_lo[0] <= ps.box_hi[0]) {
    for (int i = 0; i < 3; ++i) {
      st.box_lo[i] = std::min(st.box_lo[i], ps.box_lo[i] - lo[i]);
      st.box_hi[i] = std::max(st.box_hi[i], ps.box_hi[i] - lo[i]);
    }
  }
}

void OccupancyMap::Impl::WalkJob(void* ctx, int t) noexcept {
  Impl& s = *static_cast<Impl*>(ctx);
  std::uint32_t begin = 0, end = 0;
  while (s.parts.Claim(t, kRayClaimMax, kRayClaimMin, &begin, &end)) s.WalkRange(begin, end, t);
}

void OccupancyMap::Impl::FindTouchedJob(void* ctx, int) noexcept {
  Impl& s = *static_cast<Impl*>(ctx);
  const int T = s.threads;
  const std::int32_t row_words = s.nx / 64;
  // Per thread, the OR of its miss rows over the brick row's 64 rows.
  std::uint64_t acc[MapConfig::kMaxThreads][kMaxScratchEdge / 64];
  for (;;) {
    const std::size_t c = s.next_chunk.fetch_add(1, std::memory_order_relaxed);
    const std::int32_t bz = s.brick_lo[2] + static_cast<std::int32_t>(c);
    if (bz > s.brick_hi[2]) break;
    const std::size_t slot = static_cast<std::size_t>(bz) * s.nbx * s.nby;
    std::int32_t* out = s.slab_touched.get() + slot;
    std::uint16_t* out_mask = s.slab_mask.get() + slot;
    std::uint32_t count = 0;
    const std::int32_t w_lo = s.brick_lo[0] / 8, w_hi = s.brick_hi[0] / 8;
    for (std::int32_t by = s.brick_lo[1]; by <= s.brick_hi[1]; ++by) {
      for (int u = 0; u < T; ++u) {
        for (std::int32_t w = w_lo; w <= w_hi; ++w) acc[u][w] = 0;
      }
      for (std::int32_t lz = 0; lz < kBrickEdge; ++lz) {
        for (std::int32_t ly = 0; ly < kBrickEdge; ++ly) {
          const std::size_t row =
              (static_cast<std::size_t>(bz * kBrickEdge + lz) * s.ny + (by * kBrickEdge + ly)) *
              static_cast<std::size_t>(row_words);
          for (int u = 0; u < T; ++u) {
            const std::uint64_t* m = s.miss[u].get() + row;
            for (std::int32_t w = w_lo; w <= w_hi; ++w) acc[u][w] |= m[w];
          }
        }
      }
      for (std::int32_t w = w_lo; w <= w_hi; ++w) {
        std::uint64_t a = 0;
        for (int u = 0; u < T; ++u) a |= acc[u][w];
        while (a != 0) {
          const int bit = __builtin_ctzll(a);
          const int byte = bit >> 3;
          const std::uint64_t byte_mask = std::uint64_t{0xFF} << (byte * 8);
          a &= ~byte_mask;
          unsigned threads_mask = 0;
          for (int u = 0; u < T; ++u) {
            if ((acc[u][w] & byte_mask) != 0) threads_mask |= 1u << u;
          }
          const std::int32_t bx = w * 8 + byte;
          out_mask[count] = static_cast<std::uint16_t>(threads_mask);
          out[count++] = (bz * s.nby + by) * s.nbx + bx;
        }
      }
    }
    s.slab_count[bz] = count;
  }
}

void OccupancyMap::Impl::ApplyJob(void* ctx, int t) noexcept {
  Impl& s = *static_cast<Impl*>(ctx);
  OccupancyMap& m = *s.map;
  const int T = s.threads;
  const std::size_t row_bytes = static_cast<std::size_t>(s.nx / 8);
  std::uint8_t* miss_bits[MapConfig::kMaxThreads];
  std::uint8_t* hit_bits[MapConfig::kMaxThreads];
  for (int u = 0; u < T; ++u) {
    miss_bits[u] = reinterpret_cast<std::uint8_t*>(s.miss[u].get());
    hit_bits[u] = reinterpret_cast<std::uint8_t*>(s.hit[u].get());
  }
  const UpdateParams q{m.hit_q_, m.miss_q_, m.clamp_min_q_, m.clamp_max_q_, m.threshold_q_};
  std::uint64_t hits = 0, misses = 0;
  std::uint32_t begin = 0, end = 0;
  while (s.parts.Claim(t, kBrickClaimMax, kBrickClaimMin, &begin, &end)) {
    for (std::size_t j = begin; j < end; ++j) {
      const std::uint32_t i = s.order[j];
      const std::int32_t sb = s.touched[i];
      const std::int32_t bx = sb % s.nbx;
      const std::int32_t by = (sb / s.nbx) % s.nby;
      const std::int32_t bz = sb / (s.nbx * s.nby);
      const std::int32_t target = s.target[i];
      BrickData* brick = target >= 0 ? &m.bricks_[static_cast<std::size_t>(target)] : nullptr;
      const unsigned markers = s.mask[i];
      // The brick two ahead is requested now: its data is rarely in this core's cache (any
      // thread may have applied it last, and other work runs between scans).
      if (j + 2 < s.touched_count) {
        const std::int32_t ahead = s.target[s.order[j + 2]];
        if (ahead >= 0) PrefetchBrick(&m.bricks_[static_cast<std::size_t>(ahead)]);
      }
      for (int lz = 0; lz < kBrickEdge; ++lz) {
        for (int ly = 0; ly < kBrickEdge; ++ly) {
          const std::size_t off =
              (static_cast<std::size_t>(bz * kBrickEdge + lz) * s.ny + (by * kBrickEdge + ly)) *
                  row_bytes +
              static_cast<std::size_t>(bx);
          // hit bits are a subset of miss bits, so an empty miss row means an empty hit row;
          // threads not in `markers` have no bits in this brick.
          unsigned mb = 0, hb = 0;
          for (unsigned left = markers; left != 0; left &= left - 1) {
            const int u = __builtin_ctz(left);
            const unsigned m1 = miss_bits[u][off];
            if (m1 == 0) continue;
            mb |= m1;
            hb |= hit_bits[u][off];
            miss_bits[u][off] = 0;
            hit_bits[u][off] = 0;
          }
          if (mb == 0 || brick == nullptr) continue;
          hits += static_cast<std::uint64_t>(__builtin_popcount(hb));
          misses += static_cast<std::uint64_t>(__builtin_popcount(mb & ~hb));
          ApplyRow(mb, hb, static_cast<std::uint8_t>(1u << lz), q, &brick->v[8 * ly + 64 * lz],
                   &brick->occupied_columns[8 * ly]);
        }
      }
    }
  }
  s.stats[t].hits += hits;
  s.stats[t].misses += misses;
}

Status OccupancyMap::Integrate(const ScanRay* rays, std::size_t count,
                               const Eigen::Vector3d& center_odom, ScanStats* stats) noexcept {
  if (!impl_) return Status::Error(StatusCode::kInvalidArgument, "map: Integrate before Plan");
  if (!center_odom.allFinite()) {
    ++counters_.scans_rejected;
    return Status::Error(StatusCode::kInvalidArgument, "map: non-finite centre");
  }
  if (count > config_.max_rays_per_scan) {
    ++counters_.scans_rejected;
    return Status::Error(StatusCode::kBudgetExceeded, "map: {} rays > max_rays_per_scan {}", count,
                         config_.max_rays_per_scan);
  }
  if (count > 0 && rays == nullptr) {
    ++counters_.scans_rejected;
    return Status::Error(StatusCode::kInvalidArgument, "map: null rays");
  }
  Impl& s = *impl_;
  // The workers wake up while this thread finds the origin box (they join the walk sooner; if the
  // scan is then refused, they only spin their 300 us and park again).
  s.pool.Wake();
  // Origin box of the finite rays, in voxel units; decides where the scratch cube sits. The box
  // is taken over the float origins and scaled once: scaling by inv_res_ > 0 is monotonic, so
  // this equals the box of the scaled origins exactly. Consecutive rays usually share an origin
  // (one per firing time), so only a changed origin is looked at.
  float fmn[3] = {HUGE_VALF, HUGE_VALF, HUGE_VALF};
  float fmx[3] = {-HUGE_VALF, -HUGE_VALF, -HUGE_VALF};
  float last[3] = {NAN, NAN, NAN};
  for (std::size_t i = 0; i < count; ++i) {
    const ScanRay& r = rays[i];
    if (r.ox == last[0] && r.oy == last[1] && r.oz == last[2]) continue;
    last[0] = r.ox;
    last[1] = r.oy;
    last[2] = r.oz;
    if (!Finite3(r.ox, r.oy, r.oz)) continue;
    for (int k = 0; k < 3; ++k) {
      fmn[k] = std::min(fmn[k], last[k]);
      fmx[k] = std::max(fmx[k], last[k]);
    }
  }
  double mn[3], mx[3];
  for (int k = 0; k < 3; ++k) {
    mn[k] = fmn[k] <= fmx[k] ? static_cast<double>(fmn[k]) * inv_res_ : HUGE_VAL;
    mx[k] = fmn[k] <= fmx[k] ? static_cast<double>(fmx[k]) * inv_res_ : -HUGE_VAL;
  }
  ScanStats local;
  local.rays = count;
  center_ = center_odom;
  if (!(mn[0] <= mx[0])) {  // no finite origin
    local.rays_skipped = count;
    counters_.scans += 1;
    counters_.rays += count;
    counters_.rays_skipped += count;
    if (stats) *stats = local;
    return Status::Ok();
  }
  const double lim = static_cast<double>(kMaxVoxelCoord);
  for (int k = 0; k < 3; ++k) {
    if (!(std::fabs(mn[k]) < lim && std::fabs(mx[k]) < lim)) {
      ++counters_.scans_rejected;
      return Status::Error(StatusCode::kOutOfRange, "map: sensor origins outside the grid");
    }
    const std::int32_t lo = static_cast<std::int32_t>(std::floor(mn[k])) - s.range_vox - 2;
    const std::int32_t hi = static_cast<std::int32_t>(std::floor(mx[k])) + s.range_vox + 2;
    const std::int32_t lo8 = lo & ~(kBrickEdge - 1);
    const std::int32_t n = k == 0 ? s.nx : (k == 1 ? s.ny : s.nz);
    if (hi - lo8 >= n) {
      ++counters_.scans_rejected;
      return Status::Error(StatusCode::kBudgetExceeded,
                           "map: sensor origins of one scan spread {:.2f} m along axis {} > "
                           "max_origin_spread_m {}",
                           (mx[k] - mn[k]) * config_.resolution_m, k, config_.max_origin_spread_m);
    }
    s.lo[k] = lo8;
  }

  if (++scan_id_ == 0) scan_id_ = 1;
  s.rays = rays;
  s.ray_count = count;
  for (int t = 0; t < s.threads; ++t) s.stats[t] = ThreadStats{};

  // Phase 1: walk. Thread t's part is the t-th contiguous block of rays.
  s.parts.ResetEven(static_cast<std::uint32_t>(count), s.threads);
  s.pool.Run(&Impl::WalkJob, &s);
  // Phase 2: touched bricks, inside the union of the threads' boxes.
  for (int i = 0; i < 3; ++i) {
    std::int32_t blo = INT32_MAX, bhi = INT32_MIN;
    for (int t = 0; t < s.threads; ++t) {
      blo = std::min(blo, s.stats[t].box_lo[i]);
      bhi = std::max(bhi, s.stats[t].box_hi[i]);
    }
    s.brick_lo[i] = blo > bhi ? 0 : blo >> kBrickShift;
    s.brick_hi[i] = blo > bhi ? -1 : bhi >> kBrickShift;
  }
  s.next_chunk.store(0, std::memory_order_relaxed);
  s.pool.Run(&Impl::FindTouchedJob, &s);
  // Phase 3: resolve bricks (serial, scratch order). The touched list is gathered first and each
  // brick's home hash slot requested from memory, so the lookups that follow do not wait on one
  // cache miss after another.
  const int T = s.threads;
  std::uint32_t own[MapConfig::kMaxThreads + 1] = {};  // bricks per marker thread; [T]: several
  std::size_t k = 0;
  for (std::int32_t slab = s.brick_lo[2]; slab <= s.brick_hi[2]; ++slab) {
    const std::size_t slot = static_cast<std::size_t>(slab) * s.nbx * s.nby;
    const std::int32_t* list = s.slab_touched.get() + slot;
    const std::uint16_t* masks = s.slab_mask.get() + slot;
    for (std::size_t i = 0; i < s.slab_count[slab]; ++i) {
      const std::int32_t sb = list[i];
      const unsigned m = masks[i];  // never 0: a brick is listed because some thread marked it
      ++own[(m & (m - 1)) == 0 ? __builtin_ctz(m) : T];
      s.touched[k] = sb;
      s.mask[k++] = static_cast<std::uint16_t>(m);
      const std::size_t home =
          static_cast<std::size_t>((s.BrickKey(sb) * kHashMultiplier) >> hash_shift_);
      __builtin_prefetch(&hash_keys_[home]);
      __builtin_prefetch(&hash_values_[home]);
    }
  }
  // Apply order (phase 4's parts): part t holds the bricks only thread t marked, then its share of
  // the bricks several threads marked; each part in scratch order.
  std::uint32_t bounds[MapConfig::kMaxThreads + 1];
  std::uint32_t next_own[MapConfig::kMaxThreads];     // next slot for part t's own bricks
  std::uint32_t next_shared[MapConfig::kMaxThreads];  // next slot for part t's shared bricks
  const std::uint32_t shared = own[T];
  const auto parts = static_cast<std::uint32_t>(T);
  bounds[0] = 0;
  for (int t = 0; t < T; ++t) {
    const std::uint32_t share =
        shared / parts + (static_cast<std::uint32_t>(t) < shared % parts ? 1u : 0u);
    next_own[t] = bounds[t];
    next_shared[t] = bounds[t] + own[t];
    bounds[t + 1] = next_shared[t] + share;
  }
  int shared_part = 0;  // shared bricks fill part 0's share, then part 1's, ...
  for (std::size_t i = 0; i < k; ++i) {
    const unsigned m = s.mask[i];
    std::uint32_t at;
    if ((m & (m - 1)) == 0) {
      at = next_own[__builtin_ctz(m)]++;
    } else {
      while (next_shared[shared_part] == bounds[shared_part + 1]) ++shared_part;
      at = next_shared[shared_part]++;
    }
    s.order[at] = static_cast<std::uint32_t>(i);
  }
  std::size_t missing = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const std::int32_t idx = FindBrick(s.BrickKey(s.touched[i]));
    if (idx >= 0) {
      brick_stamp_[static_cast<std::size_t>(idx)] = scan_id_;
    } else {
      ++missing;
    }
    s.target[i] = idx;
  }
  s.touched_count = k;
  local.bricks_touched = k;
  if (missing > free_count_) {
    const std::size_t wanted = std::max(missing - free_count_, pool_size_ / 32);
    local.bricks_evicted = EvictFarthest(wanted, scan_id_);
  }
  if (missing > 0) {
    for (std::size_t i = 0; i < k; ++i) {
      if (s.target[i] >= 0) continue;
      const std::int32_t idx = AllocateBrick(s.BrickKey(s.touched[i]));
      if (idx >= 0) {
        brick_stamp_[static_cast<std::size_t>(idx)] = scan_id_;
        ++local.bricks_allocated;
      } else {
        ++local.bricks_dropped;
      }
      s.target[i] = idx;
    }
  }
  // Phase 4: apply and clear the scratch.
  s.parts.Reset(bounds, T);
  s.pool.Run(&Impl::ApplyJob, &s);

  for (int t = 0; t < s.threads; ++t) {
    const ThreadStats& st = s.stats[t];
    local.rays_skipped += st.skipped;
    local.rays_cut += st.cut;
    local.no_return_cleared += st.no_return_cleared;
    local.voxels_hit += st.hits;
    local.voxels_missed += st.misses;
    local.shed_rays += st.shed_rays;
    local.shed_voxels += st.shed_voxels;
  }
  counters_.scans += 1;
  counters_.rays += count;
  counters_.rays_skipped += local.rays_skipped;
  counters_.bricks_dropped += local.bricks_dropped;
  counters_.shed_rays += local.shed_rays;
  counters_.shed_voxels += local.shed_voxels;
  if (stats) *stats = local;
  return Status::Ok();
}

}  // namespace voxtrav::map

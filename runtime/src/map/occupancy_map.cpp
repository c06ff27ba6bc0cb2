#include "voxtrav/runtime/map/occupancy_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace voxtrav::map {

namespace {

inline double Logit(double p) noexcept { return std::log(p / (1.0 - p)); }

inline std::int16_t Quantize(double l) noexcept {
  return static_cast<std::int16_t>(std::lround(l * kLogOddsScale));
}

}  // namespace

OccupancyMap::OccupancyMap() = default;
OccupancyMap::~OccupancyMap() = default;

bool OccupancyMap::planned() const noexcept { return integrator_.planned(); }

kernels::Variant OccupancyMap::walk_variant() const noexcept { return integrator_.walk_variant(); }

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
  integrator_.Release();
  store_.Release();
  VOXTRAV_RETURN_IF_ERROR(Validate(config));
  kernels::RayWalkKernel walk;
  VOXTRAV_RETURN_IF_ERROR(kernels::ResolveRayWalk(variant, &walk).WithContext("map plan"));
  config_ = config;
  inv_res_ = 1.0 / config.resolution_m;
  q_.hit = Quantize(Logit(config.prob_hit));
  q_.miss = Quantize(Logit(config.prob_miss));
  q_.clamp_min = Quantize(Logit(config.clamp_min));
  q_.clamp_max = Quantize(Logit(config.clamp_max));
  q_.threshold = Quantize(Logit(config.occupancy_threshold));

  ScanIntegrator::Layout layout;
  VOXTRAV_RETURN_IF_ERROR(ScanIntegrator::LayoutFor(config, &layout));
  const std::size_t T = static_cast<std::size_t>(config.num_threads);
  const std::size_t fixed_bytes = T * layout.per_thread_bytes + layout.shared_bytes;
  // The budget is split for budget_threads (MapConfig): the pool does not depend on T then.
  const std::size_t TB =
      config.budget_threads > 0 ? static_cast<std::size_t>(config.budget_threads) : T;
  const std::size_t budget_fixed = TB * layout.per_thread_bytes + layout.shared_bytes;
  if (config.memory_budget_bytes <= budget_fixed) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "map plan: budget {} B does not cover the integration scratch ({} B for "
                         "{} threads, max range {} m)",
                         config.memory_budget_bytes, budget_fixed, TB, config.max_range_m);
  }
  const BrickStore::Sizing sizing = BrickStore::SizeFor(config.memory_budget_bytes - budget_fixed);
  if (sizing.bricks < kMinBricks) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "map plan: budget {} B leaves room for {} bricks (need >= {}); the "
                         "integration scratch takes {} B",
                         config.memory_budget_bytes, sizing.bricks, kMinBricks, budget_fixed);
  }
  VOXTRAV_RETURN_IF_ERROR(store_.Plan(sizing, config.resolution_m, q_.threshold));
  const Status started = integrator_.Plan(config, q_, walk, layout);
  if (!started.ok()) {
    store_.Release();
    return started;
  }
  memory_bytes_ = fixed_bytes + BrickStore::BytesFor(sizing);
  counters_ = MapCounters{};
  return Status::Ok();
}

Status OccupancyMap::Integrate(const ScanRay* rays, std::size_t count,
                               const Eigen::Vector3d& center_odom, ScanStats* stats) noexcept {
  return integrator_.Integrate(rays, count, center_odom, &store_, stats, &counters_);
}

void OccupancyMap::Clear() noexcept { store_.Clear(); }

std::size_t OccupancyMap::Recenter(const Eigen::Vector3d& center_odom,
                                   std::size_t min_free_bricks) noexcept {
  if (!planned() || !center_odom.allFinite()) return 0;
  store_.set_center(center_odom);
  const std::size_t want = std::min(min_free_bricks, store_.capacity());
  if (store_.free_count() >= want) return 0;
  const std::size_t evicted = store_.EvictFarthest(want - store_.free_count(), 0);
  counters_.bricks_evicted += evicted;
  return evicted;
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

Status OccupancyMap::MergeMaxLogOdds(const VoxelKey& k, float log_odds) noexcept {
  if (!planned()) return Status::Error(StatusCode::kInvalidArgument, "map: not planned");
  if (std::abs(k.x) >= kMaxVoxelCoord || std::abs(k.y) >= kMaxVoxelCoord ||
      std::abs(k.z) >= kMaxVoxelCoord) {
    return Status::Error(StatusCode::kOutOfRange, "map: voxel ({}, {}, {}) outside the grid", k.x,
                         k.y, k.z);
  }
  if (!std::isfinite(log_odds)) {
    return Status::Error(StatusCode::kInvalidArgument, "map: non-finite log-odds");
  }
  double q = std::floor(static_cast<double>(log_odds) * kLogOddsScale);
  q = std::min<double>(std::max<double>(q, q_.clamp_min), q_.clamp_max);
  const std::uint64_t key =
      BrickStore::PackBrick(k.x >> kBrickShift, k.y >> kBrickShift, k.z >> kBrickShift);
  std::int32_t index = store_.Find(key);
  if (index < 0) {
    index = store_.Allocate(key);
    if (index < 0) {
      return Status::Error(StatusCode::kBudgetExceeded, "map: brick pool full ({} bricks)",
                           store_.capacity());
    }
  }
  BrickData& b = store_.brick(index);
  const int lx = k.x & 7, ly = k.y & 7, lz = k.z & 7;
  std::int16_t& v = b.v[lx + 8 * ly + 64 * lz];
  const auto nq = static_cast<std::int16_t>(q);
  if (v == kUnknownLogOdds || nq > v) v = nq;
  const auto bit = static_cast<std::uint8_t>(1u << lz);
  if (v >= q_.threshold) {
    b.occupied_columns[lx + 8 * ly] =
        static_cast<std::uint8_t>(b.occupied_columns[lx + 8 * ly] | bit);
  } else {
    b.occupied_columns[lx + 8 * ly] =
        static_cast<std::uint8_t>(b.occupied_columns[lx + 8 * ly] & ~bit);
  }
  return Status::Ok();
}

}  // namespace voxtrav::map

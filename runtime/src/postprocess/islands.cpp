#include "voxtrav/runtime/postprocess/islands.hpp"

#include <new>

#include "voxtrav/runtime/map/window.hpp"

namespace voxtrav::postprocess {

namespace {

constexpr std::int32_t kNx = map::kWindowNx, kNy = map::kWindowNy, kNz = map::kWindowNz;

inline std::int32_t CellIndex(std::int32_t x, std::int32_t y, std::int32_t z) noexcept {
  return (x * kNy + y) * kNz + z;
}

inline bool InWindow(const kernels::Coord& c) noexcept {
  return c.x >= 0 && c.x < kNx && c.y >= 0 && c.y < kNy && c.z >= 0 && c.z < kNz;
}

}  // namespace

Status IslandFilter::Plan(const IslandConfig& config, std::size_t max_voxels) {
  if (max_voxels == 0) {
    return Status::Error(StatusCode::kInvalidArgument, "islands: max_voxels must be >= 1");
  }
  try {
    index_.reset(new std::int32_t[map::kWindowCells]);
    queue_.reset(new std::int32_t[max_voxels]);
    state_.reset(new std::uint8_t[max_voxels]);
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "islands: out of memory");
  }
  for (std::size_t i = 0; i < map::kWindowCells; ++i) index_[i] = -1;
  config_ = config;
  max_voxels_ = max_voxels;
  return Status::Ok();
}

void IslandFilter::Apply(RiskFrame* frame) noexcept {
  last_ = IslandStats{};
  const std::int32_t n = frame->count;
  if (n <= 0 || static_cast<std::size_t>(n) > max_voxels_) return;
  const float threshold = static_cast<float>(config_.traversable_risk);
  const double r = frame->resolution_m;
  const double r2 = config_.seed_radius_m * config_.seed_radius_m;
  const double z_top = frame->p_odom_base.z();
  const double z_bottom = z_top - config_.seed_below_m;

  // Index the frame's cells, mark traversable voxels and queue the seeds.
  std::int32_t head = 0, tail = 0;
  for (std::int32_t i = 0; i < n; ++i) {
    const kernels::Coord& c = frame->cells[i];
    state_[i] = 0;
    if (!InWindow(c)) continue;
    index_[CellIndex(c.x, c.y, c.z)] = i;
    if (frame->MinRisk(i) >= threshold) continue;
    state_[i] = 1;
    const double u = (c.x + 0.5 - kNx / 2) * r, v = (c.y + 0.5 - kNy / 2) * r;
    const double z = (frame->keys[i].z + 0.5) * r;
    if (u * u + v * v <= r2 && z >= z_bottom && z <= z_top) {
      state_[i] = 2;
      queue_[tail++] = i;
    }
  }
  last_.seeds = tail;
  if (tail == 0) {
    last_.no_seed = true;
  } else {
    // Breadth-first over the 26-neighbourhood; each voxel enters the queue at most once.
    while (head < tail) {
      const kernels::Coord c = frame->cells[queue_[head++]];
      for (std::int32_t dx = -1; dx <= 1; ++dx) {
        const std::int32_t x = c.x + dx;
        if (x < 0 || x >= kNx) continue;
        for (std::int32_t dy = -1; dy <= 1; ++dy) {
          const std::int32_t y = c.y + dy;
          if (y < 0 || y >= kNy) continue;
          for (std::int32_t dz = -1; dz <= 1; ++dz) {
            const std::int32_t z = c.z + dz;
            if (z < 0 || z >= kNz) continue;
            const std::int32_t j = index_[CellIndex(x, y, z)];
            if (j < 0 || state_[j] != 1) continue;
            state_[j] = 2;
            queue_[tail++] = j;
          }
        }
      }
    }
    last_.connected = tail;
  }

  // Unreached traversable voxels become non-traversable; clear the index for the next frame.
  for (std::int32_t i = 0; i < n; ++i) {
    const kernels::Coord& c = frame->cells[i];
    if (!InWindow(c)) continue;
    index_[CellIndex(c.x, c.y, c.z)] = -1;
    if (state_[i] == 1 && !last_.no_seed) {
      for (int ch = 0; ch < frame->channels; ++ch) frame->Risk(i, ch) = 1.0f;
      ++last_.removed;
    }
  }
}

}  // namespace voxtrav::postprocess

#include "voxtrav/runtime/map/window.hpp"

#include <cmath>
#include <new>

namespace voxtrav::map {

namespace {

// The sampling convention of window.hpp, one expression shared by Extract and WindowCellVoxel.
inline std::int32_t CellX(double bx, double c, double s, double u, double v) noexcept {
  return static_cast<std::int32_t>(std::floor(bx + c * u - s * v));
}
inline std::int32_t CellY(double by, double c, double s, double u, double v) noexcept {
  return static_cast<std::int32_t>(std::floor(by + s * u + c * v));
}
inline std::int32_t CellZ0(double bz) noexcept {
  return static_cast<std::int32_t>(std::floor(bz + 0.5 - kWindowNz / 2));
}
inline double CellU(int i) noexcept { return i + 0.5 - kWindowNx / 2; }
inline double CellV(int j) noexcept { return j + 0.5 - kWindowNy / 2; }

// Largest number of brick levels a 40-voxel column can span.
constexpr int kMaxLevels = (kWindowNz + 2 * kBrickEdge - 2) / kBrickEdge;

}  // namespace

VoxelKey WindowCellVoxel(double resolution, const Eigen::Vector3d& p_odom_base, double yaw, int i,
                         int j, int k) noexcept {
  const Eigen::Vector3d b = p_odom_base / resolution;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double u = CellU(i), v = CellV(j);
  return VoxelKey{CellX(b.x(), c, s, u, v), CellY(b.y(), c, s, u, v), CellZ0(b.z()) + k};
}

Status WindowExtractor::Plan() {
  try {
    coords_.reset(new std::uint32_t[kWindowCells]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "window: out of memory");
  }
  size_ = 0;
  return Status::Ok();
}

Status WindowExtractor::Extract(const OccupancyMap& map, const Eigen::Vector3d& p_odom_base,
                                double yaw) noexcept {
  size_ = 0;
  if (!coords_) return Status::Error(StatusCode::kInvalidArgument, "window: Extract before Plan");
  if (!map.planned()) return Status::Error(StatusCode::kInvalidArgument, "window: map not planned");
  if (!p_odom_base.allFinite() || !std::isfinite(yaw)) {
    return Status::Error(StatusCode::kInvalidArgument, "window: non-finite pose");
  }
  const Eigen::Vector3d b = p_odom_base / map.resolution();
  const double lim = kMaxVoxelCoord - 2.0 * kWindowNx;
  if (!(std::fabs(b.x()) < lim && std::fabs(b.y()) < lim && std::fabs(b.z()) < lim)) {
    return Status::Error(StatusCode::kOutOfRange, "window: base outside the grid");
  }
  const double c = std::cos(yaw), s = std::sin(yaw);
  const std::int32_t vz0 = CellZ0(b.z());
  const std::int32_t bz_lo = vz0 >> kBrickShift;
  const std::int32_t bz_hi = (vz0 + kWindowNz - 1) >> kBrickShift;
  const int levels = static_cast<int>(bz_hi - bz_lo + 1);
  const std::uint64_t keep = (std::uint64_t{1} << kWindowNz) - 1;

  OccupancyMap::Reader reader(map);
  const BrickData* column[kMaxLevels] = {};
  std::int32_t cached_bx = 0, cached_by = 0;
  bool cached = false;
  std::uint32_t* out = coords_.get();
  std::size_t n = 0;

  for (int i = 0; i < kWindowNx; ++i) {
    const double u = CellU(i);
    for (int j = 0; j < kWindowNy; ++j) {
      const double v = CellV(j);
      const std::int32_t x = CellX(b.x(), c, s, u, v);
      const std::int32_t y = CellY(b.y(), c, s, u, v);
      const std::int32_t bx = x >> kBrickShift, by = y >> kBrickShift;
      if (!cached || bx != cached_bx || by != cached_by) {
        for (int l = 0; l < levels; ++l) column[l] = reader.Brick(bx, by, bz_lo + l);
        cached_bx = bx;
        cached_by = by;
        cached = true;
      }
      const int col = (x & 7) + 8 * (y & 7);
      std::uint64_t mask = 0;
      for (int l = 0; l < levels; ++l) {
        if (column[l] == nullptr) continue;
        const std::uint64_t bits = column[l]->occupied_columns[col];
        const std::int32_t shift = (bz_lo + l) * kBrickEdge - vz0;
        mask |= shift >= 0 ? bits << shift : bits >> -shift;
      }
      mask &= keep;
      const std::uint32_t ij =
          PackWindowCoord(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j), 0);
      while (mask != 0) {
        const int k = __builtin_ctzll(mask);
        mask &= mask - 1;
        out[n++] = ij | static_cast<std::uint32_t>(k);
      }
    }
  }
  size_ = n;
  return Status::Ok();
}

}  // namespace voxtrav::map

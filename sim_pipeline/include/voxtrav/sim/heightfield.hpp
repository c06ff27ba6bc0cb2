// Heightfield: the ground of a simulated scene, a regular grid of heights in the world frame.
//
// Frames and units: all coordinates are in the world frame, metres; +z is up. Vertex (ix, iy) lies
// at (x0 + ix * spacing, y0 + iy * spacing, heights[iy * nx + ix]).
//
// Surface: HeightAt() interpolates bilinearly inside a cell. When the scene ray-casts the ground it
// splits every cell into two triangles along the (ix, iy)-(ix+1, iy+1) diagonal; the two surfaces
// differ by at most |h00 + h11 - h10 - h01| / 4 inside a cell (zero on planes and ramps, well
// under a millimetre for the gentle hills of the demo scene at 0.25 m spacing).
// Outside the grid the height is clamped to the nearest border vertex row / column.
//
// Ownership: a value type that owns its height vector. Thread-safety: const calls may run
// concurrently. Create() allocates; the queries do not.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <utility>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::sim {

class Heightfield {
 public:
  Heightfield() = default;

  // Validates and builds a heightfield: nx, ny >= 2, spacing > 0 and finite, heights.size() ==
  // nx * ny with finite values, row-major (heights[iy * nx + ix]).
  static Status Create(double x0, double y0, double spacing, int nx, int ny,
                       std::vector<double> heights, Heightfield* out);

  // A grid covering [x_min, x_max] x [y_min, y_max] (extended up to one spacing so both ends are
  // vertices) sampled from `height(x, y)` (metres, world frame).
  template <typename Fn>
  static Status Sample(double x_min, double y_min, double x_max, double y_max, double spacing,
                       Fn&& height, Heightfield* out);

  bool empty() const noexcept { return heights_.empty(); }
  double x0() const noexcept { return x0_; }
  double y0() const noexcept { return y0_; }
  double spacing() const noexcept { return spacing_; }
  int nx() const noexcept { return nx_; }
  int ny() const noexcept { return ny_; }
  double x_max() const noexcept { return x0_ + spacing_ * (nx_ - 1); }
  double y_max() const noexcept { return y0_ + spacing_ * (ny_ - 1); }
  // Height of vertex (ix, iy), metres. Precondition: 0 <= ix < nx, 0 <= iy < ny.
  double vertex(int ix, int iy) const noexcept {
    return heights_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx_) +
                    static_cast<std::size_t>(ix)];
  }

  // Bilinear height at world (x, y), metres. 0 for an empty heightfield.
  double HeightAt(double x, double y) const noexcept;
  // Gradient (dh/dx, dh/dy) of the bilinear surface at (x, y); zero outside the grid.
  Eigen::Vector2d GradientAt(double x, double y) const noexcept;

 private:
  double x0_ = 0.0;
  double y0_ = 0.0;
  double spacing_ = 1.0;
  int nx_ = 0;
  int ny_ = 0;
  std::vector<double> heights_;
};

template <typename Fn>
Status Heightfield::Sample(double x_min, double y_min, double x_max, double y_max, double spacing,
                           Fn&& height, Heightfield* out) {
  if (!(spacing > 0.0) || !(x_max > x_min) || !(y_max > y_min)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "heightfield sample: need spacing > 0 and a non-empty area, got spacing "
                         "{} and [{}, {}] x [{}, {}]",
                         spacing, x_min, x_max, y_min, y_max);
  }
  const double cells_x = (x_max - x_min) / spacing;
  const double cells_y = (y_max - y_min) / spacing;
  if (cells_x > 1e5 || cells_y > 1e5) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "heightfield sample: {} x {} cells is too many", cells_x, cells_y);
  }
  const int nx = static_cast<int>(cells_x + 0.999999) + 1;
  const int ny = static_cast<int>(cells_y + 0.999999) + 1;
  std::vector<double> h(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      h[static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(ix)] =
          height(x_min + ix * spacing, y_min + iy * spacing);
    }
  }
  return Create(x_min, y_min, spacing, nx, ny, std::move(h), out);
}

}  // namespace voxtrav::sim

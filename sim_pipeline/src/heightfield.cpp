#include "voxtrav/sim/heightfield.hpp"

#include <algorithm>
#include <cmath>

namespace voxtrav::sim {

Status Heightfield::Create(double x0, double y0, double spacing, int nx, int ny,
                           std::vector<double> heights, Heightfield* out) {
  if (out == nullptr) return Status::Error(StatusCode::kInvalidArgument, "heightfield: null output");
  if (nx < 2 || ny < 2) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "heightfield: need at least 2 x 2 vertices, got {} x {}", nx, ny);
  }
  if (!(spacing > 0.0) || !std::isfinite(spacing) || !std::isfinite(x0) || !std::isfinite(y0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "heightfield: spacing must be finite and > 0 (got {}), origin finite", spacing);
  }
  const std::size_t expected = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  if (heights.size() != expected) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "heightfield: {} x {} grid needs {} heights, got {}", nx, ny, expected,
                         heights.size());
  }
  for (std::size_t i = 0; i < heights.size(); ++i) {
    if (!std::isfinite(heights[i])) {
      return Status::Error(StatusCode::kInvalidArgument, "heightfield: height {} is not finite", i);
    }
  }
  out->x0_ = x0;
  out->y0_ = y0;
  out->spacing_ = spacing;
  out->nx_ = nx;
  out->ny_ = ny;
  out->heights_ = std::move(heights);
  return Status::Ok();
}

namespace {

// Cell index and fractional position along one axis, clamped to the grid.
inline void Locate(double v, double v0, double spacing, int n, int* i, double* f) noexcept {
  double u = (v - v0) / spacing;
  if (!(u > 0.0)) u = 0.0;  // also maps NaN to the border
  const double max_u = static_cast<double>(n - 1);
  if (u > max_u) u = max_u;
  int c = static_cast<int>(u);
  if (c > n - 2) c = n - 2;
  *i = c;
  *f = u - c;
}

}  // namespace

double Heightfield::HeightAt(double x, double y) const noexcept {
  if (heights_.empty()) return 0.0;
  int ix = 0;
  int iy = 0;
  double fx = 0.0;
  double fy = 0.0;
  Locate(x, x0_, spacing_, nx_, &ix, &fx);
  Locate(y, y0_, spacing_, ny_, &iy, &fy);
  const double h00 = vertex(ix, iy);
  const double h10 = vertex(ix + 1, iy);
  const double h01 = vertex(ix, iy + 1);
  const double h11 = vertex(ix + 1, iy + 1);
  return (1.0 - fy) * ((1.0 - fx) * h00 + fx * h10) + fy * ((1.0 - fx) * h01 + fx * h11);
}

Eigen::Vector2d Heightfield::GradientAt(double x, double y) const noexcept {
  if (heights_.empty() || x < x0_ || y < y0_ || x > x_max() || y > y_max()) {
    return Eigen::Vector2d::Zero();
  }
  int ix = 0;
  int iy = 0;
  double fx = 0.0;
  double fy = 0.0;
  Locate(x, x0_, spacing_, nx_, &ix, &fx);
  Locate(y, y0_, spacing_, ny_, &iy, &fy);
  const double h00 = vertex(ix, iy);
  const double h10 = vertex(ix + 1, iy);
  const double h01 = vertex(ix, iy + 1);
  const double h11 = vertex(ix + 1, iy + 1);
  const double dx = ((1.0 - fy) * (h10 - h00) + fy * (h11 - h01)) / spacing_;
  const double dy = ((1.0 - fx) * (h01 - h00) + fx * (h11 - h10)) / spacing_;
  return {dx, dy};
}

}  // namespace voxtrav::sim

#include "voxtrav/sim/lidar/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace voxtrav::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// `ground` low-passed with a separable Gaussian of standard deviation sigma_m (metres) on its own
// grid, truncated at 3 sigma and renormalised; samples beyond the border repeat the border vertex
// (the clamping HeightAt applies outside the grid). Allocates.
Status SmoothGround(const Heightfield& ground, double sigma_m, Heightfield* out) {
  const int nx = ground.nx(), ny = ground.ny();
  const double sigma_cells = sigma_m / ground.spacing();
  const int radius = static_cast<int>(std::ceil(3.0 * sigma_cells));
  if (radius > 500) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "trajectory: ground smoothing {} m spans {} grid cells (at most 500)",
                         sigma_m, radius);
  }
  std::vector<double> w(static_cast<std::size_t>(2 * radius + 1));
  double sum = 0.0;
  for (int i = -radius; i <= radius; ++i) {
    const double v = std::exp(-0.5 * (i * i) / (sigma_cells * sigma_cells));
    w[static_cast<std::size_t>(i + radius)] = v;
    sum += v;
  }
  for (double& v : w) v /= sum;
  const auto at = [nx](int ix, int iy) {
    return static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(ix);
  };
  std::vector<double> along_x(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      double h = 0.0;
      for (int k = -radius; k <= radius; ++k) {
        h += w[static_cast<std::size_t>(k + radius)] * ground.vertex(std::clamp(ix + k, 0, nx - 1), iy);
      }
      along_x[at(ix, iy)] = h;
    }
  }
  std::vector<double> smoothed(along_x.size());
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      double h = 0.0;
      for (int k = -radius; k <= radius; ++k) {
        h += w[static_cast<std::size_t>(k + radius)] * along_x[at(ix, std::clamp(iy + k, 0, ny - 1))];
      }
      smoothed[at(ix, iy)] = h;
    }
  }
  return Heightfield::Create(ground.x0(), ground.y0(), ground.spacing(), nx, ny,
                             std::move(smoothed), out);
}

}  // namespace

Status Trajectory::Create(const std::vector<Eigen::Vector2d>& waypoints_world,
                          const Heightfield& ground, const TrajectoryConfig& config,
                          Trajectory* out) {
  if (out == nullptr) return Status::Error(StatusCode::kInvalidArgument, "trajectory: null output");
  const std::size_t n = waypoints_world.size();
  if (n < 2) {
    return Status::Error(StatusCode::kInvalidArgument, "trajectory: need >= 2 waypoints, got {}", n);
  }
  if (!(config.speed_mps >= 0.0) || !std::isfinite(config.speed_mps) ||
      !(config.turn_radius_m > 0.0) || !std::isfinite(config.turn_radius_m) ||
      !std::isfinite(config.base_height_m) || !(config.ground_smoothing_m >= 0.0) ||
      !std::isfinite(config.ground_smoothing_m)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "trajectory: need speed >= 0, turn radius > 0, a finite base height and "
                         "ground smoothing >= 0 (got {}, {}, {}, {})",
                         config.speed_mps, config.turn_radius_m, config.base_height_m,
                         config.ground_smoothing_m);
  }
  std::vector<Eigen::Vector2d> dir(n);
  std::vector<double> len(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!waypoints_world[i].allFinite()) {
      return Status::Error(StatusCode::kInvalidArgument, "trajectory: waypoint {} is not finite", i);
    }
    const Eigen::Vector2d delta = waypoints_world[(i + 1) % n] - waypoints_world[i];
    len[i] = delta.norm();
    if (len[i] < 0.01) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "trajectory: waypoints {} and {} are closer than 1 cm", i, (i + 1) % n);
    }
    dir[i] = delta / len[i];
  }
  // Corner i sits at waypoint i, between segment i - 1 and segment i.
  std::vector<double> turn(n);
  std::vector<double> cut(n);
  std::vector<double> radius(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = dir[(i + n - 1) % n];
    const Eigen::Vector2d& b = dir[i];
    const double theta = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
    if (std::fabs(theta) > 179.0 * kPi / 180.0) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "trajectory: the path reverses at waypoint {} (turn of {:.1f} deg); "
                           "reversals are not supported",
                           i, theta * 180.0 / kPi);
    }
    turn[i] = theta;
    if (std::fabs(theta) < 1e-9) {
      cut[i] = 0.0;
      radius[i] = 0.0;
      continue;
    }
    const double tan_half = std::tan(0.5 * std::fabs(theta));
    const double max_cut = 0.5 * std::min(len[(i + n - 1) % n], len[i]);
    cut[i] = std::min(config.turn_radius_m * tan_half, max_cut);
    radius[i] = cut[i] / tan_half;
  }

  Trajectory t;
  t.config_ = config;
  if (config.ground_smoothing_m > 0.0 && !ground.empty()) {
    VOXTRAV_RETURN_IF_ERROR(SmoothGround(ground, config.ground_smoothing_m, &t.ground_));
  } else {
    t.ground_ = ground;
  }
  double s = 0.0;
  double heading = std::atan2(dir[0].y(), dir[0].x());
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t next = (i + 1) % n;
    Piece line;
    line.s0 = s;
    line.length = std::max(0.0, len[i] - cut[i] - cut[next]);
    line.p0 = waypoints_world[i] + dir[i] * cut[i];
    line.heading0 = heading;
    line.curvature = 0.0;
    if (line.length > 0.0) {
      t.pieces_.push_back(line);
      s += line.length;
    }
    if (radius[next] > 0.0) {
      Piece arc;
      arc.s0 = s;
      arc.length = radius[next] * std::fabs(turn[next]);
      arc.p0 = waypoints_world[next] - dir[i] * cut[next];
      arc.heading0 = heading;
      arc.curvature = (turn[next] > 0.0 ? 1.0 : -1.0) / radius[next];
      t.pieces_.push_back(arc);
      s += arc.length;
    }
    heading += turn[next];
  }
  t.length_ = s;
  if (t.pieces_.empty() || !(s > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "trajectory: the path has zero length");
  }
  *out = std::move(t);
  return Status::Ok();
}

double Trajectory::period() const noexcept {
  return config_.speed_mps > 0.0 ? length_ / config_.speed_mps
                                 : std::numeric_limits<double>::infinity();
}

Trajectory::State Trajectory::Evaluate(double t_seconds) const noexcept {
  if (pieces_.empty()) return {Eigen::Vector2d::Zero(), 0.0, 0.0};
  double s = std::fmod(config_.speed_mps * t_seconds, length_);
  if (!(s >= 0.0)) s = std::isfinite(s) ? s + length_ : 0.0;
  if (s >= length_) s = 0.0;
  const auto it = std::upper_bound(pieces_.begin(), pieces_.end(), s,
                                   [](double v, const Piece& p) { return v < p.s0; });
  const Piece& p = it == pieces_.begin() ? pieces_.front() : *(it - 1);
  const double u = std::min(std::max(s - p.s0, 0.0), p.length);
  State st;
  if (p.curvature == 0.0) {
    st.xy = p.p0 + u * Eigen::Vector2d(std::cos(p.heading0), std::sin(p.heading0));
    st.heading = p.heading0;
  } else {
    const double k = p.curvature;
    const double h = p.heading0 + k * u;
    st.xy = p.p0 + Eigen::Vector2d((std::sin(h) - std::sin(p.heading0)) / k,
                                   (std::cos(p.heading0) - std::cos(h)) / k);
    st.heading = h;
  }
  st.curvature = p.curvature;
  return st;
}

Eigen::Isometry3d Trajectory::T_world_base(double t_seconds) const noexcept {
  const State st = Evaluate(t_seconds);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(st.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(st.xy.x(), st.xy.y(),
                                    ground_.HeightAt(st.xy.x(), st.xy.y()) + config_.base_height_m);
  return T;
}

Eigen::Vector3d Trajectory::LinearVelocityWorld(double t_seconds) const noexcept {
  const State st = Evaluate(t_seconds);
  const double v = config_.speed_mps;
  const Eigen::Vector2d fwd(std::cos(st.heading), std::sin(st.heading));
  const Eigen::Vector2d grad = ground_.GradientAt(st.xy.x(), st.xy.y());
  return v * Eigen::Vector3d(fwd.x(), fwd.y(), grad.dot(fwd));
}

Eigen::Vector3d Trajectory::AngularVelocityWorld(double t_seconds) const noexcept {
  const State st = Evaluate(t_seconds);
  return {0.0, 0.0, config_.speed_mps * st.curvature};
}

double Trajectory::Yaw(double t_seconds) const noexcept { return Evaluate(t_seconds).heading; }

}  // namespace voxtrav::sim

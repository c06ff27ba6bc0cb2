#include "voxtrav/sim/labels/kinematic_backend.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace voxtrav::sim::labels {

KinematicEvaluator::KinematicEvaluator(const VoxelGrid& grid, const RobotBodies& robot, const KinematicLimits& limits,
                                       const TrialConfig& config)
    : grid_(grid), limits_(limits), config_(config), base_height_(robot.base_height) {
  for (const Eigen::Vector3d& f : robot.feet) feet_.emplace_back(f.x(), f.y());
}

TrialResult KinematicEvaluator::Run(const StartPose& start, Command command, std::uint64_t seed) const noexcept {
  KinematicLimits l = limits_;
  std::uint64_t rng = seed;
  const double r = l.randomize;
  l.step_up *= 1.0 + UniformRange(&rng, -r, r);
  l.max_drop *= 1.0 + UniformRange(&rng, -r, r);
  l.max_slope *= 1.0 + UniformRange(&rng, -r, r);
  l.body_height *= 1.0 + UniformRange(&rng, -r, r);
  l.body_bottom *= 1.0 + UniformRange(&rng, -r, r);
  l.leg_length *= 1.0 + UniformRange(&rng, -r, r);
  l.footprint_length *= 1.0 + UniformRange(&rng, -r, r);
  l.footprint_width *= 1.0 + UniformRange(&rng, -r, r);
  return RunWith(start, command, l);
}

TrialResult KinematicEvaluator::RunWith(const StartPose& start, Command command, const KinematicLimits& l) const noexcept {
  TrialResult out;
  const VoxelGrid& g = grid_;
  const double res = g.resolution;
  const Eigen::Vector3d s(start.position.x(), start.position.y(), start.yaw);
  const Eigen::Vector3d goal = GoalFor(command, s, config_);
  out.start_xy_yaw = s;
  const double dist = std::hypot(goal.x() - s.x(), goal.y() - s.y());
  const double dyaw = goal.z() - s.z();
  const int steps = std::max({1, static_cast<int>(std::ceil(dist / l.path_step)),
                              static_cast<int>(std::ceil(std::fabs(dyaw) / l.path_yaw_step))});
  double z_ref = start.position.z() - base_height_;
  const double tan_slope = std::tan(std::min(l.max_slope, 1.5));
  auto col = [&](double x, double y, int* ix, int* iy) {
    *ix = static_cast<int>(std::floor((x - g.origin.x()) / res));
    *iy = static_cast<int>(std::floor((y - g.origin.y()) / res));
    return *ix >= 0 && *iy >= 0 && *ix < g.nx && *iy < g.ny;
  };
  auto zi = [&](double z) { return static_cast<int>(std::floor((z - g.origin.z()) / res)); };
  for (int k = 0; k <= steps; ++k) {
    const double a = static_cast<double>(k) / steps;
    const double x = s.x() + a * (goal.x() - s.x());
    const double y = s.y() + a * (goal.y() - s.y());
    const double yaw = s.z() + a * dyaw;
    const double c = std::cos(yaw), sn = std::sin(yaw);
    out.final_xy_yaw = Eigen::Vector3d(x, y, yaw);
    // 1. footholds.
    double fh[8];
    double fx[8], fy[8];
    const std::size_t nf = std::min<std::size_t>(feet_.size(), 8);
    double sum = 0.0;
    for (std::size_t i = 0; i < nf; ++i) {
      fx[i] = x + c * feet_[i].x() - sn * feet_[i].y();
      fy[i] = y + sn * feet_[i].x() + c * feet_[i].y();
      int ix, iy;
      if (!col(fx[i], fy[i], &ix, &iy)) {
        out.outcome = Outcome::kFall;
        return out;
      }
      const int lo = std::max(0, zi(z_ref - l.max_drop));
      const int hi = std::min(g.nz - 2, zi(z_ref + l.step_up));
      int found = -1;
      for (int iz = hi; iz >= lo; --iz) {
        if (g.occupancy[g.Index(ix, iy, iz)] && !g.occupancy[g.Index(ix, iy, iz + 1)]) {
          found = iz;
          break;
        }
      }
      if (found < 0) {
        out.outcome = Outcome::kFall;
        return out;
      }
      fh[i] = g.origin.z() + (found + 1) * res;  // upper bound: the surface lies in the voxel
      sum += fh[i];
    }
    // 2. slope.
    for (std::size_t i = 0; i < nf; ++i) {
      for (std::size_t j = i + 1; j < nf; ++j) {
        const double d = std::hypot(fx[i] - fx[j], fy[i] - fy[j]);
        if (d > 1e-6 && std::fabs(fh[i] - fh[j]) > tan_slope * d + res) {
          out.outcome = Outcome::kTilt;
          return out;
        }
      }
    }
    // 3. terrain following: the mean foothold height, and the plane through the footholds
    //    (least squares, offsets from the base) as the local ground under the zones.
    z_ref = sum / static_cast<double>(nf);
    Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Atz = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < nf; ++i) {
      const Eigen::Vector3d row(1.0, fx[i] - x, fy[i] - y);
      AtA += row * row.transpose();
      Atz += row * fh[i];
    }
    Eigen::Vector3d plane(z_ref, 0.0, 0.0);
    if (std::fabs(AtA.determinant()) > 1e-9) plane = AtA.ldlt().solve(Atz);
    // 4. legs' and body's zones, each column measured from the local ground plane.
    auto blocked = [&](double length, double z_lo, double z_hi) {
      if (z_lo >= z_hi) return false;
      const int nl = std::max(1, static_cast<int>(std::ceil(length / res)));
      const int nw = std::max(1, static_cast<int>(std::ceil(l.footprint_width / res)));
      for (int u = 0; u <= nl; ++u) {
        const double bx = -0.5 * length + length * u / nl;
        for (int v = 0; v <= nw; ++v) {
          const double by = -0.5 * l.footprint_width + l.footprint_width * v / nw;
          const double ox = c * bx - sn * by, oy = sn * bx + c * by;
          int ix, iy;
          if (!col(x + ox, y + oy, &ix, &iy)) continue;
          const double z_local = plane[0] + plane[1] * ox + plane[2] * oy;
          const int z0 = std::max(0, zi(z_local + z_lo) + 1);
          const int z1 = std::min(g.nz - 1, zi(z_local + z_hi));
          for (int iz = z0; iz <= z1; ++iz) {
            if (g.occupancy[g.Index(ix, iy, iz)]) return true;
          }
        }
      }
      return false;
    };
    if (blocked(l.leg_length, l.step_up, l.body_bottom) ||
        blocked(l.footprint_length, std::max(l.step_up, l.body_bottom), l.body_height)) {
      out.outcome = Outcome::kCollision;
      return out;
    }
  }
  out.outcome = Outcome::kSuccess;
  out.time = dist / 0.5 + std::fabs(dyaw) / 0.8;
  return out;
}

}  // namespace voxtrav::sim::labels

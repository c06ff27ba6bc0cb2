// Helpers shared by the sim_pipeline tests: poses, random rays, a closed box room with an analytic
// description of its inner surfaces, and comparison of two ray-cast results.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

#include "voxtrav/sim/heightfield.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim::test {

inline constexpr double kPi = 3.14159265358979323846;

// T_world_prim from a translation and intrinsic Z-Y-X (yaw, pitch, roll) angles in radians.
inline Eigen::Isometry3d Pose(double x, double y, double z, double yaw = 0.0, double pitch = 0.0,
                              double roll = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

inline Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d v(n(rng), n(rng), n(rng));
    const double len = v.norm();
    if (len > 1e-6) return v / len;
  }
}

inline Eigen::Isometry3d RandomPose(std::mt19937_64& rng, double half_extent) {
  std::uniform_real_distribution<double> pos(-half_extent, half_extent);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  return Pose(pos(rng), pos(rng), pos(rng), ang(rng), ang(rng), ang(rng));
}

// A closed room: flat heightfield floor at z = 0 over [-hx - 1, hx + 1] x [-hy - 1, hy + 1], four
// walls and a ceiling (boxes, 0.2 m thick) whose inner faces are x = +-hx, y = +-hy, z = h.
struct Room {
  double hx = 0.0;
  double hy = 0.0;
  double h = 0.0;

  // Distance from a world point to the nearest inner surface of the room (negative values never:
  // absolute distances to the six planes, restricted to the inside of the room).
  double SurfaceDistance(const Eigen::Vector3d& p) const {
    const double inside = std::max({p.x() - hx, -hx - p.x(), p.y() - hy, -hy - p.y(), p.z() - h,
                                    -p.z(), 0.0});
    const double on = std::min({std::fabs(p.x() - hx), std::fabs(p.x() + hx),
                                std::fabs(p.y() - hy), std::fabs(p.y() + hy),
                                std::fabs(p.z() - h), std::fabs(p.z())});
    return std::max(inside, on);
  }
};

inline Room MakeRoom(double hx, double hy, double h, Scene* scene) {
  Heightfield floor;
  EXPECT_TRUE(Heightfield::Sample(-hx - 1.0, -hy - 1.0, hx + 1.0, hy + 1.0, 0.5,
                                  [](double, double) { return 0.0; }, &floor)
                  .ok());
  EXPECT_TRUE(scene->SetGround(std::move(floor)).ok());
  const double t = 0.2;
  EXPECT_TRUE(scene->AddBox(Pose(hx + 0.5 * t, 0, 0.5 * h), {t, 2 * hy + 2 * t, h + 0.1}).ok());
  EXPECT_TRUE(scene->AddBox(Pose(-hx - 0.5 * t, 0, 0.5 * h), {t, 2 * hy + 2 * t, h + 0.1}).ok());
  EXPECT_TRUE(scene->AddBox(Pose(0, hy + 0.5 * t, 0.5 * h), {2 * hx, t, h + 0.1}).ok());
  EXPECT_TRUE(scene->AddBox(Pose(0, -hy - 0.5 * t, 0.5 * h), {2 * hx, t, h + 0.1}).ok());
  EXPECT_TRUE(scene->AddBox(Pose(0, 0, h + 0.5 * t), {2 * hx + 2 * t, 2 * hy + 2 * t, t}).ok());
  EXPECT_TRUE(scene->Build().ok());
  return Room{hx, hy, h};
}

// Compares a BVH ray-cast result with the brute-force one; returns a description of the first
// difference, or an empty string when they agree.
inline std::string CompareHits(bool hit_a, const Hit& a, bool hit_b, const Hit& b) {
  if (hit_a != hit_b) return hit_a ? "bvh hit, brute force missed" : "bvh missed, brute force hit";
  if (!hit_a) return {};
  if (std::fabs(a.distance - b.distance) > 1e-6) {
    return "distance " + std::to_string(a.distance) + " vs " + std::to_string(b.distance);
  }
  if (a.object != b.object) {
    return "object " + std::to_string(a.object) + " vs " + std::to_string(b.object) +
           " at distance " + std::to_string(a.distance);
  }
  if ((a.normal - b.normal).norm() > 1e-6) return "normal differs";
  if ((a.point - b.point).norm() > 1e-6) return "point differs";
  return {};
}

}  // namespace voxtrav::sim::test

// Trajectory: a robot base walking a closed loop of waypoints at constant speed.
//
// Path: the waypoints (world x, y in metres) form a closed polyline (the last waypoint connects
// back to the first). Every corner is rounded with a circular arc of radius `turn_radius_m`
// (smaller where the adjacent segments are too short), so the base position is C1-continuous
// and the yaw is exactly tangent to the path and continuous; the yaw rate is 0 on straight
// segments and speed / radius on arcs.
//
// Pose: T_world_base(t) maps points from the base frame (x forward, y left, z up; origin at the
// base centre) to the world frame. The base stays level (no roll / pitch); its height is
//   z = G.HeightAt(x, y) + base_height_m,
// where G is the ground as given, or, with ground_smoothing_m = sigma > 0, a copy of it low-passed
// with a Gaussian of standard deviation sigma (metres): the base then follows the terrain's shape
// at the scale of the robot's footprint (smooth over step edges) instead of every vertex. The
// vertical velocity uses the gradient of the same G.
// The arc length travelled is s = speed * t, wrapped into [0, loop length), so the motion repeats
// with period loop_length() / speed. speed == 0 gives a static base at the start of the path.
//
// Time: t is in seconds (any real value; negative times wrap as well). All queries are
// deterministic pure functions of t.
//
// Ownership: owns a copy of the ground heightfield (smoothed, when configured). Thread-safety:
// const calls may run concurrently. Create() allocates; the queries do not allocate and run
// bounded loops.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/heightfield.hpp"

namespace voxtrav::sim {

struct TrajectoryConfig {
  double speed_mps = 1.0;       // along the path, m/s (>= 0)
  double base_height_m = 0.5;   // base origin above the ground, m
  double turn_radius_m = 1.0;   // corner rounding radius, m (> 0)
  // Gaussian low-pass (standard deviation, m, >= 0) of the ground the base height follows;
  // 0: the ground as given. Applied once in Create() on the ground's own grid.
  double ground_smoothing_m = 0.0;
};

class Trajectory {
 public:
  Trajectory() = default;

  // Needs >= 2 waypoints, consecutive ones (cyclically) at least 1 cm apart, finite values.
  // `ground` may be empty (flat ground at z = 0). ground_smoothing_m may span at most 500 grid
  // spacings (3 sigma).
  static Status Create(const std::vector<Eigen::Vector2d>& waypoints_world,
                       const Heightfield& ground, const TrajectoryConfig& config, Trajectory* out);

  // Pose of the base at time t (seconds).
  Eigen::Isometry3d T_world_base(double t_seconds) const noexcept;
  // Velocity of the base origin in the world frame, m/s (includes the vertical component from the
  // ground slope).
  Eigen::Vector3d LinearVelocityWorld(double t_seconds) const noexcept;
  // Angular velocity of the base in the world frame, rad/s (only a z component: the yaw rate).
  Eigen::Vector3d AngularVelocityWorld(double t_seconds) const noexcept;
  // Yaw of the base (rotation about world z, radians, unwrapped within one loop).
  double Yaw(double t_seconds) const noexcept;

  double loop_length() const noexcept { return length_; }  // metres
  // Seconds per loop; +inf for a static trajectory.
  double period() const noexcept;
  const TrajectoryConfig& config() const noexcept { return config_; }
  // The ground the base height follows (the smoothed copy when ground_smoothing_m > 0).
  const Heightfield& height_reference() const noexcept { return ground_; }

 private:
  // One piece of the rounded path: a straight segment (curvature 0) or a circular arc.
  struct Piece {
    double s0 = 0.0;       // arc length at the start of the piece, m
    double length = 0.0;   // m
    Eigen::Vector2d p0 = Eigen::Vector2d::Zero();  // start point (world xy)
    double heading0 = 0.0;   // heading at the start, rad
    double curvature = 0.0;  // signed, 1/m (+ turns left)
  };
  struct State {
    Eigen::Vector2d xy;
    double heading;
    double curvature;
  };
  State Evaluate(double t_seconds) const noexcept;

  std::vector<Piece> pieces_;
  double length_ = 0.0;
  TrajectoryConfig config_;
  Heightfield ground_;
};

}  // namespace voxtrav::sim

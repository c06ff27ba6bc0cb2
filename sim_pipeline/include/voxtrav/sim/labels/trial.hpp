// Traversal trials: what one trial asks (start pose, motion command) and what it reports, shared by
// both evaluator backends (mujoco: physics with the real policy; kinematic: geometric checks).
//
// Frames: T_world_base is the robot base pose in the world frame (x forward, y left, z up; metres,
// radians). A start pose is given by the base position and yaw / pitch / roll (ZYX, world frame).
// Motion commands are offsets of the goal from the pose the robot stands in after the standing
// check, expressed in that pose's yaw frame (pitch and roll ignored).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>

namespace voxtrav::sim::labels {

// The six motion commands of the paper, in the order every label array uses.
enum class Command : std::uint8_t { kForward = 0, kBackward, kLeft, kRight, kYawLeft, kYawRight };
inline constexpr int kNumCommands = 6;
const char* CommandName(Command c) noexcept;

struct StartPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // base origin, world frame, metres
  double yaw = 0.0;    // rad, heading about world z
  double pitch = 0.0;  // rad, aligned to the local terrain
  double roll = 0.0;   // rad
  Eigen::Quaterniond Orientation() const noexcept {
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  }
};

// Parameters of one trial family; defaults are the (and the paper's) values.
struct TrialConfig {
  double stand_time = 2.0;     // s, standing check with a zero command
  double time_limit = 4.0;     // s, for reaching the goal
  double linear_offset = 0.4;  // m, forward / backward / left / right goals
  double yaw_offset = M_PI / 4.0;  // rad, yaw goals
  double position_tolerance = 0.1;  // m, goal reached
  double yaw_tolerance = 10.0 * M_PI / 180.0;  // rad
  double tilt_limit = 0.8;      // rad, base z axis away from world z
  double min_base_height = 0.2;  // m, base above the mean foot height; lower counts as fallen
  double mass_delta = 5.0;      // kg, base mass randomized uniformly within +-mass_delta
  double friction_min = 0.4;    // foot / terrain sliding friction, uniform
  double friction_max = 1.2;
  bool randomize = true;        // false: nominal mass and friction 0.8
  // Velocity command that follows the remaining offset (see mujoco_backend.hpp).
  double max_speed = 0.5;       // m/s
  double min_speed = 0.2;       // m/s, while the goal is farther than half the tolerance
  double speed_gain = 1.5;      // 1/s
  double max_yaw_rate = 0.8;    // rad/s
  double min_yaw_rate = 0.3;    // rad/s
  double yaw_gain = 2.0;        // 1/s
  // MuJoCo scene crop: objects and ground within crop_radius of a crop centre snapped to a grid of
  // crop_cell, so the compiled scene is a pure function of the start position (determinism).
  double crop_radius = 5.0;     // m
  double crop_cell = 2.0;       // m
};

enum class Outcome : std::uint8_t {
  kSuccess = 0,
  kTimeout,      // goal not reached within time_limit
  kCollision,    // base, thigh or shank touched the terrain
  kTilt,         // base tilt beyond tilt_limit
  kFall,         // base too low above the feet
  kUnstable,     // the physics diverged
  kStandFailed,  // the standing check failed (no command was run)
};
const char* OutcomeName(Outcome o) noexcept;

struct TrialResult {
  Outcome outcome = Outcome::kTimeout;
  double time = 0.0;            // s from command start to the decision
  double position_error = 0.0;  // m, at the decision
  double yaw_error = 0.0;       // rad, at the decision
  Eigen::Vector3d start_xy_yaw = Eigen::Vector3d::Zero();  // base x, y (m), yaw (rad) at command start
  Eigen::Vector3d final_xy_yaw = Eigen::Vector3d::Zero();  // at the decision
  int contact_body = -1;  // kCollision: backend's id of the robot body that touched the terrain
};

// Goal in the world frame for a command from the standing pose (x, y, yaw).
inline Eigen::Vector3d GoalFor(Command c, const Eigen::Vector3d& xy_yaw, const TrialConfig& cfg) {
  double dx = 0.0, dy = 0.0, dyaw = 0.0;
  switch (c) {
    case Command::kForward: dx = cfg.linear_offset; break;
    case Command::kBackward: dx = -cfg.linear_offset; break;
    case Command::kLeft: dy = cfg.linear_offset; break;
    case Command::kRight: dy = -cfg.linear_offset; break;
    case Command::kYawLeft: dyaw = cfg.yaw_offset; break;
    case Command::kYawRight: dyaw = -cfg.yaw_offset; break;
  }
  const double c0 = std::cos(xy_yaw.z()), s0 = std::sin(xy_yaw.z());
  return {xy_yaw.x() + c0 * dx - s0 * dy, xy_yaw.y() + s0 * dx + c0 * dy, xy_yaw.z() + dyaw};
}

inline double WrapAngle(double a) noexcept {
  return std::atan2(std::sin(a), std::cos(a));
}

}  // namespace voxtrav::sim::labels

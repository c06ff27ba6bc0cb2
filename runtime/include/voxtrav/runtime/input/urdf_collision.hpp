// A URDF link's collision geometry, read from urdfdom's model: the one reader of <collision>
// elements, shared by the runtime's RobotModel (robot_model.hpp: the self filter) and the
// simulator's robot bodies (sim/labels/start_poses.hpp: start poses and labelling).
//
// Size convention (URDF's own, the one place it is defined):
//   box       size = full extents along the collision frame's x, y, z (<box size="x y z">)
//   cylinder  size = (radius, length, 0); the axis is the collision frame's z
//   sphere    size = (radius, 0, 0)
//   mesh      size = 0 (the mesh is not read; RobotModel skips meshes, the simulator refuses them)
// Metres. What each consumer makes of it: RobotModel halves and pads it (CollisionBody::half_size),
// the simulator's Primitive takes it as it is (sim/scene.hpp).
// Frames: T_link_collision maps collision-frame points into the link frame (<collision><origin>).
//
// Allocation: ReadUrdfCollisions appends to a vector (allocates); UrdfPoseToIsometry does not.
// Neither throws beyond std::bad_alloc. Thread-safety: plain functions on the caller's objects.
// Needs urdfdom's headers only where the urdf types are defined (the caller parsed the model).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace urdf {
class Link;
class Pose;
}  // namespace urdf

namespace voxtrav::input {

struct UrdfCollision {
  enum class Kind : std::uint8_t { kBox, kCylinder, kSphere, kMesh } kind = Kind::kSphere;
  Eigen::Isometry3d T_link_collision = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // see the convention above
};

// *T = the URDF pose (translation, rotation with its quaternion normalised). False (*T untouched)
// when the translation or the quaternion is not finite or the quaternion is zero.
[[nodiscard]] bool UrdfPoseToIsometry(const urdf::Pose& pose, Eigen::Isometry3d* T) noexcept;

// Appends the collision elements of `link` (its collision_array, or its single <collision> when
// the array is empty), in URDF order, skipping elements without geometry. kInvalidArgument
// "urdf <source>: link '<name>': non-finite collision origin" for an origin UrdfPoseToIsometry
// refuses (elements before it stay appended). Allocates.
[[nodiscard]] Status ReadUrdfCollisions(const urdf::Link& link, const std::string& source,
                                        std::vector<UrdfCollision>* out);

}  // namespace voxtrav::input

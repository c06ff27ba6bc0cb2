// Start poses for traversal trials: support voxels, 36 headings each, base aligned to the local
// terrain, and a spawn check with the robot's collision bodies read from its URDF (urdfdom).
//
// Theory of operation
//   Support voxel: an occupied voxel whose `free_above` voxels straight above are free.
//   For each (support voxel, heading) the robot is placed in its nominal stance (URDF default
//   joint angles): the four feet's nominal (x, y) in the base frame are rotated by the heading
//   and placed around the voxel centre; the terrain height under each foot comes from a downward
//   ray cast into the scene (starting `step_search` above the support voxel's top); a plane fitted
//   through the four foot points gives pitch and roll; the base origin sits base_height above the
//   plane at the voxel centre. The pose is rejected if a foot finds no ground within reach, the
//   plane is tilted beyond max_tilt, or a foot deviates from the plane by more than max_foot_dev;
//   then the spawn check samples points on every non-foot collision body (spacing <= 3 cm) and
//   rejects the pose if any lies within `margin` of a terrain primitive or below the ground.
//
// Frames: T_base_prim is a collision body in the base frame (x forward, y left, z up);
// T_world_base from StartPose. Metres, radians.
// Allocation: everything allocates (set-up); SpawnCollides() does not and is thread-safe.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/labels/terrain.hpp"
#include "voxtrav/sim/labels/trial.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim::labels {

struct RobotBodies {
  std::vector<Primitive> bodies;          // T_base_prim in Primitive::T_world_prim, nominal stance
  std::vector<std::string> links;         // link of each body
  std::vector<std::uint8_t> is_foot;      // 1 for foot bodies (allowed to touch the ground)
  std::vector<Eigen::Vector3d> feet;      // sole points (lowest point of each foot), base frame
  double base_height = 0.0;               // base origin above the soles, metres
  std::vector<std::vector<Eigen::Vector3d>> samples;  // per body, points in the base frame
  std::vector<Eigen::Vector3d> centres;  // per body, centre of its bounding sphere (base frame)
  std::vector<double> radii;             // per body, radius enclosing all its samples
};

// Largest |gradient| of the ground (for the spawn check's conservative skip); 0 without ground.
double GroundMaxGradient(const Heightfield& ground) noexcept;

// Reads the URDF with urdfdom and runs forward kinematics from `base_link` with the given joint
// angles (joints not listed stay at 0). Foot bodies: links whose name ends in `foot_suffix`.
Status LoadRobotBodies(const std::string& urdf_path, const std::vector<std::string>& joints,
                       const std::vector<double>& angles, RobotBodies* out,
                       const std::string& base_link = "base", const std::string& foot_suffix = "_FOOT");

struct StartPoseOptions {
  int headings = 36;            // evenly spaced yaw angles from 0
  int free_above = 1;           // free voxels above a support voxel
  int stride = 1;               // keep every stride-th support voxel in x and y (subsampling)
  double fraction = 1.0;        // then keep this random fraction (deterministic from seed)
  std::uint64_t seed = 0;
  double step_search = 0.5;     // m above the support top where foot rays start
  double max_drop = 1.0;        // m below the support top a foot may reach
  double max_tilt = 0.6;        // rad
  double max_foot_dev = 0.15;   // m, foot off the fitted plane
  double margin = 0.02;         // m, spawn check inflation
  double z_min = -1e300;        // support voxels above this (e.g. skip floating undersides)
  // Upper bound of the ground's |gradient| (GroundMaxGradient); < 0: unknown, every sample of
  // every body is checked against the ground. With a bound, bodies whose bounding sphere is
  // provably clear of the ground and of a primitive skip their samples (same verdict, faster).
  double ground_gradient = -1.0;
};

struct SupportVoxel {
  int ix = 0, iy = 0, iz = 0;
};

// Support voxels in x-major order per z-column scan (deterministic), after subsampling.
std::vector<SupportVoxel> FindSupportVoxels(const VoxelGrid& grid, const StartPoseOptions& options);

// Places one pose; false (and the reason) when rejected. `scene` is the ray-cast scene of `terrain`.
enum class PoseReject : std::uint8_t { kNone, kNoGround, kTilt, kUneven, kSpawnCollision };
const char* PoseRejectName(PoseReject r) noexcept;
PoseReject PlacePose(const TerrainScene& terrain, const Scene& scene, const RobotBodies& robot,
                     const Eigen::Vector3d& support_top, double yaw, const StartPoseOptions& options,
                     StartPose* out) noexcept;

// True if any sample of a non-foot body at T_world_base lies within `margin` of a terrain
// primitive or below the ground.
bool SpawnCollides(const TerrainScene& terrain, const RobotBodies& robot, const Eigen::Isometry3d& T_world_base,
                   double margin, double ground_gradient = -1.0) noexcept;

}  // namespace voxtrav::sim::labels

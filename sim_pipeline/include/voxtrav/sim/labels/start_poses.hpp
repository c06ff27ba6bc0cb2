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
#include "voxtrav/sim/labels/trial.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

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
// angles (joints not listed stay at 0). Collision elements are read by the runtime's
// input::ReadUrdfCollisions (runtime/input/urdf_collision.hpp, which defines the size convention;
// Primitive sizes are URDF sizes as they are); a mesh body is kUnsupported, a non-finite origin
// kInvalidArgument. Foot bodies: links whose name ends in `foot_suffix`.
Status LoadRobotBodies(const std::string& urdf_path, const std::vector<std::string>& joints,
                       const std::vector<double>& angles, RobotBodies* out,
                       const std::string& base_link = "base", const std::string& foot_suffix = "_FOOT");

struct StartPoseOptions {
  int headings = 36;            // evenly spaced yaw angles from 0
  int free_above = 1;           // free voxels above a support voxel
  int stride = 1;               // keep every stride-th support voxel in x and y (subsampling)
  double fraction = 1.0;        // then keep this random fraction (deterministic from seed)
  std::uint64_t seed = 0;
  double step_search = 0.5;     // m above the support top where foot rays start (lower under an
                                // overhead surface: they start below the first one over the top)
  double max_drop = 1.0;        // m below the support top a foot may reach
  double max_tilt = 0.6;        // rad
  double max_foot_dev = 0.15;   // m, foot off the fitted plane
  double margin = 0.02;         // m, spawn check inflation
  double z_min = -1e300;        // support voxels (centres, m) above this (e.g. skip floating undersides)
  double z_max = 1e300;         // and below this (e.g. skip the tops of a scanned ceiling, unknown space)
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

// Start poses on an occupancy grid alone (OctoMaps, meshes, saved grids): PlacePose with the
// scene's ray casts and primitives replaced by the voxels. Same options, same plane fit, same
// reject reasons.
//   Foot height: in the voxel column under the foot, the top of the highest occupied voxel whose
//   top lies in [support_top - max_drop, min(support_top + step_search, c)], c the bottom of the
//   first occupied voxel over the support voxel in its own column (none, or the foot outside
//   the grid: no_ground). A foot inside a wall therefore lands at the top of that window and the
//   pose is rejected as tilt / uneven. Voxel tops are upper bounds of the surface (it lies
//   somewhere in the voxel), as in the kinematic backend, so base heights are up to one voxel
//   above PlacePose's on the same terrain.
//   Spawn check: a sample of a non-foot body collides when its Euclidean distance to the closed
//   cube of an occupied voxel is below `margin`, except for ground voxels: those whose top lies
//   within one voxel (along the base's z axis) above the pose's sole plane. At the grid's
//   resolution they cannot be told from the surface the feet stand on (the surface lies
//   somewhere in each voxel, so on a slope the neighbour of a foot's column is often one voxel
//   higher and would touch the shank, 4 cm above the sole); the kinematic backend likewise
//   ignores what lies below step_up. The solid under a voxelized ground surface is free in the
//   grid, so "below the ground" is caught where a body crosses a surface voxel more than one
//   voxel above the sole plane (samples are <= 3 cm apart on each body's surface).
//   Broad phase: a per-column running count of occupied voxels; a body whose bounding sphere,
//   inflated by margin, boxes no occupied voxel skips its samples (same verdict, faster).
// Frames and units: world frame = the grid's frame, metres, radians.
// Ownership and allocation: keeps a reference to `grid` (must outlive the placer); the
// constructor allocates 4 bytes per voxel; Place / SpawnCollides / FootHeight allocate nothing,
// are const and thread-safe.
class GridPlacer {
 public:
  explicit GridPlacer(const VoxelGrid& grid);
  PoseReject Place(const RobotBodies& robot, const Eigen::Vector3d& support_top, double yaw,
                   const StartPoseOptions& options, StartPose* out) const noexcept;
  bool SpawnCollides(const RobotBodies& robot, const Eigen::Isometry3d& T_world_base, double margin) const noexcept;
  // Foot height at (x, y) searched in [z_lo, z_hi] as described above; false if none.
  bool FootHeight(double x, double y, double z_lo, double z_hi, double* z) const noexcept;

 private:
  // True if an occupied voxel intersects the world box [lo, hi].
  bool AnyOccupied(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const noexcept;
  // True if p lies within margin of an occupied voxel that is not ground (see the class comment).
  bool NearOccupied(const Eigen::Vector3d& p, double margin, const Eigen::Isometry3d& T_base_world,
                    double sole_z) const noexcept;

  const VoxelGrid& grid_;
  // Column (iy * nx + ix), entry iz in 0..nz: occupied voxels of that column below iz.
  std::vector<std::uint32_t> below_;
};

}  // namespace voxtrav::sim::labels

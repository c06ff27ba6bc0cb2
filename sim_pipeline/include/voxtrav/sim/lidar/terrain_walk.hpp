// A generated training terrain to walk the simulated robot through (voxtrav-lidar-sim --terrain).
//
// The terrain is the labelling pipeline's own: labels::GenerateTerrain (Perlin heightfield ground,
// smooth or stepped, plus the procedural object library) for the given config and seed. On it:
//  - a closed walking loop: n_waypoints corners at angles 2 pi i / n (+- jitter) around the
//    patch centre, at radii drawn from [0.7, 1] x (half the smaller patch edge - loop_margin_m),
//    rounded by the trajectory's turn radius; so the base stays loop_margin_m inside the patch
//    (and the robot's 8 x 8 m map window mostly over generated terrain);
//  - a cleared corridor: every object with a primitive whose world bounds come within
//    corridor_half_width_m (horizontally) of the rounded path and whose lowest point is less than
//    headroom_m above the ground there is removed, whole, from the terrain (overhangs higher than
//    that stay), so the ground under the base is the heightfield and nothing blocks the walk;
//  - the trajectory: walking speed, the base at base_height_m above the ground smoothed over the
//    robot's footprint (TrajectoryConfig::ground_smoothing_m), level.
//
// Frames and units: world frame = the odometry frame `odom` published by voxtrav-lidar-sim,
// metres, +z up, the patch centred on the origin.
//
// Determinism: a pure function of (config, seed): the generator's own SplitMix64 streams (the path
// draws from MixSeed(seed, kPathStream)), no std:: distributions, bit-identical on every platform.
//
// Allocation: set-up code, allocates; nothing here runs on a real-time path.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"
#include "voxtrav/sim/scene.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim {

struct TerrainWalkConfig {
  // The generator's configuration; defaults as voxtrav-sim terrain except a 24 m patch.
  labels::TerrainConfig terrain = [] {
    labels::TerrainConfig c;
    c.size_x = 24.0;
    c.size_y = 24.0;
    return c;
  }();
  double loop_margin_m = 4.0;          // path corners stay this far inside the patch edges
  int n_waypoints = 8;                 // corners of the loop (>= 3)
  double corridor_half_width_m = 0.8;  // objects cleared this far either side of the path
  double headroom_m = 1.2;             // objects starting higher above the ground stay
  // Walking speed 0.5 m/s, ANYmal's nominal standing height 0.5 m above the smoothed ground,
  // 1.5 m corner radius, ground smoothed with sigma 0.3 m (about the footprint's half length).
  TrajectoryConfig trajectory = [] {
    TrajectoryConfig c;
    c.speed_mps = 0.5;
    c.base_height_m = 0.5;
    c.turn_radius_m = 1.5;
    c.ground_smoothing_m = 0.3;
    return c;
  }();
};

struct TerrainWalk {
  labels::TerrainScene terrain;        // generated, with the corridor's objects removed
  Scene scene;                         // terrain.BuildRaycastScene(), built
  std::vector<Eigen::Vector2d> path;   // the loop's waypoints (world x, y), before rounding
  Trajectory trajectory;               // over terrain.ground with config.trajectory
  std::size_t objects_generated = 0;   // by GenerateTerrain
  std::size_t objects_removed = 0;     // from the corridor
};

// The path's SplitMix64 stream id (MixSeed(seed, kPathStream)); the generator uses 1, 2 and
// 1000 + i.
inline constexpr std::uint64_t kPathStream = 0x7A1C;

// Generates the terrain for `seed`, the loop, clears the corridor and builds scene and trajectory.
// Fails with kInvalidArgument on an out-of-range config, e.g. a patch too small for a loop at least
// 2 m in radius inside the margin.
Status MakeTerrainWalk(const TerrainWalkConfig& config, std::uint64_t seed, TerrainWalk* out);

}  // namespace voxtrav::sim

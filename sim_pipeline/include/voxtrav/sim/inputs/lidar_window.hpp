// Sensor-realistic training inputs: the window that the robot's own LiDARs and the runtime's
// occupancy map hold when the robot arrives at a start pose, instead of the labelled geometry's
// voxels (issue 17, "sensor-realistic inputs"; sim_pipeline/python/voxtrav_train/crops.py, input
// mode "lidar"). Labels still come from the geometry.
//
// Theory of operation. For a start pose (base position p_world_base, heading yaw) the robot walks
// straight along its heading at approach_speed_mps and reaches the pose at the end of the last of
// `sweeps` 10 Hz sweeps; the base stays level at p_world_base.z. Each sweep, every mount's LiDAR
// (the simulator of voxtrav-lidar-sim, sim/lidar/lidar.hpp: the default two RS-BPearl-like domes,
// range noise, dropouts, the robot's motion during the sweep) is cast into the patch's scene; the
// returns become map rays from the sensor origin at each firing time (exact poses: the daemon
// deskews with odometry, here the poses are known), no-return beams along their direction, and
// both sensors' rays of one sweep are integrated as one scan into a runtime OccupancyMap planned
// with the daemon's map configuration (pipeline::PipelineConfig::Defaults().map unless given), as
// the daemon does. The map starts empty for every pose. Then map::WindowExtractor cuts the window
// at the pose: the occupied cells the network would see, in the runtime's window convention
// (packed i << 16 | j << 8 | k, the order WindowExtractor gives).
//
// Frames and units: world = the scene's frame (the patch, centred on the origin; the label file's
// grid origin is a multiple of the resolution, so map voxels are the label grid's voxels), metres,
// radians about +z.
// Determinism: a pure function of (scene, config, pose, seed): the simulator's noise is a
// counter-based hash, and the map integrates identically on any thread count.
// Allocation and threads: Create allocates (the map, the sweep buffers) and starts the map's
// worker threads; Sample allocates only the output vector. One thread at a time per object.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim {

struct LidarWindowConfig {
  int sweeps = 5;                   // 1 .. 100 sweeps integrated before the window is cut
  double approach_speed_mps = 0.5;  // > 0: how fast the robot walks to the start pose
  std::vector<LidarMount> mounts;   // empty: FrontLidarMount() and BackLidarMount()
  // Unset: the daemon's default map configuration (pipeline::PipelineConfig::Defaults().map).
  std::optional<map::MapConfig> map;
};

class LidarWindowSampler {
 public:
  // Builds the scene's ray-casting structure and plans the map for `config`. kInvalidArgument for
  // a bad count, speed or LiDAR pattern; the map's Plan errors otherwise. Allocates.
  [[nodiscard]] static Status Create(const labels::TerrainScene& scene,
                                     const LidarWindowConfig& config,
                                     std::unique_ptr<LidarWindowSampler>* out);
  ~LidarWindowSampler();
  LidarWindowSampler(const LidarWindowSampler&) = delete;
  LidarWindowSampler& operator=(const LidarWindowSampler&) = delete;

  // The occupied window cells (packed, see above) of a robot arriving at p_world_base with
  // heading `yaw`; `seed` draws the LiDAR noise (a different seed, a different scan of the same
  // place). kInvalidArgument for a non-finite pose. *cells is resized (allocates).
  [[nodiscard]] Status Sample(const Eigen::Vector3d& p_world_base, double yaw, std::uint64_t seed,
                              std::vector<std::uint32_t>* cells);

  // Over the last Sample: rays integrated, of them without return, and the map's dropped bricks
  // (0 unless the map's memory budget is too small for one window's worth of sweeps).
  std::uint64_t last_rays() const noexcept;
  std::uint64_t last_no_return() const noexcept;
  std::uint64_t last_bricks_dropped() const noexcept;

 private:
  struct Impl;
  explicit LidarWindowSampler(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::sim

// The compute stages after scan assembly, usable without DDS (the daemon runs each on its own
// thread; tests drive them in-process):
//   MapStage        Scan -> OccupancyMap::Integrate -> WindowExtractor at the scan's base pose ->
//                   Window (level-0 window cells as kernels::Coord, sorted)
//   InferenceStage  Window -> Network::Run -> RiskFrame (postprocess/risk_frame.hpp): window cells,
//                   their map voxels in the odom frame and the raw risks; then
//                   postprocess/postprocessor.hpp (fusion, islands) and output/risk_encoder.hpp
//                   (the published messages)
//
// Load / Plan / Run: Plan / Load allocate every buffer for the worst case (a full window); Run
// never allocates, locks or throws. Thread-safety: each stage object is used by one thread.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/coords.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/runtime/network/network.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace voxtrav::pipeline {

// One network input: the occupied cells of the window around the base pose of one sweep.
struct Window {
  std::unique_ptr<kernels::Coord[]> coords;  // level-0 window cells (i, j, k), ascending
  std::size_t count = 0;
  double resolution_m = 0.1;
  std::int64_t stamp_ns = 0;         // the sweep's start stamp
  std::int64_t newest_point_ns = 0;  // the sweep's latest point time
  std::int64_t pose_ns = 0;          // time of the base pose below
  Eigen::Vector3d p_odom_base = Eigen::Vector3d::Zero();  // metres, odom
  double yaw = 0.0;                                        // radians about odom +z
  std::int64_t first_receive_ns = 0;  // MonotonicNs (see Scan)
  std::uint64_t map_epoch = 0;        // resets of the map before this window was cut (pipeline.hpp)

  Status Plan();  // allocates map::kWindowCells coordinates
};

class MapStage {
 public:
  // Plans the map (config.map: budget, threads, ...) and the extractor. Allocates.
  Status Plan(const PipelineConfig& config);
  // Integrates `scan` (centre: its base position), then extracts the window at the scan's base
  // pose into *out. Never allocates.
  Status Run(const input::Scan& scan, Window* out) noexcept;
  // Empties the map (every voxel unknown), keeping its storage. Never allocates; O(pool).
  void ClearMap() noexcept { map_.Clear(); }

  const map::OccupancyMap& map() const noexcept { return map_; }
  const map::ScanStats& last_stats() const noexcept { return last_stats_; }

 private:
  map::OccupancyMap map_;
  map::WindowExtractor extractor_;
  map::ScanStats last_stats_;
};

// What identifies the loaded model in logs and diagnostics.
struct ModelIdentity {
  std::string path;
  std::string mode;            // fp32 | int8
  std::string output_meaning;  // total | orientation | motion_direction
  int output_channels = 0;
  std::uint64_t file_size = 0;
  std::string provenance;      // "key=value,..." of the provenance.* metadata ("" if none)
};

class InferenceStage {
 public:
  // Load + Plan: opens and validates the model file, checks that its input window and resolution
  // are the map's (80 x 80 x 40 at map.resolution_m), builds and plans the network. Every failure
  // names the file and the reason. Allocates.
  static Status Load(const PipelineConfig& config, std::unique_ptr<InferenceStage>* out);

  // Most output voxels of one Run: a full window.
  static constexpr std::size_t kMaxOutputVoxels = map::kWindowCells;

  // Plans `frame` for kMaxOutputVoxels voxels of the model's channels. Allocates.
  Status PlanFrame(postprocess::RiskFrame* frame) const;

  // Runs the network on `window` and writes its output into *frame (planned by PlanFrame): cells,
  // map voxels (the window.hpp sampling convention, same rounding as map/window.cpp), raw risks
  // and the window's base pose. Never allocates.
  Status Run(const Window& window, postprocess::RiskFrame* frame) noexcept;

  const ModelIdentity& identity() const noexcept { return identity_; }
  const std::vector<std::string>& channel_names() const noexcept { return channel_names_; }
  const network::Network& network() const noexcept { return *network_; }

 private:
  InferenceStage() = default;

  std::unique_ptr<weights::ModelFile> file_;
  std::unique_ptr<network::Network> network_;
  std::vector<std::string> channel_names_;
  ModelIdentity identity_;
};

}  // namespace voxtrav::pipeline

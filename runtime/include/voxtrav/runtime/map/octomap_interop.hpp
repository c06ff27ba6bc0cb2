// OctoMap interop: import .bt / .ot files into an OccupancyMap, export a region to .bt (for
// octovis), and read OctoMap scan graphs (.graph) as ScanRay scans.
//
// Units and frames: OctoMap coordinates are taken as world-frame metres. An OctoMap key k
// corresponds to the voxel index k - 32768 at the tree's own resolution.
//
// Allocation: every call here allocates (OctoMap trees, file buffers) and is meant for Load or
// offline tools, not for a Run path. Thread-safety: the map must not be used concurrently.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"

namespace voxtrav::map {

struct ImportStats {
  double file_resolution_m = 0.0;
  std::size_t leaves = 0;          // OctoMap leaves read
  std::size_t voxels_written = 0;  // map voxel writes (a voxel may be written by several leaves)
};

// Imports every leaf of an OctoMap file (.bt binary, or .ot full, of an OcTree) into `map`,
// resampled to the map's resolution r by this rule:
//  - a leaf of edge s > r sets every map voxel whose CENTRE lies inside the leaf cube;
//  - a leaf of edge s <= r sets the one map voxel that contains the leaf's centre;
//  - several leaves landing on one voxel combine by maximum log-odds (occupied wins), via
//    OccupancyMap::MergeMaxLogOdds (quantized with floor: the default threshold test is exact).
// Consequently, for s <= r, a map voxel is occupied iff some occupied leaf's centre lies in it.
// Fails with kNotFound / kCorrupt for unreadable files, kUnsupported for a tree type other than
// OcTree, kBudgetExceeded when the map's pool cannot hold the result (the map then holds a part).
Status ImportOctomap(const std::string& path, OccupancyMap* map, ImportStats* stats = nullptr);

// Writes the known voxels of `map` inside the voxel box [lo, hi] (inclusive) to a binary .bt
// file at the map's resolution, each with its log-odds (written as OctoMap's maximum-likelihood
// binary tree: occupied / free). kOutOfRange if the box exceeds OctoMap's key range (|voxel| <
// 32768), kIoError if the file cannot be written. `voxels_written` may be null.
Status ExportOctomapBt(const OccupancyMap& map, const VoxelKey& lo, const VoxelKey& hi,
                       const std::string& path, std::size_t* voxels_written = nullptr);

// One node of a scan graph: its rays in the world frame (origin = the node's pose translation,
// end = pose * point), as OctoMap's insertPointCloud(ScanNode) would insert them.
struct GraphScan {
  float origin[3] = {0.0f, 0.0f, 0.0f};
  std::vector<ScanRay> rays;
};

// Reads an OctoMap .graph file. kNotFound / kCorrupt on failure.
Status ReadScanGraph(const std::string& path, std::vector<GraphScan>* scans);

}  // namespace voxtrav::map

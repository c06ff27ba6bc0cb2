// OctoMap interop (target voxtrav::octomap_interop, links liboctomap; off the robot: the daemon
// does not link it): import .bt / .ot files into an OccupancyMap, export a region to .bt (for
// octovis), and read OctoMap scan graphs (.graph) as ScanRay scans.
//
// Units and frames: OctoMap coordinates are taken as world-frame metres. An OctoMap key k
// corresponds to the voxel index k - 32768 at the tree's own resolution.
//
// Untrusted files: ImportOctomap validates the whole file with octomap_format.hpp (header, id,
// resolution, node count, every tree record, iteratively) before liboctomap's reader sees a byte,
// and then hands that reader a canonical header it wrote itself; liboctomap's reader is recursive
// and checks none of this. ReadScanGraph is not validated that way: use it on trusted files only.
//
// Allocation: every call here allocates (OctoMap trees, file buffers) and is meant for Load or
// offline tools, not for a Run path. Thread-safety: the map must not be used concurrently.
// Never throws: failures, out-of-memory included, are a Status.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/interop/octomap_format.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"

namespace voxtrav::interop {

struct ImportStats {
  double file_resolution_m = 0.0;
  std::size_t nodes = 0;           // tree nodes (the header's size, checked)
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
// The encoding comes from the first line (binary or full header), not from the file name.
// Before liboctomap reads anything the file is refused, with the reason and where useful the byte
// offset, by ValidateOctomap (octomap_format.hpp) under `limits`: kCorrupt for a foreign first
// line, a header without id / size / res / data, a res that is not finite or outside
// [limits.min_resolution_m, limits.max_resolution_m] (1 mm .. 10 m by default, so no coordinate
// or key conversion can overflow), a node count the bytes cannot hold, a truncated tree, nodes
// deeper than 16 levels, a node count other than the header's size; kUnsupported for a tree type
// other than OcTree; kBudgetExceeded for a size above limits.max_nodes or a file larger than
// MaxOctomapFileBytes(limits). kNotFound / kIoError when the file cannot be opened / read,
// kInvalidArgument when `map` is null or not planned; kBudgetExceeded when the map's pool cannot
// hold the result, kOutOfRange for a leaf outside the map's key range (the map then holds a part).
// `stats` may be null; it is written on success only.
Status ImportOctomap(const std::string& path, map::OccupancyMap* map,
                     ImportStats* stats = nullptr, const OctomapLimits& limits = OctomapLimits{});

// The same from a file's bytes in memory (not retained; `bytes` is read only). Reasons start with
// "octomap import"; ImportOctomap adds the path.
Status ImportOctomapFromMemory(std::string_view bytes, map::OccupancyMap* map,
                               ImportStats* stats = nullptr,
                               const OctomapLimits& limits = OctomapLimits{});

// Writes the known voxels of `map` inside the voxel box [lo, hi] (inclusive) to a binary .bt
// file at the map's resolution, each with its log-odds (written as OctoMap's maximum-likelihood
// binary tree: occupied / free). kOutOfRange if the box exceeds OctoMap's key range (|voxel| <
// 32768), kIoError if the file cannot be written. `voxels_written` may be null.
Status ExportOctomapBt(const map::OccupancyMap& map, const map::VoxelKey& lo,
                       const map::VoxelKey& hi, const std::string& path,
                       std::size_t* voxels_written = nullptr);

// One node of a scan graph: its rays in the world frame (origin = the node's pose translation,
// end = pose * point), as OctoMap's insertPointCloud(ScanNode) would insert them.
struct GraphScan {
  float origin[3] = {0.0f, 0.0f, 0.0f};
  std::vector<map::ScanRay> rays;
};

// Reads an OctoMap .graph file. kNotFound / kCorrupt on failure.
Status ReadScanGraph(const std::string& path, std::vector<GraphScan>* scans);

}  // namespace voxtrav::interop

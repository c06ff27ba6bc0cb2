// Snapshots of the daemon's state for its save_map service, and the files written from them.
//
//   MapSnapshot   every known voxel of the OccupancyMap as two bitmasks per 8x8x8 brick (known,
//                 occupied by the map's occupancy threshold): 140 bytes per brick, so a snapshot of
//                 the default 40 MiB map (about 30,000 bricks) is 4.2 MB. Taken by the map thread.
//   RiskSnapshot  the last published risk frame: voxel centres (odom, metres) and risks, 12 + 4C
//                 bytes per voxel. Taken by the infer thread.
//   EncodeOctomapBt  a MapSnapshot as OctoMap's binary tree file (.bt), without liboctomap (the
//                 daemon does not link it, tests/runtime/tools); the same bytes as
//                 liboctomap's OcTree::writeBinary of the same voxels (interop's ExportOctomapBt;
//                 tests/runtime/pipeline/snapshot_test.cpp compares them).
//   EncodeRiskPly a RiskSnapshot as a binary little-endian PLY point cloud with float properties
//                 x, y, z and one per risk channel (named as the risk cloud's fields: `risk` for a
//                 one-channel model; a multi-channel model also gets `risk` = its lowest channel
//                 risk, the best heading's); Open3D's tensor reader keeps them as attributes.
//
// .bt layout (interop/include/voxtrav/interop/octomap_format.hpp): header lines, then the tree depth
// first from the root, 2 bytes per inner node with 2 bits per child i = x + 2y + 4z (01 free leaf,
// 10 occupied leaf, 11 inner node, 00 none). OctoMap key = voxel index + 32768 at the map's
// resolution; the tree is 16 levels deep, so a map brick (8 voxels per axis, aligned) is exactly
// the subtree of a depth-13 node. The tree is OctoMap's maximum-likelihood form, pruned as
// OcTree::prune does: a node below the root whose 8 children are all free leaves (or all occupied
// leaves) is itself that leaf. Voxels outside OctoMap's key range (|index| >= 32768, 3.3 km at
// 0.1 m) cannot be represented and are counted, not written.
//
// Load / Plan / Run: Plan allocates for the worst case; Capture never allocates, locks or throws
// (it runs on a stage thread at a safe point, pipeline.hpp). The Encode* functions allocate (the
// file bytes) and are for a non-real-time thread. Thread-safety: one writer (Capture) at a time,
// readers only after the capture has been handed over (the Pipeline's handshake).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::pipeline {

// One map brick: brick coordinates (voxel >> 3) and, per column c = lx + 8 ly, bit lz of known[c]
// / occupied[c] for voxel (lx, ly, lz) of the brick (the map's BrickData column layout).
struct MapSnapshotBrick {
  std::int32_t bx = 0, by = 0, bz = 0;
  std::uint8_t known[64] = {};
  std::uint8_t occupied[64] = {};
};

class MapSnapshot {
 public:
  // Allocates room for `brick_capacity` bricks (the map's pool size).
  Status Plan(std::size_t brick_capacity);
  // Replaces the snapshot with the known voxels of `map` (occupied: stored log-odds at or above the
  // map's threshold). kBudgetExceeded if the map holds more bricks than planned (then empty).
  // Never allocates; O(used bricks x 512).
  Status Capture(const map::OccupancyMap& map) noexcept;

  std::size_t size() const noexcept { return count_; }
  const MapSnapshotBrick* bricks() const noexcept { return bricks_.get(); }
  double resolution_m() const noexcept { return resolution_m_; }
  std::uint64_t known_voxels() const noexcept { return known_; }
  std::uint64_t occupied_voxels() const noexcept { return occupied_; }

 private:
  std::unique_ptr<MapSnapshotBrick[]> bricks_;
  std::size_t capacity_ = 0;
  std::size_t count_ = 0;
  double resolution_m_ = 0.1;
  std::uint64_t known_ = 0;
  std::uint64_t occupied_ = 0;
};

class RiskSnapshot {
 public:
  // Allocates for frames of up to `max_voxels` voxels of `channels` risks.
  Status Plan(std::size_t max_voxels, int channels);
  // Copies the centres and risks of `frame`. kBudgetExceeded (snapshot emptied) if the frame is
  // larger than planned or has other channels. Never allocates; O(frame.count x channels).
  Status Capture(const postprocess::RiskFrame& frame) noexcept;

  std::size_t size() const noexcept { return count_; }
  int channels() const noexcept { return channels_; }
  const float* xyz() const noexcept { return xyz_.get(); }    // size() x 3, metres, odom frame
  const float* risk() const noexcept { return risk_.get(); }  // size() x channels(), row-major
  std::int64_t pose_ns() const noexcept { return pose_ns_; }  // the frame's base pose time
  double resolution_m() const noexcept { return resolution_m_; }

 private:
  std::unique_ptr<float[]> xyz_;
  std::unique_ptr<float[]> risk_;
  std::size_t capacity_ = 0;
  std::size_t count_ = 0;
  int channels_ = 0;
  std::int64_t pose_ns_ = 0;
  double resolution_m_ = 0.1;
};

struct OctomapBtStats {
  std::uint64_t nodes = 0;            // the header's `size`: every tree node, the root included
  std::uint64_t voxels = 0;           // known voxels written
  std::uint64_t voxels_outside = 0;   // known voxels outside OctoMap's key range (not written)
};

// The .bt file of `snapshot` into *out (replaced). `stats` may be null. Allocates.
Status EncodeOctomapBt(const MapSnapshot& snapshot, std::string* out, OctomapBtStats* stats);

// The PLY file of `snapshot` into *out (replaced): header comments name `frame_id`, the stamp and
// the resolution. `channel_names` must have snapshot.channels() entries. Allocates.
Status EncodeRiskPly(const RiskSnapshot& snapshot, const std::vector<std::string>& channel_names,
                     std::string_view frame_id, std::string* out);

// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so a reader
// never sees a partial file. kIoError naming the path and the OS reason. Allocates.
Status WriteFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace voxtrav::pipeline

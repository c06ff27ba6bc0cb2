#include "voxtrav/runtime/map/octomap_interop.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <cmath>
#include <fstream>
#include <memory>

namespace voxtrav::map {

namespace {

constexpr std::int32_t kOctoKeyOffset = 32768;

bool EndsWith(const std::string& s, const char* suffix) {
  const std::string suf(suffix);
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

}  // namespace

Status ImportOctomap(const std::string& path, OccupancyMap* map, ImportStats* stats) {
  if (map == nullptr || !map->planned()) {
    return Status::Error(StatusCode::kInvalidArgument, "octomap import: map not planned");
  }
  if (!std::ifstream(path).good()) {
    return Status::Error(StatusCode::kNotFound, "octomap import: cannot open {}", path);
  }
  std::unique_ptr<octomap::OcTree> tree;
  if (EndsWith(path, ".bt")) {
    tree = std::make_unique<octomap::OcTree>(0.1);
    if (!tree->readBinary(path)) {
      return Status::Error(StatusCode::kCorrupt, "octomap import: {} is not a valid .bt file",
                           path);
    }
  } else {
    std::unique_ptr<octomap::AbstractOcTree> abstract(octomap::AbstractOcTree::read(path));
    if (!abstract) {
      return Status::Error(StatusCode::kCorrupt, "octomap import: {} is not a valid .ot file",
                           path);
    }
    auto* as_octree = dynamic_cast<octomap::OcTree*>(abstract.get());
    if (as_octree == nullptr) {
      return Status::Error(StatusCode::kUnsupported, "octomap import: {} holds a {}, not an OcTree",
                           path, abstract->getTreeType());
    }
    abstract.release();
    tree.reset(as_octree);
  }
  ImportStats local;
  local.file_resolution_m = tree->getResolution();
  const double r = map->resolution();
  for (auto it = tree->begin_leafs(), end = tree->end_leafs(); it != end; ++it) {
    ++local.leaves;
    const double size = it.getSize();
    const octomap::point3d c = it.getCoordinate();
    const float l = it->getLogOdds();
    if (size <= r * (1.0 + 1e-9)) {
      const VoxelKey k{static_cast<std::int32_t>(std::floor(c.x() / r)),
                       static_cast<std::int32_t>(std::floor(c.y() / r)),
                       static_cast<std::int32_t>(std::floor(c.z() / r))};
      VOXTRAV_RETURN_IF_ERROR(map->MergeMaxLogOdds(k, l).WithContext("octomap import"));
      ++local.voxels_written;
      continue;
    }
    // Voxel centres (i + 0.5) r inside [c - size / 2, c + size / 2).
    std::int32_t lo[3], hi[3];
    const double cc[3] = {c.x(), c.y(), c.z()};
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<std::int32_t>(std::ceil((cc[a] - size / 2) / r - 0.5));
      hi[a] = static_cast<std::int32_t>(std::ceil((cc[a] + size / 2) / r - 0.5)) - 1;
    }
    for (std::int32_t z = lo[2]; z <= hi[2]; ++z) {
      for (std::int32_t y = lo[1]; y <= hi[1]; ++y) {
        for (std::int32_t x = lo[0]; x <= hi[0]; ++x) {
          VOXTRAV_RETURN_IF_ERROR(
              map->MergeMaxLogOdds(VoxelKey{x, y, z}, l).WithContext("octomap import"));
          ++local.voxels_written;
        }
      }
    }
  }
  if (stats) *stats = local;
  return Status::Ok();
}

Status ExportOctomapBt(const OccupancyMap& map, const VoxelKey& lo, const VoxelKey& hi,
                       const std::string& path, std::size_t* voxels_written) {
  if (!map.planned())
    return Status::Error(StatusCode::kInvalidArgument, "octomap export: map not planned");
  const std::int32_t lim = kOctoKeyOffset;
  for (std::int32_t v : {lo.x, lo.y, lo.z, hi.x, hi.y, hi.z}) {
    if (v <= -lim || v >= lim) {
      return Status::Error(StatusCode::kOutOfRange,
                           "octomap export: voxel coordinate {} outside OctoMap's key range", v);
    }
  }
  octomap::OcTree tree(map.resolution());
  std::size_t n = 0;
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t raw) {
    if (k.x < lo.x || k.y < lo.y || k.z < lo.z || k.x > hi.x || k.y > hi.y || k.z > hi.z) return;
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x + kOctoKeyOffset),
                                 static_cast<octomap::key_type>(k.y + kOctoKeyOffset),
                                 static_cast<octomap::key_type>(k.z + kOctoKeyOffset));
    tree.setNodeValue(key, static_cast<float>(raw / kLogOddsScale), true);
    ++n;
  });
  tree.updateInnerOccupancy();
  if (!tree.writeBinary(path)) {
    return Status::Error(StatusCode::kIoError, "octomap export: cannot write {}", path);
  }
  if (voxels_written) *voxels_written = n;
  return Status::Ok();
}

Status ReadScanGraph(const std::string& path, std::vector<GraphScan>* scans) {
  if (!std::ifstream(path).good()) {
    return Status::Error(StatusCode::kNotFound, "scan graph: cannot open {}", path);
  }
  octomap::ScanGraph graph;
  if (!graph.readBinary(path)) {
    return Status::Error(StatusCode::kCorrupt, "scan graph: {} is not a valid .graph file", path);
  }
  scans->clear();
  for (auto it = graph.begin(); it != graph.end(); ++it) {
    const octomap::ScanNode* node = *it;
    if (node == nullptr || node->scan == nullptr) continue;
    GraphScan g;
    const octomap::point3d o = node->pose.trans();
    g.origin[0] = o.x();
    g.origin[1] = o.y();
    g.origin[2] = o.z();
    g.rays.reserve(node->scan->size());
    for (std::size_t i = 0; i < node->scan->size(); ++i) {
      const octomap::point3d p = node->pose.transform((*node->scan)[i]);
      ScanRay r;
      r.ox = o.x();
      r.oy = o.y();
      r.oz = o.z();
      r.ex = p.x();
      r.ey = p.y();
      r.ez = p.z();
      g.rays.push_back(r);
    }
    scans->push_back(std::move(g));
  }
  if (scans->empty()) {
    return Status::Error(StatusCode::kCorrupt, "scan graph: {} has no scans", path);
  }
  return Status::Ok();
}

}  // namespace voxtrav::map

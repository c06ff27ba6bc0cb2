#include "voxtrav/interop/octomap_interop.hpp"

#include <fmt/format.h>
#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/ScanGraph.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <istream>
#include <locale>
#include <memory>
#include <new>
#include <streambuf>

namespace voxtrav::interop {

using map::OccupancyMap;
using map::ScanRay;
using map::VoxelKey;

namespace {

constexpr std::int32_t kOctoKeyOffset = kOcTreeKeyOffset;

// A read-only stream over bytes the caller keeps alive (no copy).
class BytesStreamBuf : public std::streambuf {
 public:
  explicit BytesStreamBuf(std::string_view bytes) {
    char* p = const_cast<char*>(bytes.data());  // never written: no put area, no putback writes
    setg(p, p, p + bytes.size());
  }
};

// Reads a whole file. kNotFound if it cannot be opened, kIoError on a read error,
// kBudgetExceeded above `max_bytes` (checked before reading).
Status ReadFile(const std::string& path, std::size_t max_bytes, std::string* out) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    return Status::Error(StatusCode::kNotFound, "cannot open {}: {}", path, std::strerror(errno));
  }
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> closer(f, &std::fclose);
  if (std::fseek(f, 0, SEEK_END) != 0) {
    return Status::Error(StatusCode::kIoError, "cannot seek in {}", path);
  }
  const long size = std::ftell(f);
  if (size < 0 || std::fseek(f, 0, SEEK_SET) != 0) {
    return Status::Error(StatusCode::kIoError, "cannot size {}", path);
  }
  if (static_cast<unsigned long>(size) > max_bytes) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "{} has {} bytes, above the {} the configured limits accept", path, size,
                         max_bytes);
  }
  out->resize(static_cast<std::size_t>(size));
  if (size > 0 && std::fread(out->data(), 1, out->size(), f) != out->size()) {
    return Status::Error(StatusCode::kIoError, "cannot read {}", path);
  }
  return Status::Ok();
}

// Merges every leaf of `tree` into `map` by the documented resampling rule.
Status MergeLeaves(const octomap::OcTree& tree, OccupancyMap* map, ImportStats* stats) {
  const double r = map->resolution();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    ++stats->leaves;
    const double size = it.getSize();
    const octomap::point3d c = it.getCoordinate();
    const float l = it->getLogOdds();
    // Validated input: |c| + size / 2 <= 2^15 * 10 m and r >= 0.01 m, so every quotient below is
    // within +-7e7 and the int32 conversions are defined.
    if (size <= r * (1.0 + 1e-9)) {
      const VoxelKey k{static_cast<std::int32_t>(std::floor(c.x() / r)),
                       static_cast<std::int32_t>(std::floor(c.y() / r)),
                       static_cast<std::int32_t>(std::floor(c.z() / r))};
      VOXTRAV_RETURN_IF_ERROR(map->MergeMaxLogOdds(k, l));
      ++stats->voxels_written;
      continue;
    }
    // Voxel centres (i + 0.5) r inside [c - size / 2, c + size / 2).
    std::int32_t lo[3], hi[3];
    const double cc[3] = {c.x(), c.y(), c.z()};
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<std::int32_t>(std::ceil((cc[a] - size / 2) / r - 0.5));
      hi[a] = static_cast<std::int32_t>(std::ceil((cc[a] + size / 2) / r - 0.5)) - 1;
    }
    // Ends with kOutOfRange / kBudgetExceeded from the map once a leaf leaves its key range or
    // pool, so a large leaf costs at most about pool-size voxel writes.
    for (std::int32_t z = lo[2]; z <= hi[2]; ++z) {
      for (std::int32_t y = lo[1]; y <= hi[1]; ++y) {
        for (std::int32_t x = lo[0]; x <= hi[0]; ++x) {
          VOXTRAV_RETURN_IF_ERROR(map->MergeMaxLogOdds(VoxelKey{x, y, z}, l));
          ++stats->voxels_written;
        }
      }
    }
  }
  return Status::Ok();
}

Status ImportValidated(std::string_view bytes, OccupancyMap* map, ImportStats* stats,
                       const OctomapLimits& limits) {
  OctomapHeader h;
  OctomapTreeSummary summary;
  VOXTRAV_RETURN_IF_ERROR(ValidateOctomap(bytes, limits, &h, &summary));
  // liboctomap reads a header it could parse differently from ours (token by token, with the
  // stream's locale), so it gets one written here from the validated values, then the validated
  // tree bytes only. fmt's "{}" of a double is its shortest round-trip form.
  std::string canonical = fmt::format("{}\nid OcTree\nsize {}\nres {}\ndata\n",
                                      h.encoding == OctomapEncoding::kBinary ? kOctomapBinaryHeader
                                                                             : kOctomapFullHeader,
                                      h.size, h.resolution_m);
  canonical.append(bytes.substr(h.data_offset, summary.end_offset - h.data_offset));
  BytesStreamBuf buf(canonical);
  std::istream in(&buf);
  in.imbue(std::locale::classic());
  std::unique_ptr<octomap::OcTree> tree;
  if (h.encoding == OctomapEncoding::kBinary) {
    tree = std::make_unique<octomap::OcTree>(h.resolution_m);
    if (!tree->readBinary(in)) {
      return Status::Error(StatusCode::kInternal, "liboctomap refused a validated .bt stream");
    }
  } else {
    std::unique_ptr<octomap::AbstractOcTree> abstract(octomap::AbstractOcTree::read(in));
    auto* as_octree = dynamic_cast<octomap::OcTree*>(abstract.get());
    if (as_octree == nullptr) {
      return Status::Error(StatusCode::kInternal, "liboctomap refused a validated .ot stream");
    }
    abstract.release();
    tree.reset(as_octree);
  }
  if (tree->size() != summary.nodes) {
    return Status::Error(StatusCode::kInternal,
                         "liboctomap read {} nodes from a tree validated with {}", tree->size(),
                         summary.nodes);
  }
  ImportStats local;
  local.file_resolution_m = tree->getResolution();
  local.nodes = static_cast<std::size_t>(summary.nodes);
  VOXTRAV_RETURN_IF_ERROR(MergeLeaves(*tree, map, &local));
  if (local.leaves != summary.leaves) {
    return Status::Error(StatusCode::kInternal,
                         "liboctomap iterated {} leaves of a tree validated with {}",
                         local.leaves, summary.leaves);
  }
  if (stats) *stats = local;
  return Status::Ok();
}

}  // namespace

Status ImportOctomapFromMemory(std::string_view bytes, OccupancyMap* map, ImportStats* stats,
                               const OctomapLimits& limits) {
  if (map == nullptr || !map->planned()) {
    return Status::Error(StatusCode::kInvalidArgument, "octomap import: map not planned");
  }
  try {
    return ImportValidated(bytes, map, stats, limits).WithContext("octomap import");
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kBudgetExceeded, "octomap import: out of memory");
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kInternal, "octomap import: {}", e.what());
  }
}

Status ImportOctomap(const std::string& path, OccupancyMap* map, ImportStats* stats,
                     const OctomapLimits& limits) {
  if (map == nullptr || !map->planned()) {
    return Status::Error(StatusCode::kInvalidArgument, "octomap import: map not planned");
  }
  try {
    std::string bytes;
    VOXTRAV_RETURN_IF_ERROR(
        ReadFile(path, MaxOctomapFileBytes(limits), &bytes).WithContext("octomap import"));
    return ImportValidated(bytes, map, stats, limits).WithContext(path).WithContext(
        "octomap import");
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kBudgetExceeded, "octomap import: {}: out of memory", path);
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kInternal, "octomap import: {}: {}", path, e.what());
  }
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
    tree.setNodeValue(key, static_cast<float>(raw / map::kLogOddsScale), true);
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

}  // namespace voxtrav::interop

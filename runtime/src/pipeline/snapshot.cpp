#include "voxtrav/runtime/pipeline/snapshot.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <utility>

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the PLY writer copies host floats into a binary_little_endian file"
#endif

namespace voxtrav::pipeline {

namespace {

int PopCount(const std::uint8_t (&bits)[64]) noexcept {
  std::uint64_t words[8];
  std::memcpy(words, bits, sizeof(words));
  int n = 0;
  for (const std::uint64_t w : words) n += __builtin_popcountll(w);
  return n;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Snapshots.

Status MapSnapshot::Plan(std::size_t brick_capacity) {
  try {
    bricks_.reset(new MapSnapshotBrick[brick_capacity]);
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "map snapshot: out of memory for {} bricks",
                         brick_capacity);
  }
  capacity_ = brick_capacity;
  count_ = 0;
  return Status::Ok();
}

Status MapSnapshot::Capture(const map::OccupancyMap& map) noexcept {
  count_ = 0;
  known_ = 0;
  occupied_ = 0;
  resolution_m_ = map.resolution();
  bool overflow = false;
  // Brick by brick: the known mask from the stored values (the compare loop vectorizes), the
  // occupied mask is the brick's own occupied-column mask (same layout, the map's threshold).
  map.ForEachBrick([&](std::int32_t bx, std::int32_t by, std::int32_t bz,
                       const map::BrickData& data) {
    if (overflow) return;
    if (count_ == capacity_) {
      overflow = true;
      return;
    }
    MapSnapshotBrick& b = bricks_[count_];
    constexpr int kColumns = map::kBrickEdge * map::kBrickEdge;
    std::uint8_t known[kColumns];
    for (int c = 0; c < kColumns; ++c) {  // GCC vectorizes this form (16 columns per step)
      unsigned bits = 0;
      for (int z = 0; z < map::kBrickEdge; ++z) {
        bits |= static_cast<unsigned>(data.v[c + kColumns * z] != map::kUnknownLogOdds) << z;
      }
      known[c] = static_cast<std::uint8_t>(bits);
    }
    const int n = PopCount(known);
    if (n == 0) return;  // allocated, nothing known yet
    b.bx = bx;
    b.by = by;
    b.bz = bz;
    std::memcpy(b.known, known, sizeof(known));
    std::memcpy(b.occupied, data.occupied_columns, sizeof(b.occupied));
    known_ += static_cast<std::uint64_t>(n);
    occupied_ += static_cast<std::uint64_t>(PopCount(b.occupied));
    ++count_;
  });
  if (overflow) {
    const std::size_t planned = capacity_;
    count_ = 0;
    known_ = 0;
    occupied_ = 0;
    return Status::Error(StatusCode::kBudgetExceeded,
                         "map snapshot: the map holds more than the {} bricks planned", planned);
  }
  return Status::Ok();
}

Status RiskSnapshot::Plan(std::size_t max_voxels, int channels) {
  if (channels < 1 || max_voxels < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "risk snapshot: {} voxels x {} channels",
                         max_voxels, channels);
  }
  try {
    xyz_.reset(new float[max_voxels * 3]);
    risk_.reset(new float[max_voxels * static_cast<std::size_t>(channels)]);
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "risk snapshot: out of memory for {} voxels",
                         max_voxels);
  }
  capacity_ = max_voxels;
  channels_ = channels;
  count_ = 0;
  return Status::Ok();
}

Status RiskSnapshot::Capture(const postprocess::RiskFrame& frame) noexcept {
  count_ = 0;
  if (frame.count < 0 || static_cast<std::size_t>(frame.count) > capacity_ ||
      frame.channels != channels_) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "risk snapshot: a frame of {} voxels x {} channels exceeds the plan",
                         frame.count, frame.channels);
  }
  const std::size_t n = static_cast<std::size_t>(frame.count);
  const std::size_t nc = static_cast<std::size_t>(channels_);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d c = frame.Centre(static_cast<std::int32_t>(i));
    xyz_[3 * i] = static_cast<float>(c.x());
    xyz_[3 * i + 1] = static_cast<float>(c.y());
    xyz_[3 * i + 2] = static_cast<float>(c.z());
  }
  std::memcpy(risk_.get(), frame.risk.get(), n * nc * sizeof(float));
  count_ = n;
  pose_ns_ = frame.pose_ns;
  resolution_m_ = frame.resolution_m;
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// OctoMap .bt.

namespace {

// A child's 2-bit code in its parent's record, as OcTree::writeBinaryNode writes it.
enum Kind : std::uint8_t { kNone = 0, kFree = 1, kOccupied = 2, kInner = 3 };

struct Encoded {
  Kind kind = kNone;
  std::uint64_t nodes = 0;  // nodes of the subtree, itself included
};

constexpr int kBrickDepth = 13;  // depth of the node that covers one 8x8x8 brick
constexpr int kLeafDepth = 16;
constexpr std::int32_t kBrickKeyOffset = 32768 >> 3;  // brick of OctoMap key 0
constexpr std::int32_t kBrickKeys = 65536 >> 3;       // bricks per axis in OctoMap's key space

// Interleaves the 13-bit brick keys, most significant level first: at depth d the child index
// (x + 2y + 4z of key bit 15 - d) is bits 3 (12 - d) .. 3 (12 - d) + 2.
std::uint64_t Morton(std::uint32_t x, std::uint32_t y, std::uint32_t z) noexcept {
  std::uint64_t m = 0;
  for (int b = 12; b >= 0; --b) {
    m = (m << 3) | ((x >> b) & 1u) | (((y >> b) & 1u) << 1) | (((z >> b) & 1u) << 2);
  }
  return m;
}

class BtEncoder {
 public:
  struct Item {
    std::uint64_t morton;
    const MapSnapshotBrick* brick;
  };

  explicit BtEncoder(std::string* out) : out_(out) {}

  // The node at `depth` (< kBrickDepth) over the bricks items[lo, hi), which share the child
  // indices of every level above it.
  Encoded Node(const std::vector<Item>& items, int depth, std::size_t lo, std::size_t hi) {
    const std::size_t record = Open();
    Kind kinds[8];
    std::uint64_t nodes = 0;
    const int shift = 3 * (kBrickDepth - 1 - depth);
    std::size_t i = lo;
    for (std::uint32_t c = 0; c < 8; ++c) {
      std::size_t j = i;
      while (j < hi && ((items[j].morton >> shift) & 7u) == c) ++j;
      Encoded e;
      if (j > i) e = depth + 1 == kBrickDepth ? Local(*items[i].brick, depth + 1, 0, 0, 0, 8)
                                              : Node(items, depth + 1, i, j);
      kinds[c] = e.kind;
      nodes += e.nodes;
      i = j;
    }
    return Close(record, depth, kinds, nodes);
  }

 private:
  // The node at `depth` (kBrickDepth .. kLeafDepth) over the brick's voxels [x0, x0 + size) etc.
  Encoded Local(const MapSnapshotBrick& b, int depth, int x0, int y0, int z0, int size) {
    if (depth == kLeafDepth) {
      const int column = x0 + 8 * y0;
      if (((b.known[column] >> z0) & 1u) == 0) return {};
      return {((b.occupied[column] >> z0) & 1u) != 0 ? kOccupied : kFree, 1};
    }
    const std::size_t record = Open();
    Kind kinds[8];
    std::uint64_t nodes = 0;
    const int half = size / 2;
    for (int c = 0; c < 8; ++c) {
      const Encoded e = Local(b, depth + 1, x0 + (c & 1) * half, y0 + ((c >> 1) & 1) * half,
                              z0 + ((c >> 2) & 1) * half, half);
      kinds[c] = e.kind;
      nodes += e.nodes;
    }
    return Close(record, depth, kinds, nodes);
  }

  // Reserves the node's 2-byte record; its children's subtrees follow it.
  std::size_t Open() {
    const std::size_t at = out_->size();
    out_->append(2, '\0');
    return at;
  }

  // No children: the node does not exist. Below the root, 8 children that are all free leaves (or
  // all occupied leaves) make the node that leaf (OcTree::prune; leaves wrote no bytes, so dropping
  // the record drops the subtree). Otherwise the record gets its children's codes.
  Encoded Close(std::size_t record, int depth, const Kind (&kinds)[8], std::uint64_t child_nodes) {
    bool none = true, same_leaf = kinds[0] == kFree || kinds[0] == kOccupied;
    for (const Kind k : kinds) {
      none = none && k == kNone;
      same_leaf = same_leaf && k == kinds[0];
    }
    if (none) {
      out_->resize(record);
      return {};
    }
    if (depth > 0 && same_leaf) {
      out_->resize(record);
      return {kinds[0], 1};
    }
    (*out_)[record] = static_cast<char>(kinds[0] | kinds[1] << 2 | kinds[2] << 4 | kinds[3] << 6);
    (*out_)[record + 1] = static_cast<char>(kinds[4] | kinds[5] << 2 | kinds[6] << 4 | kinds[7] << 6);
    return {kInner, 1 + child_nodes};
  }

  std::string* out_;
};

}  // namespace

Status EncodeOctomapBt(const MapSnapshot& snapshot, std::string* out, OctomapBtStats* stats) {
  OctomapBtStats st;
  try {
    std::vector<BtEncoder::Item> items;
    items.reserve(snapshot.size());
    for (std::size_t i = 0; i < snapshot.size(); ++i) {
      const MapSnapshotBrick& b = snapshot.bricks()[i];
      const std::int64_t ux = std::int64_t{b.bx} + kBrickKeyOffset;
      const std::int64_t uy = std::int64_t{b.by} + kBrickKeyOffset;
      const std::int64_t uz = std::int64_t{b.bz} + kBrickKeyOffset;
      const int known = PopCount(b.known);
      if (ux < 0 || uy < 0 || uz < 0 || ux >= kBrickKeys || uy >= kBrickKeys || uz >= kBrickKeys) {
        st.voxels_outside += static_cast<std::uint64_t>(known);
        continue;
      }
      if (known == 0) continue;
      st.voxels += static_cast<std::uint64_t>(known);
      items.push_back({Morton(static_cast<std::uint32_t>(ux), static_cast<std::uint32_t>(uy),
                              static_cast<std::uint32_t>(uz)),
                       &b});
    }
    std::sort(items.begin(), items.end(),
              [](const BtEncoder::Item& a, const BtEncoder::Item& b) { return a.morton < b.morton; });
    std::string tree;
    BtEncoder encoder(&tree);
    if (!items.empty()) st.nodes = encoder.Node(items, 0, 0, items.size()).nodes;
    // OcTree::writeBinary's header; `res` in fmt's shortest round-trip form.
    *out = fmt::format(
        "# Octomap OcTree binary file\n# (feel free to add / change comments, but leave the first "
        "line as it is!)\n#\nid OcTree\nsize {}\nres {}\ndata\n",
        st.nodes, snapshot.resolution_m());
    out->append(tree);
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "octomap .bt: out of memory");
  }
  if (stats != nullptr) *stats = st;
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// PLY.

Status EncodeRiskPly(const RiskSnapshot& snapshot, const std::vector<std::string>& channel_names,
                     std::string_view frame_id, std::string* out) {
  const int nc = snapshot.channels();
  if (channel_names.size() != static_cast<std::size_t>(nc)) {
    return Status::Error(StatusCode::kInvalidArgument, "risk PLY: {} channel names for {} channels",
                         channel_names.size(), nc);
  }
  // A multi-channel model's file also has `risk`: the lowest channel risk.
  const bool add_min = nc > 1;
  try {
    std::string header = fmt::format(
        "ply\nformat binary_little_endian 1.0\ncomment voxtrav risk map: voxel centres, risk = 1 - "
        "traversability\ncomment frame_id {}\ncomment stamp_ns {}\ncomment resolution_m {}\n"
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        frame_id, snapshot.pose_ns(), snapshot.resolution_m(), snapshot.size());
    for (const std::string& n : channel_names) header += fmt::format("property float {}\n", n);
    if (add_min) header += "property float risk\n";
    header += "end_header\n";
    const std::size_t per_vertex = 3 + static_cast<std::size_t>(nc) + (add_min ? 1 : 0);
    *out = std::move(header);
    const std::size_t body = out->size();
    out->resize(body + snapshot.size() * per_vertex * sizeof(float));
    char* dst = out->data() + body;
    for (std::size_t i = 0; i < snapshot.size(); ++i) {
      std::memcpy(dst, snapshot.xyz() + 3 * i, 3 * sizeof(float));
      dst += 3 * sizeof(float);
      const float* r = snapshot.risk() + i * static_cast<std::size_t>(nc);
      std::memcpy(dst, r, static_cast<std::size_t>(nc) * sizeof(float));
      dst += static_cast<std::size_t>(nc) * sizeof(float);
      if (add_min) {
        const float lowest = *std::min_element(r, r + nc);
        std::memcpy(dst, &lowest, sizeof(float));
        dst += sizeof(float);
      }
    }
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kUnavailable, "risk PLY: {}", e.what());
  }
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, std::string_view bytes) {
  const std::string tmp = fmt::format("{}.tmp{}", path, static_cast<long>(getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return Status::Error(StatusCode::kIoError, "cannot create {}: {}", tmp, std::strerror(errno));
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() &&
                       std::fflush(f) == 0 && fsync(fileno(f)) == 0;
  const int write_errno = errno;
  if (std::fclose(f) != 0 || !written) {
    std::remove(tmp.c_str());
    return Status::Error(StatusCode::kIoError, "cannot write {}: {}", tmp,
                         std::strerror(written ? errno : write_errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    return Status::Error(StatusCode::kIoError, "cannot rename {} to {}: {}", tmp, path,
                         std::strerror(e));
  }
  return Status::Ok();
}

}  // namespace voxtrav::pipeline

// OctoMap's OcTree file formats, read without liboctomap: the text header and a bounded, iterative
// (never recursive) walk of the tree data that checks every byte before anything trusts the file.
// Used by voxtrav::octomap_interop (before liboctomap's reader sees a stream) and by sim_pipeline's
// .bt reader (which builds its leaves from the walk).
//
// Formats (as OcTree::writeBinary / AbstractOcTree::write produce them):
//   header   first line "# Octomap OcTree binary file" (.bt) or "# Octomap OcTree file" (.ot),
//            then lines "id OcTree", "size <nodes>", "res <metres>", "# comments", and "data";
//            the tree bytes start after the "data" line.
//   .bt      per inner node, depth first from the root, 2 bytes: 2 bits per child i (i = x + 2y +
//            4z, x y z in {0, 1}), byte 0 for children 0-3, byte 1 for 4-7, at bits 2j and 2j+1
//            (j = i mod 4, bit 0 the LSB): neither set, no child; 2j alone, a free leaf; 2j+1
//            alone, an occupied leaf; both, an inner node, whose own record follows its earlier
//            siblings' subtrees.
//   .ot      per node, depth first: a float log-odds (4 bytes, little-endian as written on x86 /
//            aarch64) and a byte whose bit i says child i exists; children follow in index order.
// The tree has 16 levels below the root (OcTree's depth); a node at depth d covers 2^(16-d) keys
// per axis, key k <-> voxel index k - 32768 at the tree's resolution.
//
// Allocation: none; the functions read caller-owned bytes and keep no state. Thread-safe.
// Never throw; every refusal is a Status naming the reason and, for tree data, the byte offset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>
#include <utility>

#include "voxtrav/common/status.hpp"

namespace voxtrav::interop {

inline constexpr int kOcTreeDepth = 16;                   // levels below the root
inline constexpr std::int32_t kOcTreeKeyOffset = 32768;   // key = voxel index + 32768
inline constexpr std::string_view kOctomapBinaryHeader = "# Octomap OcTree binary file";
inline constexpr std::string_view kOctomapFullHeader = "# Octomap OcTree file";

enum class OctomapEncoding : std::uint8_t {
  kBinary,  // .bt: occupancy bits only (maximum-likelihood tree)
  kFull,    // .ot: a float log-odds per node
};

// What a file may hold before it is refused. The defaults bound a resolution to [1 mm, 10 m], so
// every key and coordinate derived from it (at most 2^15 * 10 m = 328 km from the origin) stays
// far inside double and int32 voxel ranges.
struct OctomapLimits {
  double min_resolution_m = 0.001;
  double max_resolution_m = 10.0;
  std::uint64_t max_nodes = std::uint64_t{1} << 26;  // header `size`; about 2-5 GB in liboctomap
  std::size_t max_header_bytes = 64 * 1024;          // first line to the end of the "data" line
  // OctoMap's own reader treats a missing `size` as an empty tree; with this set such a header is
  // refused instead. Off: the tree is walked and its node count is not checked.
  bool require_size = true;
};

struct OctomapHeader {
  OctomapEncoding encoding = OctomapEncoding::kBinary;
  std::string_view first_line;   // the header line as in the file (a view into the bytes)
  std::string_view id;           // "OcTree" after a successful parse (a view into the bytes)
  bool has_size = false;
  std::uint64_t size = 0;        // nodes the header promises (0 when absent)
  double resolution_m = 0.0;     // leaf edge, metres; finite, within the limits
  std::size_t data_offset = 0;   // byte offset of the first tree byte
};

// One leaf (a node without children).
struct OctomapLeaf {
  std::uint16_t key[3] = {0, 0, 0};  // OctoMap key of the leaf's lowest corner, x y z
  std::uint8_t depth = 0;            // 0 (the root) .. 16; edge = 2^(16 - depth) * resolution
  bool occupied = false;             // .bt: its bits; .ot: log_odds >= 0 (OctoMap's 0.5 threshold)
  float log_odds = 0.0f;             // .ot: the stored value (finite); .bt: 0 (not stored)
};

struct OctomapTreeSummary {
  std::uint64_t nodes = 0;            // every node, the root included (OcTree::size())
  std::uint64_t leaves = 0;
  std::uint64_t occupied_leaves = 0;
  std::size_t end_offset = 0;         // one past the last tree byte; later bytes are ignored
};

// Parses and checks the header of `bytes` (a whole file): the first line, the "data" line within
// limits.max_header_bytes, id (kUnsupported unless "OcTree"), res (finite, within the limits),
// size (kBudgetExceeded above limits.max_nodes; kCorrupt above what the bytes after the header can
// encode: 1 + 8 per 2 bytes for .bt, 1 per 5 bytes for .ot). Unknown keywords are skipped, as
// OctoMap does; when a keyword repeats, the last value counts. kCorrupt otherwise.
Status ParseOctomapHeader(std::string_view bytes, const OctomapLimits& limits,
                          OctomapHeader* header) noexcept;

// Called once per leaf, in file order.
using OctomapLeafFn = void (*)(void* context, const OctomapLeaf& leaf);

// Walks the tree data of `bytes` after a successful ParseOctomapHeader(bytes, ...): iterative,
// with a fixed stack of at most 8 entries per level, O(size of the data). Refuses with kCorrupt,
// naming the byte offset: a record cut off by the end of the bytes; an inner node or a node with
// children at depth 16; a .bt inner node below the root without children (OctoMap never writes
// one; its reader would give it log-odds -FLT_MAX); a non-finite .ot log-odds; more or fewer nodes
// than the header's size (when present). A root without children is one occupied leaf of depth 0
// in .bt (as liboctomap reads it). A header size of 0 is an empty tree (no bytes read). `on_leaf`
// may be null; `summary` may be null.
Status WalkOctomapTree(std::string_view bytes, const OctomapHeader& header,
                       OctomapTreeSummary* summary, OctomapLeafFn on_leaf = nullptr,
                       void* context = nullptr) noexcept;

// The same with a callable `void(const OctomapLeaf&)`; it must not throw.
template <typename Fn>
Status WalkOctomapTree(std::string_view bytes, const OctomapHeader& header,
                       OctomapTreeSummary* summary, Fn&& fn) noexcept {
  using F = std::remove_reference_t<Fn>;
  return WalkOctomapTree(
      bytes, header, summary,
      [](void* ctx, const OctomapLeaf& leaf) { (*static_cast<F*>(ctx))(leaf); },
      const_cast<void*>(static_cast<const void*>(&fn)));
}

// ParseOctomapHeader, then WalkOctomapTree without a callback. `summary` may be null.
Status ValidateOctomap(std::string_view bytes, const OctomapLimits& limits, OctomapHeader* header,
                       OctomapTreeSummary* summary = nullptr) noexcept;

// Upper bound on the file size `limits` can accept (header plus 5 bytes per node); readers refuse
// larger files before reading them.
constexpr std::size_t MaxOctomapFileBytes(const OctomapLimits& limits) noexcept {
  return limits.max_header_bytes + static_cast<std::size_t>(limits.max_nodes) * 5u;
}

}  // namespace voxtrav::interop

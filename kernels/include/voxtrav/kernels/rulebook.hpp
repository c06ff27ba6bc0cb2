// Kernel maps ("rulebooks"): which input row feeds which output row through which kernel weight.
//
// Theory of operation
// -------------------
// A sparse convolution computes, for every output coordinate o,
//     y[o] = bias + sum over kernel offsets d, over inputs i paired with (o, d):  W[d] * x[i].
// The rulebook lists those pairs grouped by offset: for offset index k, the pairs
// [offset_begin[k], offset_begin[k+1]) say "input row in[p] contributes to output row out[p] with
// weight matrix W[k]". Within one offset every output row appears at most once, so the pairs of one
// offset can be processed in any order and in blocks without write conflicts (the compute kernels
// rely on this). Pairs of one offset are in ascending input row order and, because d is fixed and
// the coordinate maps are strictly monotone, also in strictly ascending output row order (the
// kernels' output tiling relies on this; hand-made rulebooks must keep both properties).
//
// Kernel offsets. For kernel size k, per axis D_k = {-(k-1)/2, ..., k/2} (integer division):
//   k = 1: {0}   k = 2: {0, 1}   k = 3: {-1, 0, 1}   k = 4: {-1, 0, 1, 2}
// and the offset index of d = (dx, dy, dz) is ((dx - m) * k + (dy - m)) * k + (dz - m), m = -(k-1)/2.
// Weights are stored [kvol][Cout][Cin] in that offset order (kvol = k^3).
//
// The kinds (MinkowskiEngine's conventions, re-derived here):
//  - Strided (stride 2, k = 2, 3, 4), level s -> s+1. Output set = { floor(i / 2) : i in input }
//    (each coarse cell that has at least one child). Output o reads input 2o + d for d in D_k^3, if
//    present. k = 2 is the exact 2x2x2 pooling footprint; k = 4 reaches one fine cell beyond the
//    footprint on the low side and one on the high side.
//  - Transposed, generative (stride 2, k = 2, 4), level s -> s-1. Every input c creates every child
//    the kernel reaches: output set = { 2c + d : c in input, d in D_k^3 } (clipped to the grid when
//    bounded), and output 2c + d reads input c with weight W[d]. This is the exact transpose of the
//    strided pairing, so a strided k4 conv followed by a transposed k4 conv restores the footprint.
//  - Submanifold (k = 1, 3), same level: output set = input set, o reads o + d if present.
//  - Union (skip additions): U = A u B, with maps from A's and B's rows into U (the missing side
//    contributes zeros).
//  - Prune: keep the rows whose keep mask is non-zero; the map gives each kept row's old index.
//
// Construction cost: strided maps are built from the input side (each fine voxel reaches 1-2
// coarse cells per axis, so at most 8 lookups for k = 4 instead of 64 per output) into a dense
// index volume with the lookup inlined; the output set is produced in sorted order by marking a
// bitmap and scanning it. One lookup pass appends (offset, in, out) candidates to a scratch list
// and counts them per offset; a second, lookup-free pass scatters them into the offset groups.
//
// Allocation and reuse: a RulebookBuilder, the CoordSets and the Rulebooks are meant to live
// across frames. Their buffers only grow; rebuilding for a frame no larger than an earlier one does
// not allocate. Thread-safety: a builder is used by one thread at a time; finished Rulebooks are
// immutable inputs to any number of concurrent kernel Runs.
#pragma once

#include <cstdint>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/coords.hpp"

namespace voxtrav::kernels {

enum class RulebookKind : std::uint8_t { kStrided, kTransposed, kSubmanifold };

// Lowest per-axis offset of kernel size k: -(k-1)/2.
constexpr int KernelOffsetMin(int kernel) noexcept { return -((kernel - 1) / 2); }
// Offset index of (dx, dy, dz) for kernel size k (see the convention above).
constexpr int KernelOffsetIndex(int kernel, int dx, int dy, int dz) noexcept {
  return ((dx - KernelOffsetMin(kernel)) * kernel + (dy - KernelOffsetMin(kernel))) * kernel +
         (dz - KernelOffsetMin(kernel));
}

struct Rulebook {
  RulebookKind kind = RulebookKind::kSubmanifold;
  int kernel = 1;  // kernel size per axis
  int kvol = 1;    // kernel^3 = number of weight matrices
  int in_level = 0, out_level = 0;
  std::int32_t n_in = 0;   // rows of the input tensor
  std::int32_t n_out = 0;  // rows of the output tensor
  std::vector<std::int32_t> offset_begin;  // kvol + 1 entries
  std::vector<std::int32_t> in;            // input row of each pair
  std::vector<std::int32_t> out;           // output row of each pair

  std::int32_t pairs() const noexcept { return static_cast<std::int32_t>(in.size()); }
};

// Builds rulebooks (and the output coordinate sets they imply) for one grid. Holds one coordinate
// index per level, reused across calls. Not thread-safe; one builder per thread.
class RulebookBuilder {
 public:
  // Allocates the per-level indexes. `expected_voxels` pre-sizes hash tables and the candidate
  // scratch of strided maps, so strided frames of up to that many voxels do not allocate even the
  // first time; other buffers (and the Rulebooks' own arrays) grow on first use and are then reused.
  explicit RulebookBuilder(const GridBounds& bounds, std::int32_t expected_voxels = 16384);

  const GridBounds& bounds() const noexcept { return bounds_; }

  // Strided stride-2 convolution map, kernel 2, 3 or 4; *out receives the level+1 coordinates.
  Status Strided(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb);
  // Generative transposed stride-2 map, kernel 2 or 4; in.level >= 1; *out gets level-1 coords.
  Status Transposed(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb);
  // Same-resolution map, kernel 1 or 3 (submanifold: output set = input set).
  Status Submanifold(const CoordSet& in, int kernel, Rulebook* rb);

 private:
  Status CheckLevel(const CoordSet& set) const noexcept;
  void GrowCandidates(std::size_t n);  // the candidate arrays only grow

  GridBounds bounds_;
  CoordIndex index_[kMaxLevel + 1];
  std::vector<std::int32_t> counts_;
  // Candidate pairs of the lookup pass, in emission order; sized for the worst case of the largest
  // frame so far (see rulebook.cpp).
  std::vector<std::uint8_t> cand_k_;
  std::vector<std::int32_t> cand_in_, cand_out_;
};

// U = A u B (same level), sorted. map_a[i] = row of A's row i in U; likewise map_b.
Status UnionCoords(const CoordSet& a, const CoordSet& b, CoordSet* u, std::vector<std::int32_t>* map_a,
                   std::vector<std::int32_t>* map_b);

// Keeps the rows of `in` whose keep[i] != 0 (keep has in.size() entries). kept[j] = old row of the
// j-th kept coordinate. *out stays sorted.
Status PruneCoords(const CoordSet& in, const std::uint8_t* keep, CoordSet* out,
                   std::vector<std::int32_t>* kept);

}  // namespace voxtrav::kernels

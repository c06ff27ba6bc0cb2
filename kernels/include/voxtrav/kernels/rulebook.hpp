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
// Strided offset masks on a bounded grid are read output by output from a level-0 occupancy
// bitmap (k consecutive z bits per (dx, dy)). Transposed k2 maps need no index: every output has
// exactly one parent, and one walk over the sorted input in (x run, dx, y run, dy, z, dz) order
// yields the output set sorted and the pairs in order.
//
// Capacity: the output sets and rulebooks have fixed capacities (arena spans of a planned executor,
// or owned memory from the Owning factories); the *Capacity functions below give the worst case of
// each map for a given input size, which is what a memory plan reserves. A builder allocates its
// indexes and candidate scratch once, at construction; building never allocates, and an output
// (or the scratch) too small for the map fails with kBudgetExceeded before anything is written.
// Threads: a builder given a WorkerPool (SetPool) runs its data-parallel passes on it (input
// validation, strided maps and offset masks, the transposed kernel-2 map; see rulebook.cpp), with the same
// results as without one; the other maps stay on the calling thread.
// Thread-safety: a builder is used by one thread at a time; finished Rulebooks are immutable inputs
// to any number of concurrent kernel Runs.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/coords.hpp"

namespace voxtrav::kernels {

class WorkerPool;

enum class RulebookKind : std::uint8_t { kStrided, kTransposed, kSubmanifold };

// Lowest per-axis offset of kernel size k: -(k-1)/2.
constexpr int KernelOffsetMin(int kernel) noexcept { return -((kernel - 1) / 2); }
// Offset index of (dx, dy, dz) for kernel size k (see the convention above).
constexpr int KernelOffsetIndex(int kernel, int dx, int dy, int dz) noexcept {
  return ((dx - KernelOffsetMin(kernel)) * kernel + (dy - KernelOffsetMin(kernel))) * kernel +
         (dz - KernelOffsetMin(kernel));
}

// Largest kernel volume of any map (kernel 4: 4^3).
constexpr int kMaxKernelVolume = 64;

struct Rulebook {
  RulebookKind kind = RulebookKind::kSubmanifold;
  int kernel = 1;  // kernel size per axis
  int kvol = 1;    // kernel^3 = number of weight matrices
  int in_level = 0, out_level = 0;
  std::int32_t n_in = 0;   // rows of the input tensor
  std::int32_t n_out = 0;  // rows of the output tensor
  std::array<std::int32_t, kMaxKernelVolume + 1> offset_begin{};  // the first kvol + 1 are used
  FixedBuffer<std::int32_t> in;   // input row of each pair
  FixedBuffer<std::int32_t> out;  // output row of each pair

  std::int32_t pairs() const noexcept { return static_cast<std::int32_t>(in.size()); }

  // A rulebook owning room for `max_pairs` pairs (allocates: set-up and tools).
  static Rulebook Owning(std::size_t max_pairs);
};

// Worst case of one map: output voxels and pairs, given the input's voxel count and the most
// voxels the output level can hold (its cell count when bounded).
struct MapCapacity {
  std::size_t out_voxels = 0;
  std::size_t pairs = 0;
};
// Strided kernel k: every input feeds one output and at most ceil(k/2)^3 pairs; every output reads
// at most k^3 inputs.
MapCapacity StridedCapacity(std::size_t in_voxels, int kernel, std::size_t out_level_cells) noexcept;
// Transposed kernel k: every input makes at most k^3 outputs and pairs; every output reads at most
// (k/2)^3 inputs.
MapCapacity TransposedCapacity(std::size_t in_voxels, int kernel, std::size_t out_level_cells) noexcept;
// Submanifold kernel k: the input set, at most k^3 pairs per voxel.
MapCapacity SubmanifoldCapacity(std::size_t voxels, int kernel) noexcept;

// Builds rulebooks (and the output coordinate sets they imply) for one grid. Holds one coordinate
// index per level, reused across calls. Not thread-safe; one builder per thread.
class RulebookBuilder {
 public:
  // Allocates the per-level indexes (hash tables sized for `expected_voxels`) and the candidate
  // scratch for maps of up to `max_pairs` pairs (0: kMaxKernelVolume per expected voxel, enough for
  // any map of expected_voxels inputs) and, for a bounded grid, a level-0 occupancy bitmap (one
  // bit per cell, StridedOffsetMasks'); nothing allocates afterwards.
  explicit RulebookBuilder(const GridBounds& bounds, std::int32_t expected_voxels = 16384,
                           std::size_t max_pairs = 0);

  const GridBounds& bounds() const noexcept { return bounds_; }
  std::size_t max_pairs() const noexcept { return cand_in_.capacity(); }
  // The pool the data-parallel passes run on (borrowed; nullptr: none). Owner thread only; the
  // pool's owner must be the thread that calls the builder.
  void SetPool(WorkerPool* pool) noexcept { pool_ = pool; }
  static constexpr std::int32_t kMaxChunks = 64;  // chunks of one parallel pass

  // Strided stride-2 convolution map, kernel 2, 3 or 4; *out receives the level+1 coordinates.
  Status Strided(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb) noexcept;
  // Strided(in, kernel, out, rb)'s output set, and in place of its pairs one offset mask per
  // output row: bit k of (*masks)[o] is set iff that rulebook has a pair (k, i, o) for some input
  // i (kernel^3 <= 64 bits). When every input row holds the same features (the network's constant
  // 1-channel input), a convolution needs only these (SparseConvI8::RunConstantInput), and
  // building them skips the pair lists. *masks is resized to out's size; kBudgetExceeded past
  // out's or masks' capacity.
  Status StridedOffsetMasks(const CoordSet& in, int kernel, CoordSet* out, FixedBuffer<std::uint64_t>* masks) noexcept;
  // Generative transposed stride-2 map, kernel 2 or 4; in.level >= 1; *out gets level-1 coords.
  Status Transposed(const CoordSet& in, int kernel, CoordSet* out, Rulebook* rb) noexcept;
  // Same-resolution map, kernel 1 or 3 (submanifold: output set = input set).
  Status Submanifold(const CoordSet& in, int kernel, Rulebook* rb) noexcept;

 private:
  Status CheckLevel(const CoordSet& set) const noexcept;
  // Transposed, kernel 2 (in checked): every output has one pair, its parent, so the sorted set and
  // the pairs come from one ordered walk over the sorted input, without an index.
  Status TransposedK2(const CoordSet& in, CoordSet* out, Rulebook* rb) noexcept;
  // Strided's checks and output set: *out = the level+1 cells with a child, indexed at index_.
  Status StridedOutputs(const CoordSet& in, int kernel, CoordSet* out) noexcept;
  // kBudgetExceeded unless the scratch and *rb hold `pairs` pairs.
  Status CheckRoom(std::size_t pairs, const Rulebook& rb) const noexcept;

  GridBounds bounds_;
  CoordIndex index_[kMaxLevel + 1];
  std::array<std::int32_t, kMaxKernelVolume> counts_{};
  // Candidate pairs of the lookup pass, in emission order (see rulebook.cpp).
  FixedBuffer<std::uint8_t> cand_k_;
  FixedBuffer<std::int32_t> cand_in_, cand_out_;
  // Bounded grids: one bit per level-0 cell in linear order, between two zero words; all zero
  // between calls (StridedOffsetMasks marks its input there and clears it).
  FixedBuffer<std::uint64_t> occupancy_;
  WorkerPool* pool_ = nullptr;
  // Parallel transposed k2: each chunk's first input row, per-offset counts (then cursors) and
  // first output row.
  std::array<std::int32_t, kMaxChunks + 1> chunk_start_{}, chunk_rows_{};
  std::array<std::int32_t, kMaxChunks * 8> chunk_counts_{};
  // Parallel strided maps: per chunk, its pair count (then cursor) in every offset group.
  std::array<std::int32_t, kMaxChunks * kMaxKernelVolume> strided_counts_{};
};

// U = A u B (same level), sorted. map_a[i] = row of A's row i in U; likewise map_b. Fails with
// kBudgetExceeded if U or a map exceeds its capacity. With a pool (owner thread only), large sets
// are merged in chunks cut at common coordinates: the same result.
Status UnionCoords(const CoordSet& a, const CoordSet& b, CoordSet* u, FixedBuffer<std::int32_t>* map_a,
                   FixedBuffer<std::int32_t>* map_b, WorkerPool* pool = nullptr) noexcept;

// Keeps the rows of `in` whose keep[i] != 0 (keep has in.size() entries). kept[j] = old row of the
// j-th kept coordinate. *out stays sorted. Fails with kBudgetExceeded past out's or kept's capacity.
// With a pool (owner thread only), large sets are counted and written in chunks: the same result.
Status PruneCoords(const CoordSet& in, const std::uint8_t* keep, CoordSet* out,
                   FixedBuffer<std::int32_t>* kept, WorkerPool* pool = nullptr) noexcept;

}  // namespace voxtrav::kernels

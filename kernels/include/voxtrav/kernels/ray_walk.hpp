// Ray walk kernels: prepare a scan's rays as voxel chains, and mark the chains in a scratch
// bitmap.
//
// This is the inner loop of the occupancy map's scan integration (runtime/map): every ray of a scan
// is an exact integer Amanatides-Woo walk from its origin voxel to its end voxel, and the voxels it
// crosses are marked in a per-thread bitmap (one bit per voxel). Two kernels per variant:
//  - PrepChains turns rays (world metres) into WalkChains: the per-ray rules (kernels::
//    PrepareSegment: range cut, no-return clearing, skips) and the integer walk state
//    (kernels::SegmentWalker::Init), exactly; the scalar variant is those two functions in a loop.
//  - MarkChains steps and marks (below).
//
// Semantics (the scalar variant is the specification; every variant marks exactly the same bits):
//   lin = chain.lin; t = chain.t
//   repeat chain.steps times:
//     set bit lin of `miss`
//     a = 0 if t[0] <= t[1] and t[0] <= t[2]; else 1 if t[1] <= t[2]; else 2   (ties: x, y, z)
//     t[a] += chain.dt[a]; lin += chain.stride[a]
//   if chain.hit: set bit lin of `miss` and of `hit`
// so the first `steps` voxels of the chain are marked as misses and the last one (the end voxel)
// as a hit only when the ray ended in a return.
//
// Contract on every chain (the map's SegmentWalker guarantees it; the kernels do not check):
//  - an axis that never steps has t = UINT64_MAX (kNeverSteps) and is not chosen within `steps`;
//  - on an axis that steps, t + steps * dt < 2^63 (the SIMD variants compare as signed 64-bit);
//  - every bit index the chain reaches lies inside both bitmaps;
//  - `junk_bit` is a bit index inside both bitmaps that the caller never reads: idle SIMD lanes
//    write it instead of branching.
//
// Theory of operation (SIMD variants): lanes (8 for avx2, 4 for neon) walk independent chains in
// lock step, one voxel per
// lane per iteration, without branches on the step axis (a compare-and-blend picks the axis).
// When a lane's chain ends, that lane alone is finished (its hit bit set) and refilled with the
// next chain by blending broadcast values into the state vectors (no round trip through memory).
// Marking stays scalar (a byte read-modify-write per voxel, from a stored copy of the lane
// indices). The point is the branch: the scalar walk's axis choice is a data-dependent branch
// that mispredicts on oblique rays; the lanes replace it with blends.
//
// Variants (the registry's ray_walk lines): scalar (reference), avx2 (8 lanes as two 256-bit
// halves; also used by avx512vnni: AVX-512 lanes did not pay), neon (4 lanes as two 128-bit halves;
// also used by neondot). PrepChains: scalar, avx2 (4 rays per step in 256-bit doubles), neon (2
// rays per step).
//
// Allocation: none. Thread-safety: MarkChains may run concurrently on distinct bitmaps, PrepChains
// on distinct outputs.
//
// Like dispatch.hpp this header holds plain structs and declarations only: the per-ISA files
// include it (see src/sparse_conv/sparse_conv_ops.hpp for why). Include voxtrav/common/status.hpp to
// call ResolveRayWalk.
#pragma once

#include <cstddef>
#include <cstdint>

#include "voxtrav/kernels/dispatch.hpp"

namespace voxtrav {
class Status;
}

namespace voxtrav::kernels {

inline constexpr std::uint64_t kNeverSteps = ~std::uint64_t{0};

// One prepared segment: the walk state of voxtrav::map::SegmentWalker in bitmap coordinates.
struct WalkChain {
  std::int64_t lin = 0;                // bit index of the start voxel
  std::uint64_t t[3] = {0, 0, 0};      // scaled parametric distance to the next boundary per axis
  std::uint64_t dt[3] = {0, 0, 0};     // its increment per crossing
  std::int64_t stride[3] = {0, 0, 0};  // signed bit-index change of one step along each axis
  std::uint32_t steps = 0;             // number of steps (Manhattan distance start -> end)
  std::uint32_t hit = 0;               // 1: the end voxel is a hit
};

// One ray of a scan. World frame, metres. (voxtrav::map::ScanRay.)
struct ScanRay {
  float ox = 0.0f, oy = 0.0f, oz = 0.0f;  // sensor origin at this point's firing time
  float ex = 0.0f, ey = 0.0f, ez = 0.0f;  // return point; for a no-return beam any point != origin
                                          // along the beam
  std::uint32_t no_return = 0;            // 1: the beam had no return (clears, never hits)
};

// How PrepChains turns rays into chains of a bitmap: voxel v (voxel units: world metres *
// inv_res, floored) is bit ((v.z - lo[2]) * ny + (v.y - lo[1])) * nx + (v.x - lo[0]).
// Contract: every ray that is not skipped has both voxels of its segment inside that bitmap, and
// |b - a| <= 4096 voxels per axis (the map places its scratch cube so).
struct RayPrepParams {
  double inv_res = 1.0;        // 1 / voxel edge, 1/m
  double range_m = 0.0;        // returns farther than this are cut here (no hit)
  double clear_range_m = 0.0;  // no-return beams clear this far; <= 0: they are skipped
  double grid_limit = 0.0;     // a segment end with |coordinate| >= this (voxels) is skipped;
                               // at most 2^22 (SegmentWalker's range, which the SIMD variants
                               // rely on: floor(a * 256) must fit 32 bits)
  std::int32_t lo[3] = {0, 0, 0};
  std::int32_t nx = 0, ny = 0;
  Variant* ran = nullptr;  // if not null, the variant's code writes its own id here
};

// What PrepChains counted; added to (box: grown) across calls.
struct RayPrepStats {
  std::uint64_t skipped = 0;
  std::uint64_t cut = 0;
  std::uint64_t no_return_cleared = 0;
  // Box of the start and end voxels of the chains written (voxel units; empty: lo > hi).
  std::int32_t box_lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX};
  std::int32_t box_hi[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
};

struct WalkBitmaps {
  std::uint8_t* miss = nullptr;
  std::uint8_t* hit = nullptr;
  std::int64_t junk_bit = 0;  // see the contract above
  Variant* ran = nullptr;     // if not null, the variant's code writes its own id here
};

using MarkChainsFn = void (*)(const WalkChain* chains, std::size_t count,
                              const WalkBitmaps& bitmaps) noexcept;
// Writes the chains of the rays that are not skipped to out[0 .. returned count), in ray order
// (out holds `count`), and adds to *stats. Semantics: for each ray, kernels::PrepareSegment, then
// kernels::SegmentWalker::Init(a, b) and ToWalkChain (segment_walker.hpp) with the start voxel's
// bit index and strides {1, nx, nx * ny}.
using PrepChainsFn = std::size_t (*)(const ScanRay* rays, std::size_t count,
                                     const RayPrepParams& params, WalkChain* out,
                                     RayPrepStats* stats) noexcept;

struct RayWalkKernel {
  // The code that runs: FamilyVariant(Family::kRayWalk, requested), e.g. avx2 for avx512vnni and
  // neon for neondot. Both kernels report it through `ran`.
  Variant variant = Variant::kScalar;
  MarkChainsFn mark = nullptr;
  PrepChainsFn prep = nullptr;
};

// Plan: the ray walk for kernel variant `requested` (kUnsupported if that variant is not compiled
// in or this CPU cannot run it). Never allocates.
[[nodiscard]] Status ResolveRayWalk(Variant requested, RayWalkKernel* out) noexcept;

}  // namespace voxtrav::kernels

// Ray walk kernels: mark the voxel chains of many segments in a scratch bitmap.
//
// This is the inner loop of the occupancy map's scan integration (runtime/map): every ray of a scan
// is an exact integer Amanatides-Woo walk from its origin voxel to its end voxel, and the voxels it
// crosses are marked in a per-thread bitmap (one bit per voxel). The caller prepares each segment
// (voxtrav::map::SegmentWalker computes the start voxel and the integer walk state); the kernel
// only steps and marks.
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
// Variants: scalar (reference), avx2 (8 lanes as two 256-bit halves; also used by avx512vnni:
// AVX-512 lanes did not pay), neon (4 lanes as two 128-bit halves; also used by neondot).
//
// Allocation: none. Thread-safety: MarkChains may run concurrently on distinct bitmaps.
//
// Like dispatch.hpp this header holds plain structs and declarations only: the per-ISA files
// include it (see src/sparse_conv/variant_ops.hpp for why). Include voxtrav/common/status.hpp to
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

struct WalkBitmaps {
  std::uint8_t* miss = nullptr;
  std::uint8_t* hit = nullptr;
  std::int64_t junk_bit = 0;  // see the contract above
  Variant* ran = nullptr;     // if not null, the variant's code writes its own id here
};

using MarkChainsFn = void (*)(const WalkChain* chains, std::size_t count,
                              const WalkBitmaps& bitmaps) noexcept;

struct RayWalkKernel {
  Variant variant = Variant::kScalar;  // the code that runs (avx2 for avx512vnni, neon for neondot)
  MarkChainsFn mark = nullptr;
};

// Plan: the ray walk for kernel variant `requested` (kUnsupported if that variant is not compiled
// in or this CPU cannot run it). Never allocates.
[[nodiscard]] Status ResolveRayWalk(Variant requested, RayWalkKernel* out) noexcept;

// The ray-walk code a kernel variant maps to (avx512vnni -> avx2, neondot -> neon).
Variant RayWalkVariantFor(Variant v) noexcept;

}  // namespace voxtrav::kernels

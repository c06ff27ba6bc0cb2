// Internal interface between the ray-walk front end (ray_walk.cpp) and its per-ISA variants. The
// rules of src/sparse_conv/variant_ops.hpp apply: each variant lives in
// voxtrav::kernels::detail::<variant>, includes only this header, <cstddef>/<cstdint>/<cstring> and
// its intrinsics header, and defines no inline functions another unit could also instantiate.
// Exception: the scalar variant, built without ISA flags, also includes segment_walker.hpp (its
// PrepChains is PrepareSegment + SegmentWalker::Init, the specification).
#pragma once

#include <cstddef>
#include <cstdint>

#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::kernels::detail {

namespace scalar {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& params,
                       WalkChain* out, RayPrepStats* stats) noexcept;
}
namespace avx2 {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& params,
                       WalkChain* out, RayPrepStats* stats) noexcept;
}
namespace neon {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& params,
                       WalkChain* out, RayPrepStats* stats) noexcept;
}

}  // namespace voxtrav::kernels::detail

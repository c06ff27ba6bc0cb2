// Internal interface between the ray-walk front end (ray_walk.cpp) and its per-ISA variants (one
// source file and one registry line each; see src/registry.hpp for the shape every family shares).
// The rules of src/sparse_conv/sparse_conv_ops.hpp apply: each variant lives in
// voxtrav::kernels::detail::<variant>, defines `const RayWalkOps* RayWalk() noexcept` there, writes
// that namespace's `kSelf` to `ran` (if not null), includes only this header,
// <cstddef>/<cstdint>/<cstring> and its intrinsics header, and defines no inline functions another
// unit could also instantiate. Exception: a variant built without ISA flags (scalar) may also
// include segment_walker.hpp (the scalar PrepChains is PrepareSegment + SegmentWalker::Init, the
// specification).
#pragma once

#include "registry.hpp"
#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::kernels::detail {

struct RayWalkOps {
  MarkChainsFn mark;
  PrepChainsFn prep;
};

}  // namespace voxtrav::kernels::detail

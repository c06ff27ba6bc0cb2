// Internal interface between the ray-walk front end (ray_walk.cpp) and its per-ISA variants. The
// rules of src/sparse_conv/variant_ops.hpp apply: each variant lives in
// voxtrav::kernels::detail::<variant>, includes only this header, <cstddef>/<cstdint>/<cstring> and
// its intrinsics header, and defines no inline functions another unit could also instantiate.
#pragma once

#include <cstddef>
#include <cstdint>

#include "voxtrav/kernels/ray_walk.hpp"

namespace voxtrav::kernels::detail {

namespace scalar {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
}
namespace avx2 {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
}
namespace neon {
void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bitmaps) noexcept;
}

}  // namespace voxtrav::kernels::detail

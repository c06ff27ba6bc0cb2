// Scalar ray walk: the specification of MarkChains (see ray_walk.hpp), in plain C++.
#include <cstddef>
#include <cstdint>

#include "walk_variants.hpp"

namespace voxtrav::kernels::detail::scalar {

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = Variant::kScalar;
  std::uint8_t* const miss = bm.miss;
  for (std::size_t c = 0; c < count; ++c) {
    const WalkChain& ch = chains[c];
    std::int64_t lin = ch.lin;
    std::uint64_t tx = ch.t[0], ty = ch.t[1], tz = ch.t[2];
    for (std::uint32_t left = ch.steps; left != 0; --left) {
      miss[lin >> 3] = static_cast<std::uint8_t>(miss[lin >> 3] | (1u << (lin & 7)));
      if (tx <= ty && tx <= tz) {
        tx += ch.dt[0];
        lin += ch.stride[0];
      } else if (ty <= tz) {
        ty += ch.dt[1];
        lin += ch.stride[1];
      } else {
        tz += ch.dt[2];
        lin += ch.stride[2];
      }
    }
    if (ch.hit != 0) {
      miss[lin >> 3] = static_cast<std::uint8_t>(miss[lin >> 3] | (1u << (lin & 7)));
      bm.hit[lin >> 3] = static_cast<std::uint8_t>(bm.hit[lin >> 3] | (1u << (lin & 7)));
    }
  }
}

}  // namespace voxtrav::kernels::detail::scalar

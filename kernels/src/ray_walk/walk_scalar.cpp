// Scalar ray walk: the specification of MarkChains and PrepChains (see ray_walk.hpp), in plain
// C++.
#include <cstddef>
#include <cstdint>

#include "voxtrav/kernels/segment_walker.hpp"
#include "ray_walk_ops.hpp"

namespace voxtrav::kernels::detail::scalar {
namespace {

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = kSelf;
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

std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& p,
                       WalkChain* out, RayPrepStats* stats) noexcept {
  if (p.ran != nullptr) *p.ran = kSelf;
  const std::int64_t stride_axis[3] = {1, p.nx, static_cast<std::int64_t>(p.nx) * p.ny};
  SegmentWalker w;
  std::size_t n = 0;
  for (std::size_t r = 0; r < count; ++r) {
    double a[3], b[3];
    bool hit = false;
    if (!PrepareSegment(rays[r], p, a, b, &hit, stats)) continue;
    w.Init(a[0], a[1], a[2], b[0], b[1], b[2]);
    GrowBox(w, stats);
    out[n++] = ToWalkChain(w, BitIndex(p, w.start()), stride_axis, hit);
  }
  return n;
}

constexpr RayWalkOps kOps = {MarkChains, PrepChains};

}  // namespace

const RayWalkOps* RayWalk() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::scalar

// A throwaway ray-walk variant, built only into kernels_registry_test's own copy of the kernels by
// one registry line in tests/kernels/CMakeLists.txt: the proof that a new variant is this one file
// plus that one line (registry_test.cpp checks it is named, preferred, forced, dispatched and equal
// to the reference). It follows the rules of src/ray_walk/ray_walk_ops.hpp like a real variant.
// MarkChains walks the batch last chain first (the marked bits do not depend on the order);
// PrepChains is scalar's through its table (a variant may reuse another's code through pointers),
// reporting this variant.
#include <cstddef>
#include <cstdint>

#include "ray_walk/ray_walk_ops.hpp"

namespace voxtrav::kernels::detail {
namespace scalar {
const RayWalkOps* RayWalk() noexcept;
}

namespace throwaway {
namespace {

void Set(std::uint8_t* bits, std::int64_t i) {
  bits[i >> 3] = static_cast<std::uint8_t>(bits[i >> 3] | (1u << (i & 7)));
}

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = kSelf;
  for (std::size_t c = count; c-- > 0;) {
    const WalkChain& ch = chains[c];
    std::int64_t lin = ch.lin;
    std::uint64_t t[3] = {ch.t[0], ch.t[1], ch.t[2]};
    for (std::uint32_t s = 0; s < ch.steps; ++s) {
      Set(bm.miss, lin);
      const int a = t[0] <= t[1] && t[0] <= t[2] ? 0 : (t[1] <= t[2] ? 1 : 2);
      t[a] += ch.dt[a];
      lin += ch.stride[a];
    }
    if (ch.hit != 0) {
      Set(bm.miss, lin);
      Set(bm.hit, lin);
    }
  }
}

std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& p,
                       WalkChain* out, RayPrepStats* stats) noexcept {
  RayPrepParams q = p;
  q.ran = nullptr;
  const std::size_t n = scalar::RayWalk()->prep(rays, count, q, out, stats);
  if (p.ran != nullptr) *p.ran = kSelf;
  return n;
}

constexpr RayWalkOps kOps = {MarkChains, PrepChains};

}  // namespace

const RayWalkOps* RayWalk() noexcept { return &kOps; }

}  // namespace throwaway
}  // namespace voxtrav::kernels::detail

// AVX2 ray walk (compiled with -mavx2 for this file only): 8 chains in lock step, one 64-bit lane
// each, held in two 256-bit halves so every step has two independent dependency chains (measured
// 7% faster than one vector of 4 on the map benchmark; see the theory of operation in
// ray_walk.hpp).
//
// Per iteration: the 8 current voxels are marked (scalar byte read-modify-writes from a stored
// copy of the lane indices), then every lane steps: z-before-y is tz < ty (VPCMPGTQ), not-x is
// min(ty, tz) < tx, and the axis's t, dt and stride are chosen by AND / blend. Ties go to x, then
// y, exactly as the scalar rule. t is compared as signed 64-bit: the contract keeps stepping axes
// below 2^63 and a never-stepping axis (UINT64_MAX) is loaded as INT64_MAX. A lane whose remaining
// count reaches 0 is finished and refilled by blending broadcast values under a one-lane mask;
// lanes with nothing left walk in place on junk_bit (dt = stride = 0) until all are idle.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "walk_variants.hpp"

namespace voxtrav::kernels::detail::avx2 {
namespace {

constexpr int kLanes = 8;  // two vectors of 4
constexpr std::int64_t kIdleLeft = INT64_MAX;  // never reaches 0

struct Half {
  __m256i tx, ty, tz, dx, dy, dz, sx, sy, sz, lin, left;
};
struct State {
  Half h[2];
};

std::int64_t SignedT(std::uint64_t t) {
  return t == kNeverSteps ? INT64_MAX : static_cast<std::int64_t>(t);
}

void SetBit(std::uint8_t* bits, std::int64_t lin) {
  bits[lin >> 3] = static_cast<std::uint8_t>(bits[lin >> 3] | (1u << (lin & 7)));
}

__m256i Put(__m256i v, std::int64_t x, __m256i lane_mask) {
  return _mm256_blendv_epi8(v, _mm256_set1_epi64x(x), lane_mask);
}

// Loads chain `c` into the lane selected by `m`. Forced inline: GCC kept it out of line, and the
// call (spilling the state vectors) cost about 7% of the map's integration time.
[[gnu::always_inline]] inline void Load(Half* s, const WalkChain& c, __m256i m) {
  s->tx = Put(s->tx, SignedT(c.t[0]), m);
  s->ty = Put(s->ty, SignedT(c.t[1]), m);
  s->tz = Put(s->tz, SignedT(c.t[2]), m);
  s->dx = Put(s->dx, static_cast<std::int64_t>(c.dt[0]), m);
  s->dy = Put(s->dy, static_cast<std::int64_t>(c.dt[1]), m);
  s->dz = Put(s->dz, static_cast<std::int64_t>(c.dt[2]), m);
  s->sx = Put(s->sx, c.stride[0], m);
  s->sy = Put(s->sy, c.stride[1], m);
  s->sz = Put(s->sz, c.stride[2], m);
  s->lin = Put(s->lin, c.lin, m);
  s->left = Put(s->left, static_cast<std::int64_t>(c.steps), m);
}

// Parks the lane selected by `m` on junk_bit.
void Park(Half* s, std::int64_t junk_bit, __m256i m) {
  const __m256i z = _mm256_setzero_si256();
  s->tx = _mm256_blendv_epi8(s->tx, z, m);
  s->dx = _mm256_blendv_epi8(s->dx, z, m);
  s->sx = _mm256_blendv_epi8(s->sx, z, m);
  s->lin = Put(s->lin, junk_bit, m);
  s->left = Put(s->left, kIdleLeft, m);
}

}  // namespace

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = Variant::kAvx2;
  std::uint8_t* const miss = bm.miss;
  std::uint8_t* const hit = bm.hit;
  alignas(32) static const std::int64_t kLaneMask[4][4] = {
      {-1, 0, 0, 0}, {0, -1, 0, 0}, {0, 0, -1, 0}, {0, 0, 0, -1}};
  __m256i lane_mask[4];
  for (int k = 0; k < 4; ++k) {
    lane_mask[k] = _mm256_load_si256(reinterpret_cast<const __m256i*>(kLaneMask[k]));
  }
  std::size_t next = 0;
  auto next_walk = [&]() -> const WalkChain* {
    while (next < count) {
      const WalkChain& c = chains[next++];
      if (c.steps != 0) return &c;
      if (c.hit != 0) {
        SetBit(miss, c.lin);
        SetBit(hit, c.lin);
      }
    }
    return nullptr;
  };
  State s;
  for (Half& h : s.h) {
    h.tx = h.ty = h.tz = h.dx = h.dy = h.dz = h.sx = h.sy = h.sz = _mm256_setzero_si256();
    h.lin = _mm256_set1_epi64x(bm.junk_bit);
    h.left = _mm256_set1_epi64x(kIdleLeft);
  }
  std::uint32_t lane_hit[kLanes] = {};
  int busy = 0;
  for (int k = 0; k < kLanes; ++k) {
    const WalkChain* c = next_walk();
    if (c == nullptr) break;
    Load(&s.h[k >> 2], *c, lane_mask[k & 3]);
    lane_hit[k] = c->hit;
    ++busy;
  }
  const __m256i one = _mm256_set1_epi64x(1);
  const __m256i zero = _mm256_setzero_si256();
  alignas(32) std::int64_t at[kLanes];
  while (busy > 0) {
    _mm256_store_si256(reinterpret_cast<__m256i*>(at), s.h[0].lin);
    _mm256_store_si256(reinterpret_cast<__m256i*>(at + 4), s.h[1].lin);
    for (int k = 0; k < kLanes; ++k) SetBit(miss, at[k]);
    unsigned done = 0;
    for (int j = 0; j < 2; ++j) {
      Half& h = s.h[j];
      const __m256i z_before_y = _mm256_cmpgt_epi64(h.ty, h.tz);
      const __m256i tyz = _mm256_blendv_epi8(h.ty, h.tz, z_before_y);
      const __m256i not_x = _mm256_cmpgt_epi64(h.tx, tyz);
      h.tx = _mm256_add_epi64(h.tx, _mm256_andnot_si256(not_x, h.dx));
      h.ty = _mm256_add_epi64(h.ty, _mm256_and_si256(h.dy, _mm256_andnot_si256(z_before_y, not_x)));
      h.tz = _mm256_add_epi64(h.tz, _mm256_and_si256(h.dz, _mm256_and_si256(z_before_y, not_x)));
      h.lin = _mm256_add_epi64(
          h.lin, _mm256_blendv_epi8(h.sx, _mm256_blendv_epi8(h.sy, h.sz, z_before_y), not_x));
      h.left = _mm256_sub_epi64(h.left, one);
      done |= static_cast<unsigned>(
                  _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_cmpeq_epi64(h.left, zero))))
              << (4 * j);
    }
    if (done == 0) continue;
    _mm256_store_si256(reinterpret_cast<__m256i*>(at), s.h[0].lin);
    _mm256_store_si256(reinterpret_cast<__m256i*>(at + 4), s.h[1].lin);
    while (done != 0) {
      const int k = __builtin_ctz(done);
      done &= done - 1;
      if (lane_hit[k] != 0) {
        SetBit(miss, at[k]);
        SetBit(hit, at[k]);
      }
      const WalkChain* c = next_walk();
      if (c != nullptr) {
        Load(&s.h[k >> 2], *c, lane_mask[k & 3]);
        lane_hit[k] = c->hit;
      } else {
        Park(&s.h[k >> 2], bm.junk_bit, lane_mask[k & 3]);
        lane_hit[k] = 0;
        --busy;
      }
    }
  }
}

}  // namespace voxtrav::kernels::detail::avx2

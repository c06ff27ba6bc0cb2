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
//
// PrepChains: 4 rays per step, one per 64-bit lane. The per-ray rules of PrepareSegment run as
// the same double operations in the same order (no FMA: the project builds with
// -ffp-contract=off), with the branches turned into masks; SegmentWalker::Init's integers fit
// 32-bit lanes (|floor(a * 256)| < 2^30) except the walk's t and dt, which are built in 64-bit
// lanes from 32 x 32 -> 64-bit products (VPMULUDQ: |d| < 2^21 per axis, so t < 2^50). The
// chains of the rays that are kept are then written one by one from stored lanes.
#include <immintrin.h>

#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ray_walk_ops.hpp"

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

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = kSelf;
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

std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& p,
                       WalkChain* out, RayPrepStats* stats) noexcept {
  if (p.ran != nullptr) *p.ran = kSelf;
  const __m256d abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(INT64_MAX));
  const __m256d dbl_max = _mm256_set1_pd(DBL_MAX);
  const __m256d limit = _mm256_set1_pd(p.grid_limit);
  const __m256d inv = _mm256_set1_pd(p.inv_res);
  const __m256d range2 = _mm256_set1_pd(p.range_m * p.range_m);
  const __m256d range = _mm256_set1_pd(p.range_m);
  const __m256d clear_range = _mm256_set1_pd(p.clear_range_m);
  const __m256d sub = _mm256_set1_pd(256.0);  // SegmentWalker::kSubvoxel
  const bool clears = p.clear_range_m > 0.0;
  const __m128i lo0 = _mm_set1_epi32(p.lo[0]), lo1 = _mm_set1_epi32(p.lo[1]);
  const __m128i lo2 = _mm_set1_epi32(p.lo[2]);
  const __m128i ny = _mm_set1_epi32(p.ny);
  const __m256i nx = _mm256_set1_epi64x(p.nx);
  const std::int64_t stride_axis[3] = {1, p.nx, static_cast<std::int64_t>(p.nx) * p.ny};
  const __m128i zero32 = _mm_setzero_si128();
  __m128i box_lo[3], box_hi[3];
  for (int k = 0; k < 3; ++k) {
    box_lo[k] = _mm_set1_epi32(INT32_MAX);
    box_hi[k] = _mm_set1_epi32(INT32_MIN);
  }
  alignas(32) std::int64_t lane_lin[4], lane_t[3][4], lane_dt[3][4], lane_stride[3][4];
  alignas(16) std::int32_t lane_steps[4];
  std::uint64_t skipped = 0, cut = 0, cleared = 0;
  std::size_t n = 0;
  for (std::size_t base = 0; base < count; base += 4) {
    const std::size_t left = count - base;
    const int lanes = left < 4 ? static_cast<int>(left) : 4;
    // Missing lanes repeat ray 0 and are masked out.
    const ScanRay& r0 = rays[base];
    const ScanRay& r1 = rays[base + (lanes > 1 ? 1 : 0)];
    const ScanRay& r2 = rays[base + (lanes > 2 ? 2 : 0)];
    const ScanRay& r3 = rays[base + (lanes > 3 ? 3 : 0)];
    const __m256d o[3] = {_mm256_cvtps_pd(_mm_set_ps(r3.ox, r2.ox, r1.ox, r0.ox)),
                          _mm256_cvtps_pd(_mm_set_ps(r3.oy, r2.oy, r1.oy, r0.oy)),
                          _mm256_cvtps_pd(_mm_set_ps(r3.oz, r2.oz, r1.oz, r0.oz))};
    const __m256d e[3] = {_mm256_cvtps_pd(_mm_set_ps(r3.ex, r2.ex, r1.ex, r0.ex)),
                          _mm256_cvtps_pd(_mm_set_ps(r3.ey, r2.ey, r1.ey, r0.ey)),
                          _mm256_cvtps_pd(_mm_set_ps(r3.ez, r2.ez, r1.ez, r0.ez))};
    const __m256d no_return = _mm256_castsi256_pd(_mm256_cmpgt_epi64(
        _mm256_set_epi64x(r3.no_return, r2.no_return, r1.no_return, r0.no_return),
        _mm256_setzero_si256()));
    __m256d keep = _mm256_castsi256_pd(
        _mm256_cmpgt_epi64(_mm256_set1_epi64x(lanes), _mm256_set_epi64x(3, 2, 1, 0)));
    for (int k = 0; k < 3; ++k) {  // finite: |v| <= DBL_MAX (false for inf and NaN)
      keep = _mm256_and_pd(keep, _mm256_cmp_pd(_mm256_and_pd(o[k], abs_mask), dbl_max, _CMP_LE_OQ));
      keep = _mm256_and_pd(keep, _mm256_cmp_pd(_mm256_and_pd(e[k], abs_mask), dbl_max, _CMP_LE_OQ));
    }
    if (!clears) keep = _mm256_andnot_pd(no_return, keep);
    const __m256d d[3] = {_mm256_sub_pd(e[0], o[0]), _mm256_sub_pd(e[1], o[1]),
                          _mm256_sub_pd(e[2], o[2])};
    const __m256d dist2 = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(d[0], d[0]), _mm256_mul_pd(d[1], d[1])),
        _mm256_mul_pd(d[2], d[2]));
    // A no-return beam whose end equals its origin is skipped.
    keep = _mm256_andnot_pd(
        _mm256_andnot_pd(_mm256_cmp_pd(dist2, _mm256_setzero_pd(), _CMP_GT_OQ), no_return), keep);
    const __m256d hit = _mm256_andnot_pd(no_return, _mm256_cmp_pd(dist2, range2, _CMP_LE_OQ));
    const __m256d f =
        _mm256_div_pd(_mm256_blendv_pd(range, clear_range, no_return), _mm256_sqrt_pd(dist2));
    __m256d a[3], b[3];
    __m256d in = keep;
    for (int k = 0; k < 3; ++k) {
      const __m256d cut_end = _mm256_add_pd(o[k], _mm256_mul_pd(d[k], f));
      a[k] = _mm256_mul_pd(o[k], inv);
      b[k] = _mm256_mul_pd(_mm256_blendv_pd(cut_end, e[k], hit), inv);
      in = _mm256_and_pd(in, _mm256_cmp_pd(_mm256_and_pd(a[k], abs_mask), limit, _CMP_LT_OQ));
      in = _mm256_and_pd(in, _mm256_cmp_pd(_mm256_and_pd(b[k], abs_mask), limit, _CMP_LT_OQ));
    }
    const unsigned keep_bits = static_cast<unsigned>(_mm256_movemask_pd(keep));
    const unsigned nr_bits = static_cast<unsigned>(_mm256_movemask_pd(no_return));
    const unsigned hit_bits = static_cast<unsigned>(_mm256_movemask_pd(hit));
    const unsigned in_bits = static_cast<unsigned>(_mm256_movemask_pd(in));
    cleared += static_cast<unsigned>(__builtin_popcount(keep_bits & nr_bits));
    cut += static_cast<unsigned>(__builtin_popcount(keep_bits & ~nr_bits & ~hit_bits));
    skipped += static_cast<unsigned>(lanes - __builtin_popcount(in_bits));
    if (in_bits == 0) continue;

    // SegmentWalker::Init on the kept lanes (the others see a = b = 0).
    const __m128i out32 =  // -1 in lanes that are not kept
        _mm_cmpeq_epi32(_mm256_cvttpd_epi32(_mm256_and_pd(in, _mm256_set1_pd(1.0))), zero32);
    __m128i qa[3], start[3], step[3], factor[3];
    __m128i steps = zero32;
    for (int k = 0; k < 3; ++k) {
      qa[k] = _mm256_cvttpd_epi32(_mm256_round_pd(_mm256_mul_pd(_mm256_and_pd(a[k], in), sub),
                                                  _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
      const __m128i qb = _mm256_cvttpd_epi32(_mm256_round_pd(
          _mm256_mul_pd(_mm256_and_pd(b[k], in), sub), _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
      start[k] = _mm_srai_epi32(qa[k], 8);
      const __m128i end = _mm_srai_epi32(qb, 8);
      const __m128i diff = _mm_sub_epi32(end, start[k]);
      step[k] = _mm_sign_epi32(_mm_set1_epi32(1), diff);
      steps = _mm_add_epi32(steps, _mm_abs_epi32(diff));
      const __m128i still = _mm_cmpeq_epi32(diff, zero32);
      factor[k] = _mm_blendv_epi8(_mm_abs_epi32(_mm_sub_epi32(qb, qa[k])), _mm_set1_epi32(1), still);
      box_lo[k] = _mm_min_epi32(
          box_lo[k], _mm_blendv_epi8(_mm_min_epi32(start[k], end), _mm_set1_epi32(INT32_MAX), out32));
      box_hi[k] = _mm_max_epi32(
          box_hi[k], _mm_blendv_epi8(_mm_max_epi32(start[k], end), _mm_set1_epi32(INT32_MIN), out32));
    }
    const __m256i factor64[3] = {_mm256_cvtepu32_epi64(factor[0]), _mm256_cvtepu32_epi64(factor[1]),
                                 _mm256_cvtepu32_epi64(factor[2])};
    for (int k = 0; k < 3; ++k) {
      // Common denominator of axis k: the product of the other axes' factors (< 2^42).
      const __m256i others = _mm256_mul_epu32(factor64[k == 0 ? 1 : 0], factor64[k == 2 ? 1 : 2]);
      const __m128i base_q = _mm_slli_epi32(start[k], 8);
      const __m128i up = _mm_cmpgt_epi32(step[k], zero32);
      const __m128i down = _mm_cmpgt_epi32(zero32, step[k]);
      const __m128i dist = _mm_blendv_epi8(
          _mm_sub_epi32(qa[k], base_q), _mm_sub_epi32(_mm_add_epi32(base_q, _mm_set1_epi32(256)), qa[k]),
          up);
      const __m256i dist64 = _mm256_cvtepu32_epi64(dist);
      const __m256i prod = _mm256_add_epi64(
          _mm256_mul_epu32(others, dist64),
          _mm256_slli_epi64(_mm256_mul_epu32(_mm256_srli_epi64(others, 32), dist64), 32));
      const __m256i down64 = _mm256_cvtepi32_epi64(down);  // -1 or 0
      const __m256i t = _mm256_sub_epi64(_mm256_slli_epi64(prod, 1), down64);
      const __m256i still64 = _mm256_cvtepi32_epi64(_mm_cmpeq_epi32(step[k], zero32));
      _mm256_store_si256(reinterpret_cast<__m256i*>(lane_t[k]), _mm256_or_si256(t, still64));
      _mm256_store_si256(reinterpret_cast<__m256i*>(lane_dt[k]),
                         _mm256_andnot_si256(still64, _mm256_slli_epi64(others, 9)));
      const __m256i s = _mm256_andnot_si256(still64, _mm256_set1_epi64x(stride_axis[k]));
      _mm256_store_si256(reinterpret_cast<__m256i*>(lane_stride[k]),
                         _mm256_sub_epi64(_mm256_xor_si256(s, down64), down64));
    }
    const __m128i yz =
        _mm_add_epi32(_mm_mullo_epi32(_mm_sub_epi32(start[2], lo2), ny), _mm_sub_epi32(start[1], lo1));
    _mm256_store_si256(reinterpret_cast<__m256i*>(lane_lin),
                       _mm256_add_epi64(_mm256_mul_epu32(_mm256_cvtepu32_epi64(yz), nx),
                                        _mm256_cvtepi32_epi64(_mm_sub_epi32(start[0], lo0))));
    _mm_store_si128(reinterpret_cast<__m128i*>(lane_steps), steps);
    for (unsigned bits = in_bits; bits != 0; bits &= bits - 1) {
      const int i = __builtin_ctz(bits);
      WalkChain& c = out[n++];
      c.lin = lane_lin[i];
      for (int k = 0; k < 3; ++k) {
        c.t[k] = static_cast<std::uint64_t>(lane_t[k][i]);
        c.dt[k] = static_cast<std::uint64_t>(lane_dt[k][i]);
        c.stride[k] = lane_stride[k][i];
      }
      c.steps = static_cast<std::uint32_t>(lane_steps[i]);
      c.hit = (hit_bits >> i) & 1u;
    }
  }
  stats->skipped += skipped;
  stats->cut += cut;
  stats->no_return_cleared += cleared;
  alignas(16) std::int32_t lo[4], hi[4];
  for (int k = 0; k < 3; ++k) {
    _mm_store_si128(reinterpret_cast<__m128i*>(lo), box_lo[k]);
    _mm_store_si128(reinterpret_cast<__m128i*>(hi), box_hi[k]);
    for (int i = 0; i < 4; ++i) {
      if (lo[i] < stats->box_lo[k]) stats->box_lo[k] = lo[i];
      if (hi[i] > stats->box_hi[k]) stats->box_hi[k] = hi[i];
    }
  }
  return n;
}

constexpr RayWalkOps kOps = {MarkChains, PrepChains};

}  // namespace

const RayWalkOps* RayWalk() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::avx2

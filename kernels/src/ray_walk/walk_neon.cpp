// NEON ray walk (AArch64 baseline Advanced SIMD, no extra flags): 4 chains in lock step, held as
// two 128-bit halves of two 64-bit lanes each, so every step has two independent dependency
// chains. The same algorithm as walk_avx2.cpp (see its header and ray_walk.hpp): CMGT on signed
// 64-bit t, BSL / AND / BIC to choose the axis, a one-lane mask to refill a finished lane, idle
// lanes parked on junk_bit.
//
// PrepChains: 2 rays per step, one per 64-bit lane, the same scheme as walk_avx2.cpp's: the
// per-ray rules of PrepareSegment as the same double operations in the same order (no FMA:
// -ffp-contract=off, and arm_neon.h's vmulq / vaddq are plain operators), branches as masks;
// the integers of SegmentWalker::Init in 64-bit lanes, products from UMULL (32 x 32 -> 64 bits).
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ray_walk_ops.hpp"

namespace voxtrav::kernels::detail::neon {
namespace {

constexpr int kLanes = 4;
constexpr std::int64_t kIdleLeft = INT64_MAX;

// Lanes 0, 1 in [0], lanes 2, 3 in [1].
struct State {
  int64x2_t tx[2], ty[2], tz[2], dx[2], dy[2], dz[2], sx[2], sy[2], sz[2], lin[2], left[2];
};

std::int64_t SignedT(std::uint64_t t) {
  return t == kNeverSteps ? INT64_MAX : static_cast<std::int64_t>(t);
}

void SetBit(std::uint8_t* bits, std::int64_t lin) {
  bits[lin >> 3] = static_cast<std::uint8_t>(bits[lin >> 3] | (1u << (lin & 7)));
}

// Writes x into lane k of v (a pair of halves).
void Put(int64x2_t* v, int k, std::int64_t x) {
  static const std::uint64_t kMask[2][2] = {{~std::uint64_t{0}, 0}, {0, ~std::uint64_t{0}}};
  const uint64x2_t m = vld1q_u64(kMask[k & 1]);
  v[k >> 1] = vbslq_s64(m, vdupq_n_s64(x), v[k >> 1]);
}

void Load(State* s, const WalkChain& c, int k) {
  Put(s->tx, k, SignedT(c.t[0]));
  Put(s->ty, k, SignedT(c.t[1]));
  Put(s->tz, k, SignedT(c.t[2]));
  Put(s->dx, k, static_cast<std::int64_t>(c.dt[0]));
  Put(s->dy, k, static_cast<std::int64_t>(c.dt[1]));
  Put(s->dz, k, static_cast<std::int64_t>(c.dt[2]));
  Put(s->sx, k, c.stride[0]);
  Put(s->sy, k, c.stride[1]);
  Put(s->sz, k, c.stride[2]);
  Put(s->lin, k, c.lin);
  Put(s->left, k, static_cast<std::int64_t>(c.steps));
}

void Park(State* s, int k, std::int64_t junk_bit) {
  Put(s->tx, k, 0);
  Put(s->dx, k, 0);
  Put(s->sx, k, 0);
  Put(s->lin, k, junk_bit);
  Put(s->left, k, kIdleLeft);
}

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = kSelf;
  std::uint8_t* const miss = bm.miss;
  std::uint8_t* const hit = bm.hit;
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
  for (int h = 0; h < 2; ++h) {
    s.tx[h] = s.ty[h] = s.tz[h] = s.dx[h] = s.dy[h] = s.dz[h] = vdupq_n_s64(0);
    s.sx[h] = s.sy[h] = s.sz[h] = vdupq_n_s64(0);
    s.lin[h] = vdupq_n_s64(bm.junk_bit);
    s.left[h] = vdupq_n_s64(kIdleLeft);
  }
  std::uint32_t lane_hit[kLanes] = {0, 0, 0, 0};
  int busy = 0;
  for (int k = 0; k < kLanes; ++k) {
    const WalkChain* c = next_walk();
    if (c == nullptr) break;
    Load(&s, *c, k);
    lane_hit[k] = c->hit;
    ++busy;
  }

  const int64x2_t one = vdupq_n_s64(1);
  std::int64_t at[kLanes];
  while (busy > 0) {
    vst1q_s64(at, s.lin[0]);
    vst1q_s64(at + 2, s.lin[1]);
    SetBit(miss, at[0]);
    SetBit(miss, at[1]);
    SetBit(miss, at[2]);
    SetBit(miss, at[3]);
    uint64x2_t done[2];
    for (int h = 0; h < 2; ++h) {
      const uint64x2_t z_before_y = vcgtq_s64(s.ty[h], s.tz[h]);
      const int64x2_t tyz = vbslq_s64(z_before_y, s.tz[h], s.ty[h]);
      const uint64x2_t not_x = vcgtq_s64(s.tx[h], tyz);
      const int64x2_t nx = vreinterpretq_s64_u64(not_x);
      s.tx[h] = vaddq_s64(s.tx[h], vbicq_s64(s.dx[h], nx));
      s.ty[h] = vaddq_s64(
          s.ty[h], vandq_s64(s.dy[h], vreinterpretq_s64_u64(vbicq_u64(not_x, z_before_y))));
      s.tz[h] = vaddq_s64(
          s.tz[h], vandq_s64(s.dz[h], vreinterpretq_s64_u64(vandq_u64(not_x, z_before_y))));
      s.lin[h] = vaddq_s64(
          s.lin[h], vbslq_s64(not_x, vbslq_s64(z_before_y, s.sz[h], s.sy[h]), s.sx[h]));
      s.left[h] = vsubq_s64(s.left[h], one);
      done[h] = vceqzq_s64(s.left[h]);
    }
    const uint64x2_t any = vorrq_u64(done[0], done[1]);
    if (vmaxvq_u32(vreinterpretq_u32_u64(any)) == 0) continue;
    vst1q_s64(at, s.lin[0]);
    vst1q_s64(at + 2, s.lin[1]);
    const bool lane_done[kLanes] = {vgetq_lane_u64(done[0], 0) != 0, vgetq_lane_u64(done[0], 1) != 0,
                                    vgetq_lane_u64(done[1], 0) != 0, vgetq_lane_u64(done[1], 1) != 0};
    for (int k = 0; k < kLanes; ++k) {
      if (!lane_done[k]) continue;
      if (lane_hit[k] != 0) {
        SetBit(miss, at[k]);
        SetBit(hit, at[k]);
      }
      const WalkChain* c = next_walk();
      if (c != nullptr) {
        Load(&s, *c, k);
        lane_hit[k] = c->hit;
      } else {
        Park(&s, k, bm.junk_bit);
        lane_hit[k] = 0;
        --busy;
      }
    }
  }
}

// Lane-wise a < b ? a : b and its max, for int64 (NEON has no 64-bit min / max).
int64x2_t Min64(int64x2_t a, int64x2_t b) { return vbslq_s64(vcltq_s64(a, b), a, b); }
int64x2_t Max64(int64x2_t a, int64x2_t b) { return vbslq_s64(vcgtq_s64(a, b), a, b); }

// a * b for lanes with a < 2^32 and b < 2^32, as 64-bit.
uint64x2_t Mul32(uint64x2_t a, uint64x2_t b) { return vmull_u32(vmovn_u64(a), vmovn_u64(b)); }

float64x2_t Pair(float a, float b) {
  const float v[2] = {a, b};
  return vcvt_f64_f32(vld1_f32(v));
}

std::size_t PrepChains(const ScanRay* rays, std::size_t count, const RayPrepParams& p,
                       WalkChain* out, RayPrepStats* stats) noexcept {
  if (p.ran != nullptr) *p.ran = kSelf;
  const float64x2_t dbl_max = vdupq_n_f64(1.7976931348623157e308);
  const float64x2_t limit = vdupq_n_f64(p.grid_limit);
  const float64x2_t inv = vdupq_n_f64(p.inv_res);
  const float64x2_t range2 = vdupq_n_f64(p.range_m * p.range_m);
  const float64x2_t range = vdupq_n_f64(p.range_m);
  const float64x2_t clear_range = vdupq_n_f64(p.clear_range_m);
  const float64x2_t sub = vdupq_n_f64(256.0);  // SegmentWalker::kSubvoxel
  const bool clears = p.clear_range_m > 0.0;
  const int64x2_t lo[3] = {vdupq_n_s64(p.lo[0]), vdupq_n_s64(p.lo[1]), vdupq_n_s64(p.lo[2])};
  const uint64x2_t nx = vdupq_n_u64(static_cast<std::uint64_t>(p.nx));
  const uint64x2_t ny = vdupq_n_u64(static_cast<std::uint64_t>(p.ny));
  const std::int64_t stride_axis[3] = {1, p.nx, static_cast<std::int64_t>(p.nx) * p.ny};
  const int64x2_t one = vdupq_n_s64(1);
  int64x2_t box_lo[3], box_hi[3];
  for (int k = 0; k < 3; ++k) {
    box_lo[k] = vdupq_n_s64(INT32_MAX);
    box_hi[k] = vdupq_n_s64(INT32_MIN);
  }
  std::int64_t lane_lin[2], lane_t[3][2], lane_dt[3][2], lane_stride[3][2], lane_steps[2];
  std::uint64_t skipped = 0, cut = 0, cleared = 0;
  std::size_t n = 0;
  for (std::size_t base = 0; base < count; base += 2) {
    const bool two = count - base > 1;
    const ScanRay& r0 = rays[base];
    const ScanRay& r1 = rays[base + (two ? 1 : 0)];  // a missing lane repeats ray 0, masked out
    const float64x2_t o[3] = {Pair(r0.ox, r1.ox), Pair(r0.oy, r1.oy), Pair(r0.oz, r1.oz)};
    const float64x2_t e[3] = {Pair(r0.ex, r1.ex), Pair(r0.ey, r1.ey), Pair(r0.ez, r1.ez)};
    const std::uint64_t nr_lanes[2] = {r0.no_return != 0 ? ~std::uint64_t{0} : 0,
                                       r1.no_return != 0 ? ~std::uint64_t{0} : 0};
    const uint64x2_t no_return = vld1q_u64(nr_lanes);
    const std::uint64_t valid_lanes[2] = {~std::uint64_t{0}, two ? ~std::uint64_t{0} : 0};
    uint64x2_t keep = vld1q_u64(valid_lanes);
    for (int k = 0; k < 3; ++k) {  // finite: |v| <= DBL_MAX (false for inf and NaN)
      keep = vandq_u64(keep, vcleq_f64(vabsq_f64(o[k]), dbl_max));
      keep = vandq_u64(keep, vcleq_f64(vabsq_f64(e[k]), dbl_max));
    }
    if (!clears) keep = vbicq_u64(keep, no_return);
    const float64x2_t d[3] = {vsubq_f64(e[0], o[0]), vsubq_f64(e[1], o[1]),
                              vsubq_f64(e[2], o[2])};
    const float64x2_t dist2 =
        vaddq_f64(vaddq_f64(vmulq_f64(d[0], d[0]), vmulq_f64(d[1], d[1])), vmulq_f64(d[2], d[2]));
    // A no-return beam whose end equals its origin is skipped.
    keep = vbicq_u64(keep, vbicq_u64(no_return, vcgtq_f64(dist2, vdupq_n_f64(0.0))));
    const uint64x2_t hit = vbicq_u64(vcleq_f64(dist2, range2), no_return);
    const float64x2_t f = vdivq_f64(vbslq_f64(no_return, clear_range, range), vsqrtq_f64(dist2));
    float64x2_t a[3], b[3];
    uint64x2_t in = keep;
    for (int k = 0; k < 3; ++k) {
      const float64x2_t cut_end = vaddq_f64(o[k], vmulq_f64(d[k], f));
      a[k] = vmulq_f64(o[k], inv);
      b[k] = vmulq_f64(vbslq_f64(hit, e[k], cut_end), inv);
      in = vandq_u64(in, vcltq_f64(vabsq_f64(a[k]), limit));
      in = vandq_u64(in, vcltq_f64(vabsq_f64(b[k]), limit));
    }
    const unsigned keep_bits = static_cast<unsigned>((vgetq_lane_u64(keep, 0) & 1u) |
                                                     ((vgetq_lane_u64(keep, 1) & 1u) << 1));
    const unsigned nr_bits = (r0.no_return != 0 ? 1u : 0u) | (two && r1.no_return != 0 ? 2u : 0u);
    const unsigned hit_bits = static_cast<unsigned>((vgetq_lane_u64(hit, 0) & 1u) |
                                                    ((vgetq_lane_u64(hit, 1) & 1u) << 1));
    const unsigned in_bits = static_cast<unsigned>((vgetq_lane_u64(in, 0) & 1u) |
                                                   ((vgetq_lane_u64(in, 1) & 1u) << 1));
    cleared += static_cast<unsigned>(__builtin_popcount(keep_bits & nr_bits));
    cut += static_cast<unsigned>(__builtin_popcount(keep_bits & ~nr_bits & ~hit_bits));
    skipped += static_cast<unsigned>((two ? 2 : 1) - __builtin_popcount(in_bits));
    if (in_bits == 0) continue;

    // SegmentWalker::Init on the kept lanes (the others see a = b = 0).
    int64x2_t qa[3], start[3], step[3];
    uint64x2_t factor[3];
    int64x2_t steps = vdupq_n_s64(0);
    for (int k = 0; k < 3; ++k) {
      const float64x2_t ak = vreinterpretq_f64_u64(vandq_u64(vreinterpretq_u64_f64(a[k]), in));
      const float64x2_t bk = vreinterpretq_f64_u64(vandq_u64(vreinterpretq_u64_f64(b[k]), in));
      qa[k] = vcvtq_s64_f64(vrndmq_f64(vmulq_f64(ak, sub)));
      const int64x2_t qb = vcvtq_s64_f64(vrndmq_f64(vmulq_f64(bk, sub)));
      start[k] = vshrq_n_s64(qa[k], 8);
      const int64x2_t end = vshrq_n_s64(qb, 8);
      const int64x2_t diff = vsubq_s64(end, start[k]);
      step[k] = vsubq_s64(vreinterpretq_s64_u64(vcltzq_s64(diff)),
                          vreinterpretq_s64_u64(vcgtzq_s64(diff)));
      steps = vaddq_s64(steps, vabsq_s64(diff));
      const uint64x2_t still = vceqzq_s64(diff);
      factor[k] = vbslq_u64(still, vreinterpretq_u64_s64(one),
                            vreinterpretq_u64_s64(vabsq_s64(vsubq_s64(qb, qa[k]))));
      const int64x2_t keep_lo = Min64(start[k], end), keep_hi = Max64(start[k], end);
      box_lo[k] = vbslq_s64(in, Min64(box_lo[k], keep_lo), box_lo[k]);
      box_hi[k] = vbslq_s64(in, Max64(box_hi[k], keep_hi), box_hi[k]);
    }
    for (int k = 0; k < 3; ++k) {
      // Common denominator of axis k: the product of the other axes' factors (< 2^42).
      const uint64x2_t others = Mul32(factor[k == 0 ? 1 : 0], factor[k == 2 ? 1 : 2]);
      const int64x2_t base_q = vshlq_n_s64(start[k], 8);
      const uint64x2_t up = vcgtzq_s64(step[k]);
      const uint64x2_t down = vcltzq_s64(step[k]);
      const uint64x2_t dist = vreinterpretq_u64_s64(vbslq_s64(
          up, vsubq_s64(vaddq_s64(base_q, vdupq_n_s64(256)), qa[k]), vsubq_s64(qa[k], base_q)));
      const uint64x2_t prod =
          vaddq_u64(Mul32(others, dist), vshlq_n_u64(Mul32(vshrq_n_u64(others, 32), dist), 32));
      const uint64x2_t t = vsubq_u64(vshlq_n_u64(prod, 1), down);  // + 1 on a downward step
      const uint64x2_t still = vceqzq_s64(step[k]);
      vst1q_s64(lane_t[k], vreinterpretq_s64_u64(vorrq_u64(t, still)));
      vst1q_s64(lane_dt[k], vreinterpretq_s64_u64(vbicq_u64(vshlq_n_u64(others, 9), still)));
      const int64x2_t s = vreinterpretq_s64_u64(
          vbicq_u64(vreinterpretq_u64_s64(vdupq_n_s64(stride_axis[k])), still));
      vst1q_s64(lane_stride[k], vbslq_s64(down, vnegq_s64(s), s));
    }
    const uint64x2_t z = vreinterpretq_u64_s64(vsubq_s64(start[2], lo[2]));
    const uint64x2_t yz = vaddq_u64(Mul32(z, ny), vreinterpretq_u64_s64(vsubq_s64(start[1], lo[1])));
    vst1q_s64(lane_lin, vaddq_s64(vreinterpretq_s64_u64(Mul32(yz, nx)), vsubq_s64(start[0], lo[0])));
    vst1q_s64(lane_steps, steps);
    for (int i = 0; i < 2; ++i) {
      if (((in_bits >> i) & 1u) == 0) continue;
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
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 2; ++i) {
      const std::int64_t l = i == 0 ? vgetq_lane_s64(box_lo[k], 0) : vgetq_lane_s64(box_lo[k], 1);
      const std::int64_t h = i == 0 ? vgetq_lane_s64(box_hi[k], 0) : vgetq_lane_s64(box_hi[k], 1);
      if (l < stats->box_lo[k]) stats->box_lo[k] = static_cast<std::int32_t>(l);
      if (h > stats->box_hi[k]) stats->box_hi[k] = static_cast<std::int32_t>(h);
    }
  }
  return n;
}

constexpr RayWalkOps kOps = {MarkChains, PrepChains};

}  // namespace

const RayWalkOps* RayWalk() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::neon

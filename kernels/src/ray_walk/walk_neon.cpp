// NEON ray walk (AArch64 baseline Advanced SIMD, no extra flags): 4 chains in lock step, held as
// two 128-bit halves of two 64-bit lanes each, so every step has two independent dependency
// chains. The same algorithm as walk_avx2.cpp (see its header and ray_walk.hpp): CMGT on signed
// 64-bit t, BSL / AND / BIC to choose the axis, a one-lane mask to refill a finished lane, idle
// lanes parked on junk_bit.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "walk_variants.hpp"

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

}  // namespace

void MarkChains(const WalkChain* chains, std::size_t count, const WalkBitmaps& bm) noexcept {
  if (bm.ran != nullptr) *bm.ran = Variant::kNeon;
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

}  // namespace voxtrav::kernels::detail::neon

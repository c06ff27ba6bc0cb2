// The int8 epilogue shared by the two aarch64 variants (conv_neon.cpp, conv_neondot.cpp):
// requantization exactly as Requantize() (quant.hpp), the activation table by TBL, and a bounded
// row load. Internal to src/sparse_conv; included only by those two files.
//
// Everything here has internal linkage (an unnamed namespace): each variant file is compiled with
// its own target flags (neondot adds +dotprod), so each keeps its own copy and no inline function
// is defined twice with different code. Never allocates; thread-safe (pure functions of their
// arguments, writing only the outputs they are given).
#pragma once

#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail {
namespace {

// Requantize() on 4 int32 lanes (nt = shift - 31, per lane), clamped to [-128, 127].
int32x4_t Requantize4(int32x4_t a, int32x4_t m, int32x4_t nt) {
  int64x2_t pl = vmull_s32(vget_low_s32(a), vget_low_s32(m));
  int64x2_t ph = vmull_high_s32(a, m);
  pl = vrshlq_s64(pl, vmovl_s32(vget_low_s32(nt)));
  ph = vrshlq_s64(ph, vmovl_high_s32(nt));
  const int32x4_t r = vcombine_s32(vqmovn_s64(pl), vqmovn_s64(ph));
  return vmaxq_s32(vminq_s32(r, vdupq_n_s32(127)), vdupq_n_s32(-128));
}

// Writes n (<= 4) requantized values to y, through the LUT if there is one.
void Store4(int32x4_t r, std::int32_t n, const std::int8_t* lut, std::int8_t* y) {
  std::int32_t tmp[4];
  vst1q_s32(tmp, r);
  if (lut != nullptr) {
    for (std::int32_t c = 0; c < n; ++c) y[c] = lut[tmp[c] + 128];
  } else {
    for (std::int32_t c = 0; c < n; ++c) y[c] = static_cast<std::int8_t>(tmp[c]);
  }
}

// lut[r + 128] for 16 int8 values r: TBL over each 64-byte quarter of the table (an index past
// a quarter's 64 entries gives 0), the four results ORed.
int8x16_t ApplyLut16(const std::int8_t* lut, int8x16_t r) {
  const auto* l = reinterpret_cast<const std::uint8_t*>(lut);
  const uint8x16_t u = veorq_u8(vreinterpretq_u8_s8(r), vdupq_n_u8(0x80));  // r + 128
  uint8x16_t out = vdupq_n_u8(0);
  for (int qd = 0; qd < 4; ++qd) {
    uint8x16x4_t t;
    t.val[0] = vld1q_u8(l + 64 * qd);
    t.val[1] = vld1q_u8(l + 64 * qd + 16);
    t.val[2] = vld1q_u8(l + 64 * qd + 32);
    t.val[3] = vld1q_u8(l + 64 * qd + 48);
    out = vorrq_u8(out, vqtbl4q_u8(t, vsubq_u8(u, vdupq_n_u8(static_cast<std::uint8_t>(64 * qd)))));
  }
  return vreinterpretq_s8_u8(out);
}

// 16 contiguous accumulators a to int8: the first 8 with multipliers / shifts m0 / s0, the others
// with m1 / s1 (8 each).
int8x16_t Requantize16(const std::int32_t* a, const std::int32_t* m0, const std::int32_t* m1, const std::int32_t* s0,
                       const std::int32_t* s1) {
  const int32x4_t c31 = vdupq_n_s32(31);
  int32x4_t r[4];
  for (int i = 0; i < 4; ++i) {
    const std::int32_t* m = i < 2 ? m0 + 4 * i : m1 + 4 * (i - 2);
    const std::int32_t* s = i < 2 ? s0 + 4 * i : s1 + 4 * (i - 2);
    r[i] = Requantize4(vld1q_s32(a + 4 * i), vld1q_s32(m), vsubq_s32(vld1q_s32(s), c31));
  }
  const int16x8_t h0 = vcombine_s16(vmovn_s32(r[0]), vmovn_s32(r[1]));  // already in [-128, 127]
  const int16x8_t h1 = vcombine_s16(vmovn_s32(r[2]), vmovn_s32(r[3]));
  return vcombine_s8(vmovn_s16(h0), vmovn_s16(h1));
}

// 16 values a vector: two rows of cout == 8 (adjacent in y), else 16 channels of one row; the
// rest 4 at a time. Table lookups 16 at a time.
void RequantizeRows(const ConvI8Job& j) {
  const std::int32_t cp = j.cout_pad, cout = j.cout;
  const int32x4_t c31 = vdupq_n_s32(31);
  std::int32_t o = j.row_begin;
  if (cp == 8 && cout == 8) {
    for (; o + 2 <= j.row_end; o += 2) {
      int8x16_t r = Requantize16(j.acc + static_cast<std::size_t>(o) * 8, j.multiplier, j.multiplier, j.shift, j.shift);
      if (j.lut != nullptr) r = ApplyLut16(j.lut, r);
      vst1q_s8(j.y + static_cast<std::size_t>(o) * 8, r);
    }
  }
  for (; o < j.row_end; ++o) {
    const std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    std::int8_t* y = j.y + static_cast<std::size_t>(o) * cout;
    std::int32_t cb = 0;
    for (; cb + 16 <= cout; cb += 16) {
      int8x16_t r = Requantize16(acc + cb, j.multiplier + cb, j.multiplier + cb + 8, j.shift + cb, j.shift + cb + 8);
      if (j.lut != nullptr) r = ApplyLut16(j.lut, r);
      vst1q_s8(y + cb, r);
    }
    for (; cb < cout; cb += 4) {
      const int32x4_t r = Requantize4(vld1q_s32(acc + cb), vld1q_s32(j.multiplier + cb),
                                      vsubq_s32(vld1q_s32(j.shift + cb), c31));  // -(31 - shift)
      Store4(r, cout - cb < 4 ? cout - cb : 4, j.lut, y + cb);
    }
  }
}

// Loads up to 16 bytes of a row (n = cin <= 16), zero beyond n, never reading past the row.
int8x16_t LoadRow16(const std::int8_t* xr, std::int32_t n) {
  if (n == 16) return vld1q_s8(xr);
  if (n == 8) return vcombine_s8(vld1_s8(xr), vdup_n_s8(0));
  std::int8_t t[16] = {};
  std::memcpy(t, xr, static_cast<std::size_t>(n));
  return vld1q_s8(t);
}

}  // namespace
}  // namespace voxtrav::kernels::detail

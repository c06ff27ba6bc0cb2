// aarch64 Advanced SIMD variant without dotprod: the Jetson Xavier (Carmel) path. Baseline ARMv8-A
// flags only, so it runs on every aarch64 CPU.
//
// int8: exact. SMULL multiplies int8 lanes into int16, SMLAL adds a second product into the same
// int16 lane (|q_x * q_w| <= 128 * 127 = 16256, so the sum of two fits int16; this is why weights
// exclude -128), SADALP pairwise-adds adjacent int16 lanes into the int32 accumulators.
//   Packed weights: int8 [kvol][npp][cout_pad][2], npp = ceil(cin / 2) rounded up to even,
//   cout_pad = cout rounded up to 8; element (k, p, co, j) = W[k][co][2p + j]. One 16-byte vector
//   holds 8 output channels x one input-channel pair.
//   Tile: 4 gathered rows as int8 [4][2 * npp] (zero padded); each pair (x[2p], x[2p+1]) is
//   broadcast as a 16-bit lane, so byte lane 2c + j meets weight W[co_c][2p + j]. Two pairs are
//   combined by SMULL + SMLAL before SADALP: lane c of the int32 accumulator gains 4 products.
//   Layers of <= 8 output channels and <= 16 input channels take each pair's input row straight
//   into a register (no tile). Pointwise jobs with one output channel (the 1x1 heads) go row by
//   row without the pair lists, 4 rows requantized a vector.
//   Rows of 8 channels are requantized two at a time (16 values a vector, wider rows 16 channels
//   a vector) and those go through the activation table 16 at a time (TBL on its 64-byte quarters).
//   Requantization: SMULL (32 x 32 -> 64), SRSHL by -(31 - shift) (rounding shift right, exact
//   round-half-up), SQXTN, clamp; identical to Requantize().
// fp32: packed float [kvol][cin][cout_pad]; 4 rows x 16 channels of FMLA.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "neon_epilogue.hpp"
#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail::neon {
namespace {

constexpr int kRows = 4;

std::int32_t CoutPad(std::int32_t cout) { return (cout + 7) & ~7; }
std::int32_t PairsPadded(std::int32_t cin) { return (((cin + 1) / 2) + 1) & ~1; }

std::size_t I8WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * PairsPadded(cin) * CoutPad(cout) * 2;
}

void PackI8(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  const std::int32_t np = PairsPadded(cin), cp = CoutPad(cout);
  auto* o = static_cast<std::int8_t*>(dst);
  for (std::int32_t k = 0; k < kvol; ++k) {
    for (std::int32_t p = 0; p < np; ++p) {
      for (std::int32_t co = 0; co < cp; ++co) {
        for (std::int32_t j = 0; j < 2; ++j) {
          const std::int32_t ci = 2 * p + j;
          o[((static_cast<std::size_t>(k) * np + p) * cp + co) * 2 + j] =
              (co < cout && ci < cin) ? w[(static_cast<std::size_t>(k) * cout + co) * cin + ci] : 0;
        }
      }
    }
  }
}

std::size_t I8ScratchBytes(std::int32_t cin) { return static_cast<std::size_t>(kRows) * PairsPadded(cin) * 2; }

// Copies rows into a zero-padded tile of `width` bytes per row (rows >= nrows all zero).
void GatherBytes(const std::int8_t* x, std::int32_t cin, const std::int32_t* rows, std::int32_t nrows,
                 std::int32_t width, std::int8_t* tile) {
  for (int r = 0; r < kRows; ++r) {
    std::int8_t* t = tile + static_cast<std::size_t>(r) * width;
    if (r < nrows) {
      std::memcpy(t, x + static_cast<std::size_t>(rows[r]) * cin, static_cast<std::size_t>(cin));
      std::memset(t + cin, 0, static_cast<std::size_t>(width - cin));
    } else {
      std::memset(t, 0, static_cast<std::size_t>(width));
    }
  }
}

template <int NB>
void BlockI8(const std::int8_t* tile, std::int32_t np, const std::int8_t* wk, std::int32_t cp, std::int32_t cb,
             const std::int32_t* out_rows, std::int32_t nrows, std::int32_t* acc) {
  int32x4_t a[kRows][2 * NB];
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < 2 * NB; ++b) a[r][b] = vdupq_n_s32(0);
  }
  const std::size_t wstep = static_cast<std::size_t>(cp) * 2;
  const std::size_t tstep = static_cast<std::size_t>(np) * 2;
  const std::int8_t* wp = wk + static_cast<std::size_t>(cb) * 2;
  for (std::int32_t p = 0; p < np; p += 2, wp += 2 * wstep) {
    int8x16_t w0[NB], w1[NB];
    for (int b = 0; b < NB; ++b) {
      w0[b] = vld1q_s8(wp + 16 * b);
      w1[b] = vld1q_s8(wp + wstep + 16 * b);
    }
    for (int r = 0; r < kRows; ++r) {
      std::int16_t v0, v1;
      std::memcpy(&v0, tile + r * tstep + 2 * static_cast<std::size_t>(p), 2);
      std::memcpy(&v1, tile + r * tstep + 2 * static_cast<std::size_t>(p) + 2, 2);
      const int8x16_t x0 = vreinterpretq_s8_s16(vdupq_n_s16(v0));
      const int8x16_t x1 = vreinterpretq_s8_s16(vdupq_n_s16(v1));
      for (int b = 0; b < NB; ++b) {
        int16x8_t lo = vmull_s8(vget_low_s8(x0), vget_low_s8(w0[b]));
        lo = vmlal_s8(lo, vget_low_s8(x1), vget_low_s8(w1[b]));
        int16x8_t hi = vmull_high_s8(x0, w0[b]);
        hi = vmlal_high_s8(hi, x1, w1[b]);
        a[r][2 * b] = vpadalq_s16(a[r][2 * b], lo);
        a[r][2 * b + 1] = vpadalq_s16(a[r][2 * b + 1], hi);
      }
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    std::int32_t* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < 2 * NB; ++b) vst1q_s32(d + 4 * b, vaddq_s32(vld1q_s32(d + 4 * b), a[r][b]));
  }
}

// Pointwise layers with one output channel and cin <= kPointwiseMaxCin (the 1x1 heads): row by
// row, 16 input channels a step (SMULL + SMLAL2 into int16, SADALP into int32) against the
// channel's weights (unpacked once per call), no pair lists; 4 rows reduced into one vector by
// ADDP, plus the bias, requantized together.
constexpr std::int32_t kPointwiseMaxCin = 256;

int32x4_t RowDot(const std::int8_t* xr, std::int32_t cin, const std::int8_t* wl) {
  int32x4_t a = vdupq_n_s32(0);
  std::int32_t c = 0;
  for (; c < cin; c += 16) {
    const int8x16_t x = cin - c >= 16 ? vld1q_s8(xr + c) : LoadRow16(xr + c, cin - c);
    const int8x16_t w = vld1q_s8(wl + c);
    int16x8_t p = vmull_s8(vget_low_s8(x), vget_low_s8(w));
    p = vmlal_high_s8(p, x, w);
    a = vpadalq_s16(a, p);
  }
  return a;
}

void PointwiseOneChannel(const ConvI8Job& j) {
  const std::int32_t cin = j.cin, np = PairsPadded(cin);
  const auto* w = static_cast<const std::int8_t*>(j.weights);  // [1][np][8][2]: channel 0 at pair * 16
  std::int8_t wl[kPointwiseMaxCin + 16] = {};
  for (std::int32_t p = 0; p < np && 2 * p < cin; ++p) {
    wl[2 * p] = w[static_cast<std::size_t>(p) * 16];
    wl[2 * p + 1] = w[static_cast<std::size_t>(p) * 16 + 1];
  }
  const int32x4_t bias = vdupq_n_s32(j.bias[0]);
  const int32x4_t m = vdupq_n_s32(j.multiplier[0]);
  const int32x4_t nt = vdupq_n_s32(j.shift[0] - 31);
  for (std::int32_t o = j.row_begin; o < j.row_end; o += 4) {
    const std::int32_t n = j.row_end - o < 4 ? j.row_end - o : 4;
    int32x4_t s[4];
    for (int r = 0; r < 4; ++r) {
      s[r] = r < n ? RowDot(j.x + static_cast<std::size_t>(o + r) * cin, cin, wl) : vdupq_n_s32(0);
    }
    const int32x4_t sum = vpaddq_s32(vpaddq_s32(s[0], s[1]), vpaddq_s32(s[2], s[3]));
    Store4(Requantize4(vaddq_s32(bias, sum), m, nt), n, j.lut, j.y + o);
  }
}

// Channel pairs P and P + 1 of a row held in a register against their weight vectors.
template <int P>
void PairStep(int8x16_t row, const int8x16_t* w, int32x4_t& a0, int32x4_t& a1) {
  const int8x16_t x0 = vreinterpretq_s8_s16(vdupq_laneq_s16(vreinterpretq_s16_s8(row), P));
  const int8x16_t x1 = vreinterpretq_s8_s16(vdupq_laneq_s16(vreinterpretq_s16_s8(row), P + 1));
  int16x8_t lo = vmull_s8(vget_low_s8(x0), vget_low_s8(w[P]));
  lo = vmlal_s8(lo, vget_low_s8(x1), vget_low_s8(w[P + 1]));
  int16x8_t hi = vmull_high_s8(x0, w[P]);
  hi = vmlal_high_s8(hi, x1, w[P + 1]);
  a0 = vpadalq_s16(a0, lo);
  a1 = vpadalq_s16(a1, hi);
}

// cout_pad == 8 and cin <= 16 (NP = PairsPadded(cin) in {2, 4, 6, 8}): pair by pair, the input row
// straight into a register (no tile), each channel pair broadcast from it by DUP (element).
template <int NP>
void NarrowSmallCin(const ConvI8Job& j) {
  const auto* w = static_cast<const std::int8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    int8x16_t wp[8];
    for (int p = 0; p < 8; ++p) {
      wp[p] = p < NP ? vld1q_s8(w + (static_cast<std::size_t>(k) * NP + p) * 16) : vdupq_n_s8(0);
    }
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; ++p) {
      const int8x16_t row = LoadRow16(j.x + static_cast<std::size_t>(j.rb.in[p]) * j.cin, j.cin);
      int32x4_t a0 = vdupq_n_s32(0), a1 = vdupq_n_s32(0);
      PairStep<0>(row, wp, a0, a1);
      if (NP > 2) PairStep<2>(row, wp, a0, a1);
      if (NP > 4) PairStep<4>(row, wp, a0, a1);
      if (NP > 6) PairStep<6>(row, wp, a0, a1);
      std::int32_t* d = j.acc + static_cast<std::size_t>(j.rb.out[p]) * 8;
      vst1q_s32(d, vaddq_s32(vld1q_s32(d), a0));
      vst1q_s32(d + 4, vaddq_s32(vld1q_s32(d + 4), a1));
    }
  }
}

void ConvI8(const ConvI8Job& j) {
  if (j.pointwise && j.cout == 1 && j.cin <= kPointwiseMaxCin) {
    PointwiseOneChannel(j);
    *j.ran = kSelf;
    return;
  }
  const std::int32_t cp = j.cout_pad, np = PairsPadded(j.cin);
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {  // accumulators start at the bias (cp is a multiple of 8)
    std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    for (std::int32_t cb = 0; cb < cp; cb += 4) vst1q_s32(acc + cb, vld1q_s32(j.bias + cb));
  }
  if (cp == 8 && j.cin <= 16) {
    switch (np) {
      case 2: NarrowSmallCin<2>(j); break;
      case 4: NarrowSmallCin<4>(j); break;
      case 6: NarrowSmallCin<6>(j); break;
      default: NarrowSmallCin<8>(j); break;
    }
    RequantizeRows(j);
    *j.ran = kSelf;
    return;
  }
  auto* tile = static_cast<std::int8_t*>(j.scratch);
  const auto* w = static_cast<const std::int8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::int8_t* wk = w + static_cast<std::size_t>(k) * np * cp * 2;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; p += kRows) {
      const std::int32_t nrows = end - p < kRows ? end - p : kRows;
      GatherBytes(j.x, j.cin, j.rb.in + p, nrows, 2 * np, tile);
      std::int32_t cb = 0;
      for (; cb + 16 <= cp; cb += 16) BlockI8<2>(tile, np, wk, cp, cb, j.rb.out + p, nrows, j.acc);
      if (cb < cp) BlockI8<1>(tile, np, wk, cp, cb, j.rb.out + p, nrows, j.acc);
    }
  }
  RequantizeRows(j);
  *j.ran = kSelf;
}

template <int NB>
void BlockF32(const float* tile, std::int32_t cin, const float* wk, std::int32_t cp, std::int32_t cb,
              const std::int32_t* out_rows, std::int32_t nrows, float* acc) {
  float32x4_t a[kRows][2 * NB];
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < 2 * NB; ++b) a[r][b] = vdupq_n_f32(0.0f);
  }
  const float* wp = wk + cb;
  for (std::int32_t ci = 0; ci < cin; ++ci, wp += cp) {
    float32x4_t w[2 * NB];
    for (int b = 0; b < 2 * NB; ++b) w[b] = vld1q_f32(wp + 4 * b);
    for (int r = 0; r < kRows; ++r) {
      const float xv = tile[static_cast<std::size_t>(r) * cin + ci];
      for (int b = 0; b < 2 * NB; ++b) a[r][b] = vfmaq_n_f32(a[r][b], w[b], xv);
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    float* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < 2 * NB; ++b) vst1q_f32(d + 4 * b, vaddq_f32(vld1q_f32(d + 4 * b), a[r][b]));
  }
}

}  // namespace

std::int32_t F32CoutPad(std::int32_t cout) { return CoutPad(cout); }

std::size_t F32WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * cin * CoutPad(cout) * sizeof(float);
}

void PackF32(const float* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  const std::int32_t cp = CoutPad(cout);
  auto* o = static_cast<float*>(dst);
  for (std::int32_t k = 0; k < kvol; ++k) {
    for (std::int32_t ci = 0; ci < cin; ++ci) {
      for (std::int32_t co = 0; co < cp; ++co) {
        o[(static_cast<std::size_t>(k) * cin + ci) * cp + co] =
            co < cout ? w[(static_cast<std::size_t>(k) * cout + co) * cin + ci] : 0.0f;
      }
    }
  }
}

std::size_t F32ScratchBytes(std::int32_t cin) { return static_cast<std::size_t>(kRows) * cin * sizeof(float); }

void ConvF32(const ConvF32Job& j) {
  const std::int32_t cp = j.cout_pad, cin = j.cin;
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    std::memcpy(j.acc + static_cast<std::size_t>(o) * cp, j.bias, static_cast<std::size_t>(cp) * sizeof(float));
  }
  auto* tile = static_cast<float*>(j.scratch);
  const auto* w = static_cast<const float*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const float* wk = w + static_cast<std::size_t>(k) * cin * cp;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; p += kRows) {
      const std::int32_t nrows = end - p < kRows ? end - p : kRows;
      for (int r = 0; r < kRows; ++r) {
        float* t = tile + static_cast<std::size_t>(r) * cin;
        if (r < nrows) {
          std::memcpy(t, j.x + static_cast<std::size_t>(j.rb.in[p + r]) * cin, static_cast<std::size_t>(cin) * sizeof(float));
        } else {
          std::memset(t, 0, static_cast<std::size_t>(cin) * sizeof(float));
        }
      }
      std::int32_t cb = 0;
      for (; cb + 16 <= cp; cb += 16) BlockF32<2>(tile, cin, wk, cp, cb, j.rb.out + p, nrows, j.acc);
      if (cb < cp) BlockF32<1>(tile, cin, wk, cp, cb, j.rb.out + p, nrows, j.acc);
    }
  }
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    std::memcpy(j.y + static_cast<std::size_t>(o) * j.cout, j.acc + static_cast<std::size_t>(o) * cp,
                static_cast<std::size_t>(j.cout) * sizeof(float));
  }
  *j.ran = kSelf;
}

namespace {
constexpr SparseConvOps kOps = {CoutPad, I8WeightBytes, PackI8, I8ScratchBytes, ConvI8,
                                F32CoutPad, F32WeightBytes, PackF32, F32ScratchBytes, ConvF32};
}  // namespace

const SparseConvOps* SparseConv() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::neon

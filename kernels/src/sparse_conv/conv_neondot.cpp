// aarch64 dotprod variant: the Jetson Orin path (compiled with -march=armv8.2-a+dotprod for this
// file only; dispatch selects it only when HWCAP_ASIMDDP is reported).
//
// int8: exact. SDOT (by element) adds four int8 x int8 products into each int32 lane.
//   Packed weights: int8 [kvol][nq][cout_pad][4], nq = ceil(cin / 4) rounded up to a multiple of
//   4, cout_pad = cout rounded up to 8; element (k, q, co, j) = W[k][co][4q + j]. One 16-byte vector
//   holds 4 output channels x one input-channel quad.
//   Tile: 4 gathered rows as int8 [4][4 * nq] (zero padded). One 16-byte load covers 4 quads;
//   SDOT by lane L pairs quad L of the row with the weight vector of quad q + L.
//   Layers of <= 8 output channels and <= 16 input channels take each pair's input row straight
//   into a register (no tile). Pointwise jobs with one output channel (the 1x1 heads) go row by
//   row without the pair lists (one SDOT per 16 channels), 4 rows requantized a vector.
//   Rows of 8 channels are requantized two at a time (16 values a vector, wider rows 16 channels
//   a vector) and those go through the activation table 16 at a time (TBL on its 64-byte quarters).
//   Requantization and fp32: as the neon variant (fp32 is neon's code, reported as kNeon).
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "neon_epilogue.hpp"
#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail::neondot {
namespace {

constexpr int kRows = 4;

std::int32_t CoutPad(std::int32_t cout) { return (cout + 7) & ~7; }
std::int32_t QuadsPadded(std::int32_t cin) { return (((cin + 3) / 4) + 3) & ~3; }

std::size_t I8WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * QuadsPadded(cin) * CoutPad(cout) * 4;
}

void PackI8(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  const std::int32_t nq = QuadsPadded(cin), cp = CoutPad(cout);
  auto* o = static_cast<std::int8_t*>(dst);
  for (std::int32_t k = 0; k < kvol; ++k) {
    for (std::int32_t q = 0; q < nq; ++q) {
      for (std::int32_t co = 0; co < cp; ++co) {
        for (std::int32_t j = 0; j < 4; ++j) {
          const std::int32_t ci = 4 * q + j;
          o[((static_cast<std::size_t>(k) * nq + q) * cp + co) * 4 + j] =
              (co < cout && ci < cin) ? w[(static_cast<std::size_t>(k) * cout + co) * cin + ci] : 0;
        }
      }
    }
  }
}

std::size_t I8ScratchBytes(std::int32_t cin) { return static_cast<std::size_t>(kRows) * QuadsPadded(cin) * 4; }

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

// One input-channel quad (lane L of the loaded row vectors) against NV weight vectors.
template <int L, int NV>
void DotLane(const std::int8_t* wp, const int8x16_t* xv, int32x4_t (*a)[NV]) {
  int8x16_t w[NV];
  for (int b = 0; b < NV; ++b) w[b] = vld1q_s8(wp + 16 * b);
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < NV; ++b) a[r][b] = vdotq_laneq_s32(a[r][b], w[b], xv[r], L);
  }
}

// NV = number of 4-channel weight vectors (2 or 4: 8 or 16 output channels).
template <int NV>
void BlockI8(const std::int8_t* tile, std::int32_t nq, const std::int8_t* wk, std::int32_t cp, std::int32_t cb,
             const std::int32_t* out_rows, std::int32_t nrows, std::int32_t* acc) {
  int32x4_t a[kRows][NV];
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < NV; ++b) a[r][b] = vdupq_n_s32(0);
  }
  const std::size_t wq = static_cast<std::size_t>(cp) * 4;
  const std::size_t tstep = static_cast<std::size_t>(nq) * 4;
  const std::int8_t* wp = wk + static_cast<std::size_t>(cb) * 4;
  for (std::int32_t q = 0; q < nq; q += 4, wp += 4 * wq) {
    int8x16_t xv[kRows];
    for (int r = 0; r < kRows; ++r) xv[r] = vld1q_s8(tile + r * tstep + 4 * static_cast<std::size_t>(q));
    DotLane<0, NV>(wp, xv, a);
    DotLane<1, NV>(wp + wq, xv, a);
    DotLane<2, NV>(wp + 2 * wq, xv, a);
    DotLane<3, NV>(wp + 3 * wq, xv, a);
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    std::int32_t* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < NV; ++b) vst1q_s32(d + 4 * b, vaddq_s32(vld1q_s32(d + 4 * b), a[r][b]));
  }
}

// Pointwise layers with one output channel and cin <= kPointwiseMaxCin (the 1x1 heads): row by
// row, 16 input channels an SDOT against the channel's weights (unpacked once per call), no pair
// lists; 4 rows reduced into one vector by ADDP, plus the bias, requantized together.
constexpr std::int32_t kPointwiseMaxCin = 256;

int32x4_t RowDot(const std::int8_t* xr, std::int32_t cin, const std::int8_t* wl) {
  int32x4_t a = vdupq_n_s32(0);
  for (std::int32_t c = 0; c < cin; c += 16) {
    const int8x16_t x = cin - c >= 16 ? vld1q_s8(xr + c) : LoadRow16(xr + c, cin - c);
    a = vdotq_s32(a, x, vld1q_s8(wl + c));
  }
  return a;
}

void PointwiseOneChannel(const ConvI8Job& j) {
  const std::int32_t cin = j.cin, nq = (cin + 3) / 4;
  const auto* w = static_cast<const std::int8_t*>(j.weights);  // [1][nq][8][4]: channel 0 at quad * 32
  std::int8_t wl[kPointwiseMaxCin + 16] = {};
  for (std::int32_t q = 0; q < nq; ++q) std::memcpy(wl + 4 * q, w + static_cast<std::size_t>(q) * 32, 4);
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

// Input-channel quad L of a row held in a register against its two weight vectors (8 channels).
template <int L>
void QuadStep(int8x16_t row, const std::int8_t* wk, int32x4_t& a0, int32x4_t& a1) {
  a0 = vdotq_laneq_s32(a0, vld1q_s8(wk + 32 * L), row, L);
  a1 = vdotq_laneq_s32(a1, vld1q_s8(wk + 32 * L + 16), row, L);
}

// cout_pad == 8 and cin <= 16 (NQ = ceil(cin / 4) quads in use, QuadsPadded(cin) = 4 packed):
// pair by pair, the input row straight into a register (no tile), SDOT by lane.
template <int NQ>
void NarrowSmallCin(const ConvI8Job& j) {
  const auto* w = static_cast<const std::int8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::int8_t* wk = w + static_cast<std::size_t>(k) * 4 * 32;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; ++p) {
      const int8x16_t row = LoadRow16(j.x + static_cast<std::size_t>(j.rb.in[p]) * j.cin, j.cin);
      int32x4_t a0 = vdupq_n_s32(0), a1 = vdupq_n_s32(0);
      QuadStep<0>(row, wk, a0, a1);
      if (NQ > 1) QuadStep<1>(row, wk, a0, a1);
      if (NQ > 2) QuadStep<2>(row, wk, a0, a1);
      if (NQ > 3) QuadStep<3>(row, wk, a0, a1);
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
  const std::int32_t cp = j.cout_pad, nq = QuadsPadded(j.cin);
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {  // accumulators start at the bias (cp is a multiple of 8)
    std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    for (std::int32_t cb = 0; cb < cp; cb += 4) vst1q_s32(acc + cb, vld1q_s32(j.bias + cb));
  }
  if (cp == 8 && j.cin <= 16) {
    switch ((j.cin + 3) / 4) {
      case 1: NarrowSmallCin<1>(j); break;
      case 2: NarrowSmallCin<2>(j); break;
      case 3: NarrowSmallCin<3>(j); break;
      default: NarrowSmallCin<4>(j); break;
    }
    RequantizeRows(j);
    *j.ran = kSelf;
    return;
  }
  auto* tile = static_cast<std::int8_t*>(j.scratch);
  const auto* w = static_cast<const std::int8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::int8_t* wk = w + static_cast<std::size_t>(k) * nq * cp * 4;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; p += kRows) {
      const std::int32_t nrows = end - p < kRows ? end - p : kRows;
      GatherBytes(j.x, j.cin, j.rb.in + p, nrows, 4 * nq, tile);
      std::int32_t cb = 0;
      for (; cb + 16 <= cp; cb += 16) BlockI8<4>(tile, nq, wk, cp, cb, j.rb.out + p, nrows, j.acc);
      if (cb < cp) BlockI8<2>(tile, nq, wk, cp, cb, j.rb.out + p, nrows, j.acc);
    }
  }
  RequantizeRows(j);
  *j.ran = kSelf;
}

constexpr SparseConvOps kOps = {CoutPad, I8WeightBytes, PackI8, I8ScratchBytes, ConvI8,
                                neon::F32CoutPad, neon::F32WeightBytes, neon::PackF32,
                                neon::F32ScratchBytes, neon::ConvF32};

}  // namespace

const SparseConvOps* SparseConv() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::neondot

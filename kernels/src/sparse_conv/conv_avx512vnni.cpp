// AVX-512 VNNI variant (compiled with -mavx512f -mavx512bw -mavx512vl -mavx512vnni for this file
// only; dispatch selects it only when CPUID and XCR0 report AVX-512 F/BW/VL + VNNI).
//
// int8: exact. VPDPBUSD multiplies unsigned bytes by signed bytes and adds each group of four
// products into an int32 lane, without intermediate saturation. The unsigned operand is the weight
// plus 128 (w in [-127, 127] -> [1, 255]), the signed operand the activation, so
//     sum (w + 128) * x = sum w * x + 128 * sum x,
// and the correction 128 * (sum of the input row) depends only on the row, not on the output
// channel: each 4-row block starts its accumulators at -128 * rowsum instead of 0.
//   Packed weights: uint8 [kvol][nq][cout_pad][4], nq = ceil(cin / 4), cout_pad = 8 if cout <= 8,
//   else cout rounded up to 16; element (k, q, co, j) = W[k][co][4q + j] + 128, and 128 (weight 0)
//   as padding.
//   Tile: 4 gathered rows as int8 [4][4 * nq] (zero padded; a zero activation meets the padding).
//   Micro-kernel: 4 rows x up to 64 channels (16 ZMM accumulators), one broadcast quad per row;
//   layers of <= 8 channels use one YMM per row (VPDPBUSD on 256 bits, AVX512VL), and with at
//   most 16 input channels take each pair's row straight into a register (no tile).
//   Pointwise jobs with one output channel and cin % 4 == 0 (the 1x1 heads) stream 16 rows a
//   ZMM, one row per lane, without the pair lists.
//   Requantization: VPMULDQ on even / odd lanes, VPSRAVQ rounding shift, 64-bit clamp, VPMOVDB;
//   identical to Requantize(); layers of <= 8 channels requantize two rows a ZMM. Activation
//   tables: VPERMT2W lookups, 16 values at a time.
// fp32: avx2's code (reported as kAvx2).
// GCC 12 reports a false -Wmaybe-uninitialized (-O2 and up) or -Wuninitialized (-O1, the TSan
// build) inside its own AVX-512 headers (the _mm512_undefined_* placeholders of the masked
// builtins) when they are inlined here.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail::avx512vnni {
namespace {

constexpr int kRows = 4;

// 8 for narrow layers (one YMM per row: keeps the accumulator matrix small), else a multiple of 16.
std::int32_t CoutPad(std::int32_t cout) { return cout <= 8 ? 8 : (cout + 15) & ~15; }
std::int32_t Quads(std::int32_t cin) { return (cin + 3) / 4; }

std::size_t I8WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * Quads(cin) * CoutPad(cout) * 4;
}

void PackI8(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  const std::int32_t nq = Quads(cin), cp = CoutPad(cout);
  auto* o = static_cast<std::uint8_t*>(dst);
  for (std::int32_t k = 0; k < kvol; ++k) {
    for (std::int32_t q = 0; q < nq; ++q) {
      for (std::int32_t co = 0; co < cp; ++co) {
        for (std::int32_t j = 0; j < 4; ++j) {
          const std::int32_t ci = 4 * q + j;
          const int v = (co < cout && ci < cin) ? w[(static_cast<std::size_t>(k) * cout + co) * cin + ci] : 0;
          o[((static_cast<std::size_t>(k) * nq + q) * cp + co) * 4 + j] = static_cast<std::uint8_t>(v + 128);
        }
      }
    }
  }
}

// Tile rows of 4 * nq bytes, then kRows int32 row sums.
std::size_t I8ScratchBytes(std::int32_t cin) {
  return static_cast<std::size_t>(kRows) * Quads(cin) * 4 + kRows * sizeof(std::int32_t);
}

// Copies rows into the tile (width = 4 * nq bytes, zero padded) with masked 16-byte loads (no read
// past a row's end), and sums each row: sum x = SAD(x ^ 0x80, 0) - 128 * 16 per chunk (masked-off
// bytes load as 0 and count 128 after the XOR, which the constant removes exactly).
void GatherI8(const std::int8_t* x, std::int32_t cin, const std::int32_t* rows, std::int32_t nrows,
              std::int32_t width, std::int8_t* tile, std::int32_t* rowsum) {
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  for (int r = 0; r < kRows; ++r) {
    std::int8_t* t = tile + static_cast<std::size_t>(r) * width;
    const std::int8_t* xr = r < nrows ? x + static_cast<std::size_t>(rows[r]) * cin : nullptr;
    std::int32_t sum = 0;
    for (std::int32_t c = 0; c < width; c += 16) {
      const std::int32_t nin = xr == nullptr ? 0 : (cin - c >= 16 ? 16 : (cin - c > 0 ? cin - c : 0));
      const std::int32_t nout = width - c >= 16 ? 16 : width - c;
      const __m128i v = _mm_maskz_loadu_epi8(static_cast<__mmask16>((1u << nin) - 1u), xr == nullptr ? t : xr + c);
      _mm_mask_storeu_epi8(t + c, static_cast<__mmask16>((1u << nout) - 1u), v);
      const __m128i sad = _mm_sad_epu8(_mm_xor_si128(v, bias), _mm_setzero_si128());
      sum += _mm_cvtsi128_si32(sad) + _mm_extract_epi16(sad, 4) - 128 * 16;
    }
    rowsum[r] = sum;
  }
}

template <int NB>
void BlockI8(const std::int8_t* tile, std::int32_t nq, const std::int32_t* rowsum, const std::uint8_t* wk,
             std::int32_t cp, std::int32_t cb, const std::int32_t* out_rows, std::int32_t nrows, std::int32_t* acc) {
  __m512i a[kRows][NB];
  for (int r = 0; r < kRows; ++r) {
    const __m512i init = _mm512_set1_epi32(-128 * rowsum[r]);
    for (int b = 0; b < NB; ++b) a[r][b] = init;
  }
  const std::size_t wstep = static_cast<std::size_t>(cp) * 4;
  const std::size_t tstep = static_cast<std::size_t>(nq) * 4;
  const std::uint8_t* wp = wk + static_cast<std::size_t>(cb) * 4;
  for (std::int32_t q = 0; q < nq; ++q, wp += wstep) {
    __m512i w[NB];
    for (int b = 0; b < NB; ++b) w[b] = _mm512_loadu_si512(wp + 64 * b);
    for (int r = 0; r < kRows; ++r) {
      std::int32_t quad;
      std::memcpy(&quad, tile + r * tstep + 4 * static_cast<std::size_t>(q), sizeof(quad));
      const __m512i xb = _mm512_set1_epi32(quad);
      for (int b = 0; b < NB; ++b) a[r][b] = _mm512_dpbusd_epi32(a[r][b], w[b], xb);
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    std::int32_t* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < NB; ++b) {
      _mm512_storeu_si512(d + 16 * b, _mm512_add_epi32(_mm512_loadu_si512(d + 16 * b), a[r][b]));
    }
  }
}

// cout_pad == 8: 4 rows x 8 channels in YMM registers.
void BlockI8Narrow(const std::int8_t* tile, std::int32_t nq, const std::int32_t* rowsum, const std::uint8_t* wk,
                   const std::int32_t* out_rows, std::int32_t nrows, std::int32_t* acc) {
  __m256i a[kRows];
  for (int r = 0; r < kRows; ++r) a[r] = _mm256_set1_epi32(-128 * rowsum[r]);
  const std::size_t tstep = static_cast<std::size_t>(nq) * 4;
  const std::uint8_t* wp = wk;
  for (std::int32_t q = 0; q < nq; ++q, wp += 32) {
    const __m256i w = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(wp));
    for (int r = 0; r < kRows; ++r) {
      std::int32_t quad;
      std::memcpy(&quad, tile + r * tstep + 4 * static_cast<std::size_t>(q), sizeof(quad));
      a[r] = _mm256_dpbusd_epi32(a[r], w, _mm256_set1_epi32(quad));
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    __m256i* d = reinterpret_cast<__m256i*>(acc + static_cast<std::size_t>(out_rows[r]) * 8);
    _mm256_storeu_si256(d, _mm256_add_epi32(_mm256_loadu_si256(d), a[r]));
  }
}

// Requantize() on 16 int32 lanes with per-lane multipliers m and shifts sh, to 16 int8.
__m128i Requantize16(__m512i a, __m512i m, __m512i sh) {
  const __m512i low32 = _mm512_set1_epi64(0xffffffffLL);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i hi = _mm512_set1_epi64(127);
  const __m512i lo = _mm512_set1_epi64(-128);
  const __m512i t = _mm512_sub_epi32(_mm512_set1_epi32(31), sh);
  const __m512i te = _mm512_and_si512(t, low32);
  const __m512i to = _mm512_srli_epi64(t, 32);
  __m512i pe = _mm512_mul_epi32(a, m);
  __m512i po = _mm512_mul_epi32(_mm512_srli_epi64(a, 32), _mm512_srli_epi64(m, 32));
  pe = _mm512_srav_epi64(_mm512_add_epi64(pe, _mm512_sllv_epi64(one, _mm512_sub_epi64(te, one))), te);
  po = _mm512_srav_epi64(_mm512_add_epi64(po, _mm512_sllv_epi64(one, _mm512_sub_epi64(to, one))), to);
  pe = _mm512_max_epi64(_mm512_min_epi64(pe, hi), lo);
  po = _mm512_max_epi64(_mm512_min_epi64(po, hi), lo);
  return _mm512_cvtepi32_epi8(_mm512_mask_blend_epi32(0xAAAA, pe, _mm512_slli_epi64(po, 32)));
}

// lut[r + 128] for 16 int8 values: the 256-byte table as 128 words in four ZMMs; two VPERMT2W
// look up word (r + 128) / 2 in each half, bit 6 of the word index picks the half, the low bit of
// r + 128 the byte within the word.
__m128i ApplyLut(const std::int8_t* lut, __m128i r) {
  // The upper 16 lanes are whatever the cast leaves (GCC 9 has no zero-extending cast): looked up
  // like the others and dropped.
  const __m512i u = _mm512_add_epi16(_mm512_cvtepi8_epi16(_mm256_castsi128_si256(r)), _mm512_set1_epi16(128));
  const __m512i word = _mm512_srli_epi16(u, 1);
  const __m512i lo = _mm512_permutex2var_epi16(_mm512_loadu_si512(lut), word, _mm512_loadu_si512(lut + 64));
  const __m512i hi = _mm512_permutex2var_epi16(_mm512_loadu_si512(lut + 128), word, _mm512_loadu_si512(lut + 192));
  __m512i w = _mm512_mask_blend_epi16(_mm512_test_epi16_mask(word, _mm512_set1_epi16(64)), lo, hi);
  w = _mm512_mask_srli_epi16(w, _mm512_test_epi16_mask(u, _mm512_set1_epi16(1)), w, 8);
  return _mm256_castsi256_si128(_mm512_cvtepi16_epi8(w));
}

// Writes n (<= 16) requantized values r to y, through the LUT if there is one.
void StoreOut(const ConvI8Job& j, __m128i r, std::int8_t* y, std::int32_t n) {
  if (j.lut != nullptr) r = ApplyLut(j.lut, r);
  _mm_mask_storeu_epi8(y, static_cast<__mmask16>(n == 16 ? 0xFFFF : ((1u << n) - 1u)), r);
}

// cout_pad == 8 and cin <= 16 (NQ = ceil(cin / 4) quads): pair by pair, straight from the input
// row in a register (no tile). Each row's accumulator contribution starts at -128 * rowsum, as in
// GatherI8 + BlockI8Narrow, so the sums are the same exact integers.
template <int NQ>
void NarrowSmallCin(const ConvI8Job& j) {
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  const auto rowmask = static_cast<__mmask16>((1u << j.cin) - 1u);
  const auto* w = static_cast<const std::uint8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    __m256i wq[NQ];
    for (int q = 0; q < NQ; ++q) {
      wq[q] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + (static_cast<std::size_t>(k) * NQ + q) * 32));
    }
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; ++p) {
      const __m128i v = _mm_maskz_loadu_epi8(rowmask, j.x + static_cast<std::size_t>(j.rb.in[p]) * j.cin);
      const __m128i sad = _mm_sad_epu8(_mm_xor_si128(v, bias), _mm_setzero_si128());
      const std::int32_t sum = _mm_cvtsi128_si32(sad) + _mm_extract_epi16(sad, 4) - 128 * 16;
      __m256i a = _mm256_set1_epi32(-128 * sum);
      const __m256i wide = _mm256_castsi128_si256(v);
      for (int q = 0; q < NQ; ++q) {
        a = _mm256_dpbusd_epi32(a, wq[q], _mm256_permutexvar_epi32(_mm256_set1_epi32(q), wide));
      }
      __m256i* d = reinterpret_cast<__m256i*>(j.acc + static_cast<std::size_t>(j.rb.out[p]) * 8);
      _mm256_storeu_si256(d, _mm256_add_epi32(_mm256_loadu_si256(d), a));
    }
  }
}

void RequantizeRows(const ConvI8Job& j) {
  const std::int32_t cp = j.cout_pad, cout = j.cout;
  std::int32_t o = j.row_begin;
  if (cp == 8) {  // two rows a vector
    const __m512i m = _mm512_broadcast_i64x4(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.multiplier)));
    const __m512i sh = _mm512_broadcast_i64x4(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.shift)));
    for (; o + 2 <= j.row_end; o += 2) {
      const __m128i r = Requantize16(_mm512_loadu_si512(j.acc + static_cast<std::size_t>(o) * 8), m, sh);
      std::int8_t* y = j.y + static_cast<std::size_t>(o) * cout;
      if (cout == 8) {
        StoreOut(j, r, y, 16);  // the two rows are adjacent in y
      } else {
        StoreOut(j, r, y, cout);
        StoreOut(j, _mm_srli_si128(r, 8), y + cout, cout);
      }
    }
  }
  for (; o < j.row_end; ++o) {
    const std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    std::int8_t* y = j.y + static_cast<std::size_t>(o) * cout;
    for (std::int32_t cb = 0; cb < cp; cb += 16) {
      const __mmask16 lanes = static_cast<__mmask16>(cp - cb >= 16 ? 0xFFFF : 0x00FF);  // cp is 8 or 16k
      const __m128i r = Requantize16(_mm512_maskz_loadu_epi32(lanes, acc + cb),
                                     _mm512_maskz_loadu_epi32(lanes, j.multiplier + cb),
                                     _mm512_maskz_loadu_epi32(lanes, j.shift + cb));
      StoreOut(j, r, y + cb, cout - cb < 16 ? cout - cb : 16);
    }
  }
}

// Sets every accumulator row to the bias (cout_pad entries, 8 or a multiple of 16).
void InitAccumulators(const ConvI8Job& j) {
  const std::int32_t cp = j.cout_pad;
  if (cp == 8) {
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.bias));
    for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(j.acc + static_cast<std::size_t>(o) * 8), b);
    }
    return;
  }
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    for (std::int32_t cb = 0; cb < cp; cb += 16) _mm512_storeu_si512(acc + cb, _mm512_loadu_si512(j.bias + cb));
  }
}

// Pointwise layer with one output channel and cin a multiple of 4 (the 1x1 heads): 16 rows at a
// time, one row per int32 lane. Quad q of the 16 rows is one gather; VPDPBUSD with the broadcast
// weight quad (w + 128) and with 0x01 bytes gives sum (w + 128) x and sum x per row, so
// acc = bias + sum w x exactly as in the tiled path.
void PointwiseOneChannel(const ConvI8Job& j) {
  const std::int32_t nq = Quads(j.cin);
  const auto* w = static_cast<const std::uint8_t*>(j.weights);  // [1][nq][8][4]: channel 0 at quad * 32
  const __m512i idx = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                         _mm512_set1_epi32(j.cin));
  const __m512i ones = _mm512_set1_epi8(1);
  const __m512i bias = _mm512_set1_epi32(j.bias[0]);
  const __m512i m = _mm512_set1_epi32(j.multiplier[0]);
  const __m512i sh = _mm512_set1_epi32(j.shift[0]);
  for (std::int32_t o = j.row_begin; o < j.row_end; o += 16) {
    const std::int32_t n = j.row_end - o < 16 ? j.row_end - o : 16;
    const __mmask16 rows = static_cast<__mmask16>(n == 16 ? 0xFFFF : ((1u << n) - 1u));
    const std::int8_t* x = j.x + static_cast<std::size_t>(o) * j.cin;
    __m512i acc = _mm512_setzero_si512(), sum = _mm512_setzero_si512();
    for (std::int32_t q = 0; q < nq; ++q) {
      const __m512i v = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), rows, idx, x + 4 * q, 1);
      std::int32_t wq;
      std::memcpy(&wq, w + static_cast<std::size_t>(q) * 32, sizeof(wq));
      acc = _mm512_dpbusd_epi32(acc, _mm512_set1_epi32(wq), v);
      sum = _mm512_dpbusd_epi32(sum, ones, v);
    }
    const __m512i a = _mm512_add_epi32(bias, _mm512_sub_epi32(acc, _mm512_slli_epi32(sum, 7)));
    StoreOut(j, Requantize16(a, m, sh), j.y + o, n);
  }
}

void ConvI8(const ConvI8Job& j) {
  if (j.pointwise && j.cout == 1 && j.cin % 4 == 0) {
    PointwiseOneChannel(j);
    *j.ran = kSelf;
    return;
  }
  const std::int32_t cp = j.cout_pad, nq = Quads(j.cin);
  InitAccumulators(j);
  if (cp == 8 && nq <= 4) {
    switch (nq) {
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
  std::int32_t rowsum[kRows];
  const auto* w = static_cast<const std::uint8_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::uint8_t* wk = w + static_cast<std::size_t>(k) * nq * cp * 4;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; p += kRows) {
      const std::int32_t nrows = end - p < kRows ? end - p : kRows;
      GatherI8(j.x, j.cin, j.rb.in + p, nrows, 4 * nq, tile, rowsum);
      if (cp == 8) {
        BlockI8Narrow(tile, nq, rowsum, wk, j.rb.out + p, nrows, j.acc);
        continue;
      }
      std::int32_t cb = 0;
      for (; cb + 64 <= cp; cb += 64) BlockI8<4>(tile, nq, rowsum, wk, cp, cb, j.rb.out + p, nrows, j.acc);
      for (; cb + 32 <= cp; cb += 32) BlockI8<2>(tile, nq, rowsum, wk, cp, cb, j.rb.out + p, nrows, j.acc);
      for (; cb < cp; cb += 16) BlockI8<1>(tile, nq, rowsum, wk, cp, cb, j.rb.out + p, nrows, j.acc);
    }
  }
  RequantizeRows(j);
  *j.ran = kSelf;
}

constexpr SparseConvOps kOps = {CoutPad, I8WeightBytes, PackI8, I8ScratchBytes, ConvI8,
                                avx2::F32CoutPad, avx2::F32WeightBytes, avx2::PackF32,
                                avx2::F32ScratchBytes, avx2::ConvF32};

}  // namespace

const SparseConvOps* SparseConv() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::avx512vnni

// AVX2 + FMA variant (compiled with -mavx2 -mfma for this file only).
//
// int8: exact. Activations are sign-extended to int16 and VPMADDWD multiplies int16 pairs and adds
// each pair into int32 (|product| <= 16384, so a pair sum never overflows). VPMADDUBSW is not used:
// it saturates to int16 and would break bit-exactness.
//   Packed weights: int16 [kvol][np][cout_pad][2], np = ceil(cin / 2), cout_pad = cout rounded up
//   to 8; element (k, p, co, j) = W[k][co][2p + j] (0 beyond cin / cout).
//   Tile: 4 gathered input rows as int16 [4][2 * np] (zero padded), read as int32 pairs.
//   Micro-kernel: 4 rows x 16 (or 8) output channels in 8 (4) YMM int32 accumulators; per channel
//   pair one broadcast per row, one weight load per 8 channels, VPMADDWD + VPADDD.
//   Layers of <= 8 output channels and <= 16 input channels take each pair's input row straight
//   into a register (no tile). Pointwise jobs with one output channel (the 1x1 heads) go row by
//   row without the pair lists, 8 rows requantized a vector.
//   Requantization: 64-bit products by VPMULDQ on even / odd lanes; if every shift count t >= 33
//   the rounding shift needs only the products' high halves (32-bit VPSRAVD), otherwise a 64-bit
//   variable shift with VPSRLVQ and a sign trick, 64-bit clamp; identical to Requantize().
// fp32: packed weights float [kvol][cin][cout_pad]; 4 rows x 16 channels of VFMADD231PS. The fp32
// functions have external linkage: the avx512vnni variant reuses them (reported as kAvx2).
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail::avx2 {
namespace {

constexpr int kRows = 4;

std::int32_t CoutPad(std::int32_t cout) { return (cout + 7) & ~7; }
std::int32_t Pairs(std::int32_t cin) { return (cin + 1) / 2; }

std::size_t I8WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * Pairs(cin) * CoutPad(cout) * 2 * sizeof(std::int16_t);
}

void PackI8(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  const std::int32_t np = Pairs(cin), cp = CoutPad(cout);
  auto* o = static_cast<std::int16_t*>(dst);
  for (std::int32_t k = 0; k < kvol; ++k) {
    for (std::int32_t p = 0; p < np; ++p) {
      for (std::int32_t co = 0; co < cp; ++co) {
        for (std::int32_t j = 0; j < 2; ++j) {
          const std::int32_t ci = 2 * p + j;
          const std::int16_t v =
              (co < cout && ci < cin) ? w[(static_cast<std::size_t>(k) * cout + co) * cin + ci] : 0;
          o[((static_cast<std::size_t>(k) * np + p) * cp + co) * 2 + j] = v;
        }
      }
    }
  }
}

std::size_t I8ScratchBytes(std::int32_t cin) {
  return static_cast<std::size_t>(kRows) * Pairs(cin) * 2 * sizeof(std::int16_t);
}

// tile[r][0 .. 2np) = sign-extended x[rows[r]] (zero beyond cin; rows >= nrows all zero).
void GatherI8(const std::int8_t* x, std::int32_t cin, const std::int32_t* rows, std::int32_t nrows,
              std::int16_t* tile) {
  const std::int32_t width = 2 * Pairs(cin);
  for (int r = 0; r < kRows; ++r) {
    std::int16_t* t = tile + static_cast<std::size_t>(r) * width;
    if (r >= nrows) {
      std::memset(t, 0, static_cast<std::size_t>(width) * sizeof(std::int16_t));
      continue;
    }
    const std::int8_t* xr = x + static_cast<std::size_t>(rows[r]) * cin;
    std::int32_t ci = 0;
    for (; ci + 16 <= cin; ci += 16) {
      const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(xr + ci));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(t + ci), _mm256_cvtepi8_epi16(b));
    }
    for (; ci < cin; ++ci) t[ci] = xr[ci];
    if (cin < width) t[cin] = 0;
  }
}

template <int NB>
void BlockI8(const std::int16_t* tile, std::int32_t np, const std::int16_t* wk, std::int32_t cp,
             std::int32_t cb, const std::int32_t* out_rows, std::int32_t nrows, std::int32_t* acc) {
  __m256i a[kRows][NB];
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < NB; ++b) a[r][b] = _mm256_setzero_si256();
  }
  const std::int16_t* wp = wk + static_cast<std::size_t>(cb) * 2;
  const std::size_t wstep = static_cast<std::size_t>(cp) * 2;
  const std::size_t tstep = static_cast<std::size_t>(np) * 2;
  for (std::int32_t p = 0; p < np; ++p, wp += wstep) {
    __m256i w[NB];
    for (int b = 0; b < NB; ++b) w[b] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(wp + 16 * b));
    for (int r = 0; r < kRows; ++r) {
      std::int32_t pair;
      std::memcpy(&pair, tile + r * tstep + 2 * static_cast<std::size_t>(p), sizeof(pair));
      const __m256i xv = _mm256_set1_epi32(pair);
      for (int b = 0; b < NB; ++b) a[r][b] = _mm256_add_epi32(a[r][b], _mm256_madd_epi16(xv, w[b]));
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    std::int32_t* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < NB; ++b) {
      __m256i* dv = reinterpret_cast<__m256i*>(d + 8 * b);
      _mm256_storeu_si256(dv, _mm256_add_epi32(_mm256_loadu_si256(dv), a[r][b]));
    }
  }
}

// Arithmetic right shift of signed 64-bit lanes by per-lane counts n (0..63), exact:
// floor(v / 2^n) = ~((~v) >> n) for negative v, (v >> n) otherwise.
__m256i Sra64(__m256i v, __m256i n) {
  const __m256i m = _mm256_cmpgt_epi64(_mm256_setzero_si256(), v);
  return _mm256_xor_si256(_mm256_srlv_epi64(_mm256_xor_si256(v, m), n), m);
}

// (p + 2^(t-1)) >> t, then clamp to [-128, 127]; 64-bit lanes.
__m256i RoundShiftClamp(__m256i p, __m256i t) {
  const __m256i one = _mm256_set1_epi64x(1);
  const __m256i hi = _mm256_set1_epi64x(127);
  const __m256i lo = _mm256_set1_epi64x(-128);
  __m256i v = Sra64(_mm256_add_epi64(p, _mm256_sllv_epi64(one, _mm256_sub_epi64(t, one))), t);
  v = _mm256_blendv_epi8(v, hi, _mm256_cmpgt_epi64(v, hi));
  return _mm256_blendv_epi8(v, lo, _mm256_cmpgt_epi64(lo, v));
}

// Stores 8 int32 values already clamped to [-128, 127] as int8 (n <= 8 of them), through the LUT
// if there is one.
void StoreBytes(__m256i r, std::int32_t n, const std::int8_t* lut, std::int8_t* y) {
  const __m256i w16 = _mm256_packs_epi32(r, r);      // per 128-bit lane: r0..3 r0..3 | r4..7 r4..7
  const __m256i w8 = _mm256_packs_epi16(w16, w16);   // bytes 0..3 of each lane: r0..3 | r4..7
  const __m128i b = _mm_unpacklo_epi32(_mm256_castsi256_si128(w8), _mm256_extracti128_si256(w8, 1));
  alignas(16) std::int8_t tmp[16];
  _mm_store_si128(reinterpret_cast<__m128i*>(tmp), b);
  if (lut != nullptr) {
    for (std::int32_t c = 0; c < n; ++c) y[c] = lut[tmp[c] + 128];
  } else if (n == 8) {
    std::memcpy(y, tmp, 8);
  } else {
    std::memcpy(y, tmp, static_cast<std::size_t>(n));
  }
}

// Requantization of 8 channels. Exact 64-bit form: (acc * m + 2^(t-1)) >> t on even and odd lanes.
// When every lane has t >= 33 (multiplier < 1/4, the usual case) the same value comes from the
// high 32 bits h of the product alone: with r = 2^(t-1) having no low 32 bits,
// (h * 2^32 + lo + r) >> t = (h + 2^(t-33)) >> (t-32) for any lo in [0, 2^32), all in 32 bits.
__m256i Requantize8(__m256i a, __m256i m, __m256i s) {
  const __m256i t = _mm256_sub_epi32(_mm256_set1_epi32(31), s);
  const __m256i pe = _mm256_mul_epi32(a, m);
  const __m256i po = _mm256_mul_epi32(_mm256_srli_epi64(a, 32), _mm256_srli_epi64(m, 32));
  if (_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(33), t))) == 0) {
    const __m256i h = _mm256_blend_epi32(_mm256_srli_epi64(pe, 32), po, 0xAA);
    const __m256i t32 = _mm256_sub_epi32(t, _mm256_set1_epi32(32));
    const __m256i rnd = _mm256_sllv_epi32(_mm256_set1_epi32(1), _mm256_sub_epi32(t32, _mm256_set1_epi32(1)));
    const __m256i r = _mm256_srav_epi32(_mm256_add_epi32(h, rnd), t32);
    return _mm256_max_epi32(_mm256_min_epi32(r, _mm256_set1_epi32(127)), _mm256_set1_epi32(-128));
  }
  const __m256i low32 = _mm256_set1_epi64x(0xffffffffLL);
  const __m256i re = RoundShiftClamp(pe, _mm256_and_si256(t, low32));
  const __m256i ro = RoundShiftClamp(po, _mm256_srli_epi64(t, 32));
  return _mm256_blend_epi32(re, _mm256_slli_epi64(ro, 32), 0xAA);
}

void RequantizeRows(const ConvI8Job& j) {
  const std::int32_t cp = j.cout_pad, cout = j.cout;
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    const std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    std::int8_t* y = j.y + static_cast<std::size_t>(o) * cout;
    for (std::int32_t cb = 0; cb < cp; cb += 8) {
      const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(acc + cb));
      const __m256i m = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.multiplier + cb));
      const __m256i s = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.shift + cb));
      StoreBytes(Requantize8(a, m, s), cout - cb < 8 ? cout - cb : 8, j.lut, y + cb);
    }
  }
}

// Pointwise layers with one output channel and cin <= kPointwiseMaxCin (the 1x1 heads): row by
// row, 16 input channels a VPMADDWD against the channel's int16 weights (unpacked once per call),
// no pair lists; 8 rows' partial sums reduced into one vector by VPHADDD, plus the bias, and
// requantized together.
constexpr std::int32_t kPointwiseMaxCin = 256;

// 8 int32 partial sums of row xr (16 channels per step; a short tail goes through a zeroed copy).
__m256i RowDot(const std::int8_t* xr, std::int32_t cin, const std::int16_t* w16) {
  __m256i s = _mm256_setzero_si256();
  std::int32_t c = 0;
  for (; c + 16 <= cin; c += 16) {
    const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(xr + c)));
    s = _mm256_add_epi32(s, _mm256_madd_epi16(xv, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w16 + c))));
  }
  if (cin - c == 8) {
    const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(xr + c)));
    s = _mm256_add_epi32(s, _mm256_madd_epi16(xv, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w16 + c))));
  } else if (c < cin) {
    alignas(16) std::int8_t t[16] = {};
    std::memcpy(t, xr + c, static_cast<std::size_t>(cin - c));
    const __m256i xv = _mm256_cvtepi8_epi16(_mm_load_si128(reinterpret_cast<const __m128i*>(t)));
    s = _mm256_add_epi32(s, _mm256_madd_epi16(xv, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w16 + c))));
  }
  return s;
}

void PointwiseOneChannel(const ConvI8Job& j) {
  const std::int32_t cin = j.cin, np = Pairs(cin);
  const auto* w = static_cast<const std::int16_t*>(j.weights);  // [1][np][8][2]: channel 0 at pair * 16
  alignas(32) std::int16_t w16[kPointwiseMaxCin + 16] = {};
  for (std::int32_t p = 0; p < np; ++p) {
    w16[2 * p] = w[static_cast<std::size_t>(p) * 16];
    w16[2 * p + 1] = w[static_cast<std::size_t>(p) * 16 + 1];
  }
  const __m256i bias = _mm256_set1_epi32(j.bias[0]);
  const __m256i m = _mm256_set1_epi32(j.multiplier[0]);
  const __m256i sh = _mm256_set1_epi32(j.shift[0]);
  for (std::int32_t o = j.row_begin; o < j.row_end; o += 8) {
    const std::int32_t n = j.row_end - o < 8 ? j.row_end - o : 8;
    if (cin == 8 && n == 8) {  // 8 contiguous rows of 8 bytes: two rows a VPMADDWD
      const __m256i w2 = _mm256_broadcastsi128_si256(_mm_load_si128(reinterpret_cast<const __m128i*>(w16)));
      const std::int8_t* xb = j.x + static_cast<std::size_t>(o) * 8;
      __m256i s[4];  // s[r]: row 2r's four pair sums in the low half, row 2r + 1's in the high half
      for (int r = 0; r < 4; ++r) {
        s[r] = _mm256_madd_epi16(_mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(xb + 16 * r))), w2);
      }
      // rows 0 2 4 6 | 1 3 5 7, back in order
      const __m256i h = _mm256_hadd_epi32(_mm256_hadd_epi32(s[0], s[1]), _mm256_hadd_epi32(s[2], s[3]));
      const __m256i sum = _mm256_permutevar8x32_epi32(h, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
      StoreBytes(Requantize8(_mm256_add_epi32(bias, sum), m, sh), 8, j.lut, j.y + o);
      continue;
    }
    __m256i s[8];
    for (int r = 0; r < 8; ++r) {
      s[r] = r < n ? RowDot(j.x + static_cast<std::size_t>(o + r) * cin, cin, w16) : _mm256_setzero_si256();
    }
    // hadd twice: lane l of the low (high) half holds row l's (row 4 + l's) sum of elements 0..3
    // and, in the other half, of elements 4..7.
    const __m256i h0 = _mm256_hadd_epi32(_mm256_hadd_epi32(s[0], s[1]), _mm256_hadd_epi32(s[2], s[3]));
    const __m256i h1 = _mm256_hadd_epi32(_mm256_hadd_epi32(s[4], s[5]), _mm256_hadd_epi32(s[6], s[7]));
    const __m256i sum = _mm256_add_epi32(_mm256_permute2x128_si256(h0, h1, 0x20), _mm256_permute2x128_si256(h0, h1, 0x31));
    StoreBytes(Requantize8(_mm256_add_epi32(bias, sum), m, sh), n, j.lut, j.y + o);
  }
}

// cout_pad == 8 and cin <= 16 (NP = ceil(cin / 2) pairs): pair by pair, the input row sign-extended
// straight into a register (no tile), each channel pair broadcast by VPERMD, added into the output
// row's accumulators.
template <int NP>
void NarrowSmallCin(const ConvI8Job& j) {
  const std::int32_t cin = j.cin;
  const auto* w = static_cast<const std::int16_t*>(j.weights);
  const __m128i dwords = _mm_cmpgt_epi32(_mm_set1_epi32(cin / 4), _mm_setr_epi32(0, 1, 2, 3));
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    __m256i wp[NP];
    for (int p = 0; p < NP; ++p) {
      wp[p] = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w + (static_cast<std::size_t>(k) * NP + p) * 16));
    }
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; ++p) {
      const std::int8_t* xr = j.x + static_cast<std::size_t>(j.rb.in[p]) * cin;
      __m128i b;
      if (cin == 16) {
        b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(xr));
      } else if (cin % 4 == 0) {  // masked-off dwords are not read
        b = _mm_maskload_epi32(reinterpret_cast<const int*>(xr), dwords);
      } else {
        alignas(16) std::int8_t t[16] = {};
        std::memcpy(t, xr, static_cast<std::size_t>(cin));
        b = _mm_load_si128(reinterpret_cast<const __m128i*>(t));
      }
      const __m256i xv = _mm256_cvtepi8_epi16(b);
      __m256i a = _mm256_madd_epi16(_mm256_permutevar8x32_epi32(xv, _mm256_setzero_si256()), wp[0]);
      for (int q = 1; q < NP; ++q) {
        a = _mm256_add_epi32(a, _mm256_madd_epi16(_mm256_permutevar8x32_epi32(xv, _mm256_set1_epi32(q)), wp[q]));
      }
      __m256i* d = reinterpret_cast<__m256i*>(j.acc + static_cast<std::size_t>(j.rb.out[p]) * 8);
      _mm256_storeu_si256(d, _mm256_add_epi32(_mm256_loadu_si256(d), a));
    }
  }
}

void ConvI8(const ConvI8Job& j) {
  if (j.pointwise && j.cout == 1 && j.cin <= kPointwiseMaxCin) {
    PointwiseOneChannel(j);
    *j.ran = kSelf;
    return;
  }
  const std::int32_t cp = j.cout_pad, np = Pairs(j.cin);
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {  // accumulators start at the bias (cp is a multiple of 8)
    std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cp;
    for (std::int32_t cb = 0; cb < cp; cb += 8) {
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(acc + cb),
                          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(j.bias + cb)));
    }
  }
  if (cp == 8 && np <= 8) {
    switch (np) {
      case 1: NarrowSmallCin<1>(j); break;
      case 2: NarrowSmallCin<2>(j); break;
      case 3: NarrowSmallCin<3>(j); break;
      case 4: NarrowSmallCin<4>(j); break;
      case 5: NarrowSmallCin<5>(j); break;
      case 6: NarrowSmallCin<6>(j); break;
      case 7: NarrowSmallCin<7>(j); break;
      default: NarrowSmallCin<8>(j); break;
    }
    RequantizeRows(j);
    *j.ran = kSelf;
    return;
  }
  auto* tile = static_cast<std::int16_t*>(j.scratch);
  const auto* w = static_cast<const std::int16_t*>(j.weights);
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::int16_t* wk = w + static_cast<std::size_t>(k) * np * cp * 2;
    const std::int32_t end = j.rb.end[k];
    for (std::int32_t p = j.rb.begin[k]; p < end; p += kRows) {
      const std::int32_t nrows = end - p < kRows ? end - p : kRows;
      GatherI8(j.x, j.cin, j.rb.in + p, nrows, tile);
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
  __m256 a[kRows][NB];
  for (int r = 0; r < kRows; ++r) {
    for (int b = 0; b < NB; ++b) a[r][b] = _mm256_setzero_ps();
  }
  const float* wp = wk + cb;
  for (std::int32_t ci = 0; ci < cin; ++ci, wp += cp) {
    __m256 w[NB];
    for (int b = 0; b < NB; ++b) w[b] = _mm256_loadu_ps(wp + 8 * b);
    for (int r = 0; r < kRows; ++r) {
      const __m256 xv = _mm256_broadcast_ss(tile + static_cast<std::size_t>(r) * cin + ci);
      for (int b = 0; b < NB; ++b) a[r][b] = _mm256_fmadd_ps(xv, w[b], a[r][b]);
    }
  }
  for (int r = 0; r < kRows; ++r) {  // constant trip count keeps the accumulators in registers
    if (r >= nrows) break;
    float* d = acc + static_cast<std::size_t>(out_rows[r]) * cp + cb;
    for (int b = 0; b < NB; ++b) _mm256_storeu_ps(d + 8 * b, _mm256_add_ps(_mm256_loadu_ps(d + 8 * b), a[r][b]));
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

}  // namespace voxtrav::kernels::detail::avx2

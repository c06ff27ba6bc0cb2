// AVX-512 activation kernels for the avx512vnni variant (compiled with -mavx512f for this file
// only; the variant's CPU check, avx512_vnni, includes AVX-512 F): the scalar specification
// (activation.hpp) on 16 floats per vector, the same binary32 operations in the same order with
// separate multiplies and adds (no FMA), so every lane gives the scalar variant's bits. The
// scalar early returns (NaN, tiny |x|) are final mask blends with the input, which discard
// whatever the core computed in those lanes. A tail shorter than 16 floats is a masked load
// (zeros in the idle lanes) and a masked store. Only AVX-512 F instructions: the float logic ops
// (AVX-512 DQ) are done on the integer view.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "activation_ops.hpp"

namespace voxtrav::kernels::detail::avx512vnni {
namespace {

constexpr std::size_t kLanes = 16;

// The shared core (act_scalar.cpp's Core): *h = 2^(n - 1), *e = expm1(r) for c = clamp(x) =
// n ln 2 + r. NaN lanes give garbage, which the callers discard.
void Core(__m512 x, __m512* h, __m512* e) noexcept {
  using namespace act;
  // maskz forms with all lanes set: the unmasked max / min / cvtt / slli pass GCC 12's
  // _mm512_undefined_*() as the merge source, which -Werror=uninitialized rejects.
  constexpr __mmask16 kAll = 0xffff;
  __m512 c = _mm512_maskz_max_ps(kAll, _mm512_set1_ps(kLo), x);
  c = _mm512_maskz_min_ps(kAll, _mm512_set1_ps(kHi), c);
  const __m512 round = _mm512_set1_ps(kRound);
  const __m512 nf = _mm512_sub_ps(_mm512_add_ps(_mm512_mul_ps(c, _mm512_set1_ps(kInvLn2)), round), round);
  const __m512 r = _mm512_sub_ps(_mm512_sub_ps(c, _mm512_mul_ps(nf, _mm512_set1_ps(kLn2Hi))),
                                 _mm512_mul_ps(nf, _mm512_set1_ps(kLn2Lo)));
  __m512 p = _mm512_set1_ps(kC8);
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC7));
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC6));
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC5));
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC4));
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC3));
  p = _mm512_add_ps(_mm512_mul_ps(p, r), _mm512_set1_ps(kC2));
  *e = _mm512_add_ps(r, _mm512_mul_ps(_mm512_mul_ps(r, r), p));
  const __m512i n = _mm512_add_epi32(_mm512_maskz_cvttps_epi32(kAll, nf), _mm512_set1_epi32(kHalfBias));
  const __m512i bits = _mm512_maskz_slli_epi32(kAll, n, 23);
  *h = _mm512_castsi512_ps(bits);
}

__m512 Expm1(__m512 x) noexcept {
  const __m512 ax = _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(x), _mm512_set1_epi32(0x7fffffff)));
  const __mmask16 keep = _mm512_cmp_ps_mask(ax, _mm512_set1_ps(act::kTiny), _CMP_NGE_UQ);  // NaN, zeros, tiny x
  __m512 h, e;
  Core(x, &h, &e);
  const __m512 y = _mm512_mul_ps(_mm512_add_ps(_mm512_mul_ps(h, e), _mm512_sub_ps(h, _mm512_set1_ps(0.5f))),
                                 _mm512_set1_ps(2.0f));
  return _mm512_mask_blend_ps(keep, y, x);
}

__m512 Elu(__m512 x) noexcept {
  return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_GT_OQ), Expm1(x), x);
}

__m512 Sigmoid(__m512 x) noexcept {
  const __m512 neg = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(x), _mm512_set1_epi32(INT32_MIN)));
  __m512 h, e;
  Core(neg, &h, &e);
  const __m512 t = _mm512_mul_ps(_mm512_add_ps(_mm512_mul_ps(h, e), h), _mm512_set1_ps(2.0f));  // exp(-x)
  const __m512 s = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_add_ps(_mm512_set1_ps(1.0f), t));
  return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(x, x, _CMP_UNORD_Q), s, x);
}

// x[0 .. n) = F(x[0 .. n)), 16 at a time, the tail under a lane mask.
template <__m512 (*F)(__m512) noexcept>
void Apply(float* x, std::size_t n) noexcept {
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) _mm512_storeu_ps(x + i, F(_mm512_loadu_ps(x + i)));
  if (i < n) {
    const auto m = static_cast<__mmask16>((1u << (n - i)) - 1u);
    _mm512_mask_storeu_ps(x + i, m, F(_mm512_maskz_loadu_ps(m, x + i)));
  }
}

void Expm1Array(float* x, std::size_t n, Variant* ran) noexcept {
  Apply<Expm1>(x, n);
  if (ran != nullptr) *ran = kSelf;
}

void EluArray(float* x, std::size_t n, Variant* ran) noexcept {
  Apply<Elu>(x, n);
  if (ran != nullptr) *ran = kSelf;
}

void SigmoidArray(float* x, std::size_t n, Variant* ran) noexcept {
  Apply<Sigmoid>(x, n);
  if (ran != nullptr) *ran = kSelf;
}

constexpr ActivationOps kOps = {Expm1Array, EluArray, SigmoidArray};

}  // namespace

const ActivationOps* Activation() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::avx512vnni

// AVX2 activation kernels (compiled with -mavx2 for this file only): the scalar specification
// (activation.hpp) on 8 floats per vector, the same binary32 operations in the same order with
// separate multiplies and adds (no FMA), so every lane gives the scalar variant's bits. The
// scalar early returns (NaN, tiny |x|) are final blends with the input, which discard whatever
// the core computed in those lanes. A tail shorter than 8 floats is run on a zero-padded copy.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "activation_ops.hpp"

namespace voxtrav::kernels::detail::avx2 {
namespace {

constexpr std::size_t kLanes = 8;

// The shared core (act_scalar.cpp's Core): *h = 2^(n - 1), *e = expm1(r) for c = clamp(x) =
// n ln 2 + r. NaN lanes give garbage, which the callers discard.
void Core(__m256 x, __m256* h, __m256* e) noexcept {
  using namespace act;
  __m256 c = _mm256_max_ps(_mm256_set1_ps(kLo), x);
  c = _mm256_min_ps(_mm256_set1_ps(kHi), c);
  const __m256 round = _mm256_set1_ps(kRound);
  const __m256 nf = _mm256_sub_ps(_mm256_add_ps(_mm256_mul_ps(c, _mm256_set1_ps(kInvLn2)), round), round);
  const __m256 r = _mm256_sub_ps(_mm256_sub_ps(c, _mm256_mul_ps(nf, _mm256_set1_ps(kLn2Hi))),
                                 _mm256_mul_ps(nf, _mm256_set1_ps(kLn2Lo)));
  __m256 p = _mm256_set1_ps(kC8);
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC7));
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC6));
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC5));
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC4));
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC3));
  p = _mm256_add_ps(_mm256_mul_ps(p, r), _mm256_set1_ps(kC2));
  *e = _mm256_add_ps(r, _mm256_mul_ps(_mm256_mul_ps(r, r), p));
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvttps_epi32(nf), _mm256_set1_epi32(kHalfBias)), 23);
  *h = _mm256_castsi256_ps(bits);
}

__m256 Expm1(__m256 x) noexcept {
  const __m256 keep = _mm256_cmp_ps(_mm256_andnot_ps(_mm256_set1_ps(-0.0f), x), _mm256_set1_ps(act::kTiny),
                                    _CMP_NGE_UQ);  // NaN, zeros and tiny x: x
  __m256 h, e;
  Core(x, &h, &e);
  const __m256 y = _mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(h, e), _mm256_sub_ps(h, _mm256_set1_ps(0.5f))),
                                 _mm256_set1_ps(2.0f));
  return _mm256_blendv_ps(y, x, keep);
}

__m256 Elu(__m256 x) noexcept {
  return _mm256_blendv_ps(Expm1(x), x, _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_GT_OQ));
}

__m256 Sigmoid(__m256 x) noexcept {
  __m256 h, e;
  Core(_mm256_xor_ps(x, _mm256_set1_ps(-0.0f)), &h, &e);
  const __m256 t = _mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(h, e), h), _mm256_set1_ps(2.0f));  // exp(-x)
  const __m256 s = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_add_ps(_mm256_set1_ps(1.0f), t));
  return _mm256_blendv_ps(s, x, _mm256_cmp_ps(x, x, _CMP_UNORD_Q));
}

// x[0 .. n) = F(x[0 .. n)), 8 at a time, the tail on a padded copy.
template <__m256 (*F)(__m256) noexcept>
void Apply(float* x, std::size_t n) noexcept {
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) _mm256_storeu_ps(x + i, F(_mm256_loadu_ps(x + i)));
  if (i < n) {
    float tail[kLanes] = {};
    std::memcpy(tail, x + i, (n - i) * sizeof(float));
    _mm256_storeu_ps(tail, F(_mm256_loadu_ps(tail)));
    std::memcpy(x + i, tail, (n - i) * sizeof(float));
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

}  // namespace voxtrav::kernels::detail::avx2

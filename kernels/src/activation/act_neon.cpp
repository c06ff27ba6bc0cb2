// NEON activation kernels (ARMv8-A baseline, no flags): the scalar specification (activation.hpp)
// on 4 floats per vector, the same binary32 operations in the same order with separate multiplies
// and adds (VMUL + VADD, never VFMA / VMLA), so every lane gives the scalar variant's bits. The
// scalar early returns (NaN, tiny |x|) are final selects of the input, which discard whatever
// the core computed in those lanes. A tail shorter than 4 floats is run on a zero-padded copy.
#include <arm_neon.h>

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "activation_ops.hpp"

namespace voxtrav::kernels::detail::neon {
namespace {

constexpr std::size_t kLanes = 4;

// The shared core (act_scalar.cpp's Core): *h = 2^(n - 1), *e = expm1(r) for c = clamp(x) =
// n ln 2 + r. NaN lanes give garbage, which the callers discard.
void Core(float32x4_t x, float32x4_t* h, float32x4_t* e) noexcept {
  using namespace act;
  float32x4_t c = vmaxq_f32(vdupq_n_f32(kLo), x);
  c = vminq_f32(vdupq_n_f32(kHi), c);
  const float32x4_t round = vdupq_n_f32(kRound);
  const float32x4_t nf = vsubq_f32(vaddq_f32(vmulq_f32(c, vdupq_n_f32(kInvLn2)), round), round);
  const float32x4_t r = vsubq_f32(vsubq_f32(c, vmulq_f32(nf, vdupq_n_f32(kLn2Hi))),
                                  vmulq_f32(nf, vdupq_n_f32(kLn2Lo)));
  float32x4_t p = vdupq_n_f32(kC8);
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC7));
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC6));
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC5));
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC4));
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC3));
  p = vaddq_f32(vmulq_f32(p, r), vdupq_n_f32(kC2));
  *e = vaddq_f32(r, vmulq_f32(vmulq_f32(r, r), p));
  const int32x4_t bits = vshlq_n_s32(vaddq_s32(vcvtq_s32_f32(nf), vdupq_n_s32(kHalfBias)), 23);
  *h = vreinterpretq_f32_s32(bits);
}

float32x4_t Expm1(float32x4_t x) noexcept {
  // compute: |x| >= 2^-25 (false for NaN, zeros and tiny x, which give x)
  const uint32x4_t compute = vcgeq_f32(vabsq_f32(x), vdupq_n_f32(act::kTiny));
  float32x4_t h, e;
  Core(x, &h, &e);
  const float32x4_t y = vmulq_f32(vaddq_f32(vmulq_f32(h, e), vsubq_f32(h, vdupq_n_f32(0.5f))), vdupq_n_f32(2.0f));
  return vbslq_f32(compute, y, x);
}

float32x4_t Elu(float32x4_t x) noexcept {
  return vbslq_f32(vcgtq_f32(x, vdupq_n_f32(0.0f)), x, Expm1(x));
}

float32x4_t Sigmoid(float32x4_t x) noexcept {
  float32x4_t h, e;
  Core(vnegq_f32(x), &h, &e);
  const float32x4_t t = vmulq_f32(vaddq_f32(vmulq_f32(h, e), h), vdupq_n_f32(2.0f));  // exp(-x)
  const float32x4_t s = vdivq_f32(vdupq_n_f32(1.0f), vaddq_f32(vdupq_n_f32(1.0f), t));
  return vbslq_f32(vceqq_f32(x, x), s, x);  // NaN lanes: x
}

// x[0 .. n) = F(x[0 .. n)), 4 at a time, the tail on a padded copy.
template <float32x4_t (*F)(float32x4_t) noexcept>
void Apply(float* x, std::size_t n) noexcept {
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes) vst1q_f32(x + i, F(vld1q_f32(x + i)));
  if (i < n) {
    float tail[kLanes] = {};
    std::memcpy(tail, x + i, (n - i) * sizeof(float));
    vst1q_f32(tail, F(vld1q_f32(tail)));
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

}  // namespace voxtrav::kernels::detail::neon

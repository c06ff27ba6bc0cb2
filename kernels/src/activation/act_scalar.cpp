// Scalar activation kernels: the specification of expm1, ELU and sigmoid (see activation.hpp), in
// plain C++, one float at a time.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "activation_ops.hpp"

namespace voxtrav::kernels::detail::scalar {
namespace {

// The shared core, for x not NaN: c = x clamped to [kLo, kHi] = n ln 2 + r, *h = 2^(n - 1) and
// *e = expm1(r), so that expm1(c) = (h e + (h - 0.5)) 2 and exp(c) = (h e + h) 2.
void Core(float x, float* h, float* e) noexcept {
  using namespace act;
  float c = x < kLo ? kLo : x;
  c = c > kHi ? kHi : c;
  const float nf = (c * kInvLn2 + kRound) - kRound;
  const float r = (c - nf * kLn2Hi) - nf * kLn2Lo;
  float p = kC8;
  p = p * r + kC7;
  p = p * r + kC6;
  p = p * r + kC5;
  p = p * r + kC4;
  p = p * r + kC3;
  p = p * r + kC2;
  *e = r + (r * r) * p;
  const std::uint32_t bits = static_cast<std::uint32_t>(static_cast<std::int32_t>(nf) + kHalfBias) << 23;
  std::memcpy(h, &bits, sizeof *h);
}

float Expm1(float x) noexcept {
  const float ax = x < 0.0f ? -x : x;
  if (!(ax >= act::kTiny)) return x;  // NaN, zeros and tiny x
  float h, e;
  Core(x, &h, &e);
  return (h * e + (h - 0.5f)) * 2.0f;
}

float Sigmoid(float x) noexcept {
  if (x != x) return x;
  float h, e;
  Core(-x, &h, &e);
  const float t = (h * e + h) * 2.0f;  // exp(-x)
  return 1.0f / (1.0f + t);
}

void Expm1Array(float* x, std::size_t n, Variant* ran) noexcept {
  for (std::size_t i = 0; i < n; ++i) x[i] = Expm1(x[i]);
  if (ran != nullptr) *ran = kSelf;
}

void EluArray(float* x, std::size_t n, Variant* ran) noexcept {
  for (std::size_t i = 0; i < n; ++i) x[i] = x[i] > 0.0f ? x[i] : Expm1(x[i]);
  if (ran != nullptr) *ran = kSelf;
}

void SigmoidArray(float* x, std::size_t n, Variant* ran) noexcept {
  for (std::size_t i = 0; i < n; ++i) x[i] = Sigmoid(x[i]);
  if (ran != nullptr) *ran = kSelf;
}

constexpr ActivationOps kOps = {Expm1Array, EluArray, SigmoidArray};

}  // namespace

const ActivationOps* Activation() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::scalar

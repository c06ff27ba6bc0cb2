// Internal interface between the activation front end (activation.cpp) and its per-ISA variants
// (one source file and one registry line each; see src/registry.hpp for the shape every family
// shares). The rules of src/sparse_conv/sparse_conv_ops.hpp apply: each variant lives in
// voxtrav::kernels::detail::<variant>, defines `const ActivationOps* Activation() noexcept` there,
// writes that namespace's `kSelf` to `ran` (if not null), includes only this header,
// <cstddef>/<cstdint>/<cstring> and its intrinsics header, and defines no inline functions another
// unit could also instantiate.
//
// The constants of the specification (voxtrav/kernels/activation.hpp) are here so that every
// variant uses the same floats.
#pragma once

#include <cstdint>

#include "registry.hpp"
#include "voxtrav/kernels/activation.hpp"

namespace voxtrav::kernels::detail {

struct ActivationOps {
  ActivationFn expm1;
  ActivationFn elu;
  ActivationFn sigmoid;
};

namespace act {
constexpr float kTiny = 2.98023223876953125e-8f;  // 2^-25: below it expm1(x) rounds to x
constexpr float kLo = -20.0f;                      // expm1(x) rounds to -1 for x < -17.33
constexpr float kHi = 88.8f;                       // > log(FLT_MAX) = 88.72; nf <= 128 here
constexpr float kInvLn2 = 1.44269502163e+00f;      // 1 / ln 2
constexpr float kRound = 12582912.0f;              // 1.5 * 2^23: (z + kRound) - kRound = rint(z)
constexpr float kLn2Hi = 6.93359375e-01f;          // 355 / 512: nf * kLn2Hi is exact
constexpr float kLn2Lo = -2.12194440e-04f;         // ln 2 - kLn2Hi
// Taylor coefficients of (expm1(r) - r) / r^2 = 1/2! + r/3! + ... + r^6/8!, |r| <= 0.347.
constexpr float kC2 = 5.0e-01f;
constexpr float kC3 = 1.66666672e-01f;
constexpr float kC4 = 4.16666679e-02f;
constexpr float kC5 = 8.33333377e-03f;
constexpr float kC6 = 1.38888892e-03f;
constexpr float kC7 = 1.98412701e-04f;
constexpr float kC8 = 2.48015876e-05f;
constexpr std::int32_t kHalfBias = 126;            // 2^(n - 1) has exponent bits n + 126
}  // namespace act

}  // namespace voxtrav::kernels::detail

// fp32 activation kernels: expm1, ELU and sigmoid over arrays, in place. The fp32 network applies
// them after each convolution (ApplyActivation in quant.hpp dispatches here); the int8 path uses
// LUTs instead (BuildActivationLut) and never runs these.
//
// Semantics (the scalar variant is the specification; every variant returns the same bits for
// every input, NaNs included). A shared core, for x not NaN:
//     c  = min(max(x, -20), 88.8)                     (x <= -20: expm1 is exactly -1)
//     nf = (c * (1 / ln 2) + 1.5 * 2^23) - 1.5 * 2^23 (round to nearest even, an integral float n)
//     r  = (c - nf * ln2_hi) - nf * ln2_lo            (Cody-Waite; ln2_hi has 9 significant bits)
//     e  = r + (r * r) * P(r)                          (expm1(r), P: Taylor 1/2! .. 1/8!, Horner)
//     h  = 2^(n - 1)                                  (built from the exponent bits; n <= 128)
//   expm1(x)   = !(|x| >= 2^-25) ? x                  (NaN, zeros, tiny x: expm1(x) rounds to x)
//                : (h * e + (h - 0.5)) * 2            (= 2^n e + 2^n - 1; overflows to +inf)
//   elu(x)     = x > 0 ? x : expm1(x)                 (alpha 1)
//   sigmoid(x) = x is NaN ? x : 1 / (1 + t),  t = (h * e + h) * 2 of the core of -x  (t = exp(-x))
// every step one IEEE-754 binary32 operation, round to nearest, in that order, no FMA (the
// project builds with -ffp-contract=off and the SIMD variants use separate multiplies and adds).
// Constants: src/activation/activation_ops.hpp.
//
// Accuracy against std::expm1 and 1 / (1 + std::exp(-x)) in double, in ulp of the correctly
// rounded float result. Checked by tests/kernels/activation on every float whose bit pattern is a
// multiple of 61 (~70 M values) plus every 30th float in [-20, -2^-25]; measured once on all 2^32
// floats (x86-64, 2026-12-24; the avx2 and avx512vnni variants were bit-exact with scalar on all):
//   expm1: at most 2 ulp for every x (measured on all floats: 1.45 ulp, at x = 0.348; 0.85 ulp
//          for x <= 0); -inf and x <= -20 -> exactly -1; +inf and x > log(FLT_MAX) -> +inf;
//          NaN -> the same NaN; -0 -> -0; |x| < 2^-25 -> x;
//   elu:   the same as expm1 for x <= 0, exactly x for x > 0;
//   sigmoid: at most 3 ulp where sigmoid(x) >= 1e-37 (x > -85; measured on all floats: 2.48 ulp,
//          at x = -16.6), otherwise at most 1e-38 absolute (results below 2^-126 are
//          subnormal); +inf and x >= 20 -> 1; -inf -> 0; NaN -> the same NaN.
// std::expm1 itself is not reproducible across libms; these are, across variants and machines (a
// digest of the sweep is recorded in the test and checked on x86-64 and aarch64).
//
// Variants (the registry's activation lines): scalar, avx2 (8 lanes), avx512vnni (16 lanes,
// AVX-512 F only), neon (4 lanes; also under neondot). Tails shorter than a vector run through the
// same vector code on zero-padded lanes.
//
// Allocation: none. Thread-safety: the kernels may run concurrently on distinct arrays.
//
// Like dispatch.hpp this header holds plain structs and declarations only: the per-ISA files
// include it. Include voxtrav/common/status.hpp to call ResolveActivation.
#pragma once

#include <cstddef>

#include "voxtrav/kernels/dispatch.hpp"

namespace voxtrav {
class Status;
}

namespace voxtrav::kernels {

// Applies the function to x[0 .. n) in place (x may be unaligned; n may be 0). If `ran` is not
// null, the variant's code writes its own id there.
using ActivationFn = void (*)(float* x, std::size_t n, Variant* ran) noexcept;

struct ActivationKernel {
  // The code that runs: FamilyVariant(Family::kActivation, requested), e.g. neon for neondot.
  // Every function reports it through `ran`.
  Variant variant = Variant::kScalar;
  ActivationFn expm1 = nullptr;
  ActivationFn elu = nullptr;
  ActivationFn sigmoid = nullptr;
};

// The activation kernels of variant `requested` (kUnsupported if that variant is not compiled in
// or this CPU cannot run it). Never allocates on success.
[[nodiscard]] Status ResolveActivation(Variant requested, ActivationKernel* out) noexcept;

}  // namespace voxtrav::kernels

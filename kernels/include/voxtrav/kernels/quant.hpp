// The int8 scheme: quantization of weights and activations, requantization, activation LUTs and
// batch-norm folding. Everything here runs at model-load / Plan time except Requantize, which is
// the specification every kernel variant reproduces bit for bit.
//
// Theory of operation
// -------------------
// A real value r is represented as r = s * q with an int8 q and a scale s > 0, zero point 0
// (symmetric). Symmetric on purpose: with a zero point z the correction term z * sum(W) of a sparse
// convolution would depend on which neighbours of each output exist.
//  - Activations: one scale per tensor; q in [-128, 127] (the full int8 range).
//  - Weights: one scale per output channel, s_w[c] = max |W[c]| / 127; q in [-127, 127]. -128 is
//    never produced and is rejected by Plan: it keeps |q_x * q_w| <= 16256, so the NEON kernel's sum
//    of two products fits int16 exactly.
//  - Accumulation: acc[c] = bias_q[c] + sum over pairs and input channels of q_w * q_x, in int32,
//    exact in every variant (Plan checks kvol * cin * 16256 + |bias_q| < 2^31, so no overflow).
//    bias_q[c] = round(b[c] / (s_x * s_w[c])).
//  - Requantization to the output scale s_y: the real multiplier M[c] = s_x * s_w[c] / s_y is
//    stored as (m, shift) with M ~= m * 2^(shift - 31), m in [2^30, 2^31), shift in [-31, 30]. Then
//        y = clamp((acc * m + 2^(t - 1)) >> t, -128, 127),   t = 31 - shift in [1, 62],
//    evaluated exactly in 64-bit integers (|acc * m| < 2^62), >> an arithmetic shift. That is ONE
//    rounding step, round-half-up (ties go towards +infinity), as TFLite's TFLITE_SINGLE_ROUNDING /
//    ruy. (The classic gemmlowp form, a rounding doubling high multiply followed by a rounding
//    divide, rounds twice and is not used.)
//  - Activations (ELU, sigmoid) in the int8 domain: a 256-entry table from the pre-activation
//    scale to the activation's output scale, lut[q + 128] = clamp(round(f(q * s_in) / s_out)),
//    applied after requantization. Tables are built in double precision; for results identical
//    across machines, ship the table with the model rather than rebuilding it with another libm.
//  - Batch norm is folded into the float weights and bias before quantization (FoldBatchNorm).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::kernels {

// M ~= multiplier * 2^(shift - 31). multiplier == 0 means M == 0 (the output is 0).
struct QuantMultiplier {
  std::int32_t multiplier = 0;  // Q31 mantissa in [2^30, 2^31), or 0
  std::int32_t shift = 0;       // in [-31, 30]
};

// Nearest representable multiplier. real <= 0 or real < 2^-32 gives {0, 0}; real >= 2^30 saturates
// to {2^31 - 1, 30}.
QuantMultiplier QuantizeMultiplier(double real) noexcept;

// The specification of requantization (see above). Never allocates.
std::int8_t Requantize(std::int32_t acc, QuantMultiplier m) noexcept;

enum class Activation : std::uint8_t { kNone, kElu, kSigmoid };

// f(x) in float: identity, ELU (alpha 1: x > 0 ? x : exp(x) - 1), sigmoid 1 / (1 + exp(-x)), as
// the activation kernels compute them (activation.hpp: a reproducible expm1, within 2 ulp of the
// exact one; every variant gives the same bits).
// One value: the scalar variant's code.
float ApplyActivation(Activation act, float x) noexcept;
// In place over n values: the code of the process-wide variant (ActiveVariant(), resolved once on
// the first call with act != kNone, through a function-local static: make that first call during
// set-up, as Network::Plan's check frame does for the head's sigmoid). Never allocates.
// SparseConvF32 does not use it: it resolves its variant's activation at Plan.
void ApplyActivation(Activation act, float* x, std::size_t n) noexcept;

// lut[q + 128] = clamp(round(f(q * in_scale) / out_scale), -128, 127); round = half away from zero.
std::array<std::int8_t, 256> BuildActivationLut(Activation act, float in_scale, float out_scale);

// round(v / scale) clamped to [-128, 127] (half away from zero). scale > 0.
std::int8_t QuantizeValue(float v, float scale) noexcept;
void QuantizeTensor(const float* x, std::size_t n, float scale, std::int8_t* q) noexcept;
void DequantizeTensor(const std::int8_t* q, std::size_t n, float scale, float* x) noexcept;

// Folds y = gamma * (conv(x) + b - mean) / sqrt(var + eps) + beta into the convolution:
// w[k][c][i] *= g[c], b[c] = (b[c] - mean[c]) * g[c] + beta[c], g = gamma / sqrt(var + eps).
// w: [kvol][cout][cin], bias: [cout] (both updated in place).
void FoldBatchNorm(float* w, float* bias, int kvol, int cin, int cout, const float* gamma,
                   const float* beta, const float* mean, const float* var, float eps) noexcept;

// A convolution layer in the int8 scheme, ready for SparseConvI8::Plan.
struct QuantizedConv {
  int kvol = 0, cin = 0, cout = 0;
  std::vector<std::int8_t> weights;      // [kvol][cout][cin], values in [-127, 127]
  std::vector<std::int32_t> bias;        // [cout], in units of in_scale * weight_scale[c]
  std::vector<QuantMultiplier> requant;  // [cout]: acc -> int8 at out_scale
  std::vector<float> weight_scale;       // [cout]
  float in_scale = 1.0f;                 // scale of the input activations
  float out_scale = 1.0f;                // scale of the requantized (pre-LUT) output
  bool has_lut = false;                  // if set, y = lut[y + 128] after requantization
  std::array<std::int8_t, 256> lut{};
};

// Quantizes float weights [kvol][cout][cin] and bias [cout] (nullptr = zeros) for an input scale
// and an output scale. A channel whose weights are all zero gets scale 1.
Status QuantizeConv(const float* w, const float* bias, int kvol, int cin, int cout, float in_scale,
                    float out_scale, QuantizedConv* q);

// Element-wise addition of two sparse tensors on the union of their coordinates (skip
// connections); see UnionCoords. A row missing on one side contributes zero.
//   out[u] = a[i] + b[j] where map_a[i] == u, map_b[j] == u (a missing term is 0), for the union
//   rows u in [u_begin, u_end) (rows of c values; every one of them is written, no other). The
//   maps must be strictly increasing, as UnionCoords produces them; a range not starting at 0
//   finds its first a and b rows by binary search, so disjoint ranges may run on different
//   threads. Never allocates.
void UnionAddF32(const float* a, const std::int32_t* map_a, std::int32_t n_a, const float* b,
                 const std::int32_t* map_b, std::int32_t n_b, std::int32_t c, float* out, std::int32_t u_begin,
                 std::int32_t u_end) noexcept;

// int8 union addition with one rounding: y = clamp((qa * ma + qb * mb + 2^(t-1)) >> t), where
// ma / 2^t ~= s_a / s_out and mb / 2^t ~= s_b / s_out.
struct AddRequant {
  std::int64_t ma = 0, mb = 0;
  int t = 1;
};
AddRequant MakeAddRequant(float s_a, float s_b, float s_out) noexcept;
void UnionAddI8(const std::int8_t* a, const std::int32_t* map_a, std::int32_t n_a, const std::int8_t* b,
                const std::int32_t* map_b, std::int32_t n_b, std::int32_t c, const AddRequant& rq,
                std::int8_t* out, std::int32_t u_begin, std::int32_t u_end) noexcept;

// Row gather (pruning compaction): dst[j] = src[rows[j]], rows of c elements.
void GatherRows(const float* src, std::int32_t c, const std::int32_t* rows, std::int32_t n, float* dst) noexcept;
void GatherRows(const std::int8_t* src, std::int32_t c, const std::int32_t* rows, std::int32_t n,
                std::int8_t* dst) noexcept;

}  // namespace voxtrav::kernels

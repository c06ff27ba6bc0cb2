// The int8 scheme (quant.hpp): multiplier encoding, single-rounding requantization, LUTs, batch
// norm folding, weight quantization, union additions.
#include "voxtrav/kernels/quant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace voxtrav::kernels {
namespace {

TEST(QuantizeMultiplierTest, EncodesMantissaAndShift) {
  const QuantMultiplier half = QuantizeMultiplier(0.5);
  EXPECT_EQ(half.multiplier, 1 << 30);
  EXPECT_EQ(half.shift, 0);
  const QuantMultiplier one = QuantizeMultiplier(1.0);
  EXPECT_EQ(one.multiplier, 1 << 30);
  EXPECT_EQ(one.shift, 1);
  EXPECT_EQ(QuantizeMultiplier(0.0).multiplier, 0);
  EXPECT_EQ(QuantizeMultiplier(-1.0).multiplier, 0);
  EXPECT_EQ(QuantizeMultiplier(1e-12).multiplier, 0);
  const QuantMultiplier big = QuantizeMultiplier(1e12);
  EXPECT_EQ(big.shift, 30);
  std::mt19937 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const double real = std::ldexp(1.0 + (rng() % 100000) / 100000.0, static_cast<int>(rng() % 40) - 32);
    const QuantMultiplier m = QuantizeMultiplier(real);
    ASSERT_GE(m.multiplier, 1 << 30);
    const double back = m.multiplier * std::ldexp(1.0, m.shift - 31);
    EXPECT_NEAR(back / real, 1.0, 1e-9);
  }
}

// Requantize == round-half-up(acc * M) clamped, with M = m * 2^(shift - 31) exactly, for random
// values across the whole shift range, checked with long double arithmetic (exact here: 64-bit
// mantissa covers |acc * m| < 2^62).
TEST(RequantizeTest, SingleRoundingHalfUp) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < 50000; ++i) {
    QuantMultiplier m;
    m.multiplier = static_cast<std::int32_t>((1u << 30) + (rng() % (1u << 30)));
    m.shift = static_cast<std::int32_t>(rng() % 62) - 31;
    const auto mag = static_cast<std::int64_t>(rng() >> (rng() % 31 + 33));  // [0, 2^31)
    const auto acc = static_cast<std::int32_t>((rng() & 1) ? mag : -mag);
    const long double exact = static_cast<long double>(acc) * m.multiplier / std::ldexp(1.0L, 31 - m.shift);
    long double r = std::floor(exact + 0.5L);
    r = r < -128 ? -128 : (r > 127 ? 127 : r);
    ASSERT_EQ(Requantize(acc, m), static_cast<int>(r)) << acc << " " << m.multiplier << " " << m.shift;
  }
}

TEST(RequantizeTest, TiesGoTowardsPlusInfinity) {
  const QuantMultiplier half = QuantizeMultiplier(0.5);
  EXPECT_EQ(Requantize(1, half), 1);    // 0.5 -> 1
  EXPECT_EQ(Requantize(-1, half), 0);   // -0.5 -> 0
  EXPECT_EQ(Requantize(3, half), 2);    // 1.5 -> 2
  EXPECT_EQ(Requantize(-3, half), -1);  // -1.5 -> -1
  EXPECT_EQ(Requantize(1000, half), 127);
  EXPECT_EQ(Requantize(-1000, half), -128);
  EXPECT_EQ(Requantize(2147483647, QuantMultiplier{2147483647, 30}), 127);
  EXPECT_EQ(Requantize(-2147483647 - 1, QuantMultiplier{2147483647, 30}), -128);
  EXPECT_EQ(Requantize(123456, QuantMultiplier{}), 0);
}

TEST(ActivationLutTest, MatchesFloatFunctionRounded) {
  const float s_in = 0.05f, s_out = 0.02f;
  const auto elu = BuildActivationLut(Activation::kElu, s_in, s_out);
  const auto sig = BuildActivationLut(Activation::kSigmoid, s_in, 1.0f / 255.0f);
  for (int q = -128; q < 128; ++q) {
    const double x = q * static_cast<double>(s_in);
    const double e = x > 0 ? x : std::expm1(x);
    EXPECT_EQ(elu[static_cast<std::size_t>(q + 128)], std::max(-128L, std::min(127L, std::lround(e / s_out))));
    const double s = 1.0 / (1.0 + std::exp(-x));
    EXPECT_EQ(sig[static_cast<std::size_t>(q + 128)], std::max(-128L, std::min(127L, std::lround(s * 255.0))));
  }
  EXPECT_EQ(elu[128], 0);
  EXPECT_EQ(elu[0], -50);  // ELU saturates at -1: -1 / 0.02
  EXPECT_FLOAT_EQ(ApplyActivation(Activation::kElu, -1000.0f), -1.0f);
  EXPECT_FLOAT_EQ(ApplyActivation(Activation::kSigmoid, 0.0f), 0.5f);
}

TEST(FoldBatchNormTest, FoldedConvEqualsConvThenBatchNorm) {
  const int kvol = 2, cin = 3, cout = 2;
  std::vector<float> w = {1, 2, 3, 4, 5, 6, -1, -2, -3, 0.5f, 0.25f, 0.125f};
  std::vector<float> b = {0.1f, -0.2f};
  const float gamma[] = {2.0f, 0.5f}, beta[] = {0.3f, -0.4f}, mean[] = {1.0f, -1.0f}, var[] = {4.0f, 0.25f};
  const float x0[] = {0.2f, -0.3f, 0.7f}, x1[] = {1.0f, 0.0f, -1.0f};
  auto conv = [&](const std::vector<float>& ww, const std::vector<float>& bb, int c) {
    float s = bb[static_cast<std::size_t>(c)];
    for (int i = 0; i < cin; ++i) s += ww[static_cast<std::size_t>((0 * cout + c) * cin + i)] * x0[i] + ww[static_cast<std::size_t>((1 * cout + c) * cin + i)] * x1[i];
    return s;
  };
  std::vector<float> wf = w, bf = b;
  FoldBatchNorm(wf.data(), bf.data(), kvol, cin, cout, gamma, beta, mean, var, 1e-5f);
  for (int c = 0; c < cout; ++c) {
    const float ref = gamma[c] * (conv(w, b, c) - mean[c]) / std::sqrt(var[c] + 1e-5f) + beta[c];
    EXPECT_NEAR(conv(wf, bf, c), ref, 1e-5f);
  }
}

TEST(QuantizeConvTest, PerChannelSymmetricWeights) {
  const int kvol = 1, cin = 4, cout = 3;
  const std::vector<float> w = {0.5f, -1.0f, 0.25f, 0.0f, 10.0f, -5.0f, 2.5f, 1.0f, 0, 0, 0, 0};
  const std::vector<float> b = {0.1f, 1.0f, 0.0f};
  QuantizedConv q;
  ASSERT_TRUE(QuantizeConv(w.data(), b.data(), kvol, cin, cout, 0.1f, 0.2f, &q).ok());
  EXPECT_EQ(q.weights[1], -127);
  EXPECT_NEAR(q.weights[0], 63.5, 0.5);  // 0.5 / (1 / 127)
  EXPECT_EQ(q.weights[4], 127);
  EXPECT_NEAR(q.weights[5], -63.5, 0.5);
  EXPECT_FLOAT_EQ(q.weight_scale[2], 1.0f);  // all-zero channel
  EXPECT_EQ(q.bias[0], std::lround(0.1 / (0.1 * (1.0 / 127))));
  const double m0 = static_cast<double>(0.1f) * q.weight_scale[0] / 0.2f;
  EXPECT_NEAR(q.requant[0].multiplier * std::ldexp(1.0, q.requant[0].shift - 31), m0, m0 * 1e-9);
  for (auto v : q.weights) EXPECT_GE(v, -127);
  EXPECT_FALSE(QuantizeConv(w.data(), b.data(), kvol, cin, cout, 0.0f, 0.2f, &q).ok());
  EXPECT_FALSE(QuantizeConv(w.data(), b.data(), 0, cin, cout, 0.1f, 0.2f, &q).ok());
}

TEST(UnionAddTest, Float32AndInt8) {
  // U = {0, 1, 2, 3}; a on rows {0, 2}, b on rows {1, 2, 3}.
  const std::int32_t ma[] = {0, 2}, mb[] = {1, 2, 3};
  const float a[] = {1, 2, 3, 4}, b[] = {10, 20, 30, 40, 50, 60};
  float out[8];
  UnionAddF32(a, ma, 2, b, mb, 3, 2, out, 0, 4);
  const float ref[] = {1, 2, 10, 20, 33, 44, 50, 60};
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(out[i], ref[i]);

  // int8: s_a = 0.1, s_b = 0.2, s_out = 0.4 -> y = round(qa / 4 + qb / 2).
  const AddRequant rq = MakeAddRequant(0.1f, 0.2f, 0.4f);
  const std::int8_t qa[] = {2, -2, 127, -128}, qb[] = {1, -1, 127, 127, -128, -128};
  std::int8_t qo[8];
  UnionAddI8(qa, ma, 2, qb, mb, 3, 2, rq, qo, 0, 4);
  // row0: 2/4 = 0.5 -> 1; -2/4 = -0.5 -> 0. row1: 1/2 -> 1; -1/2 -> 0.
  // row2: 127/4 + 127/2 = 95.25 -> 95; -128/4 + 127/2 = 31.5 -> 32. row3: -64, -64.
  const std::int8_t qref[] = {1, 0, 1, 0, 95, 32, -64, -64};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(qo[i], qref[i]) << i;

  // Row ranges (as the network's chunks run them): each writes its rows only, and together they
  // give the whole result.
  const std::int32_t cuts[] = {0, 1, 3, 4};
  float part[8] = {-1, -1, -1, -1, -1, -1, -1, -1};
  std::int8_t qpart[8] = {-7, -7, -7, -7, -7, -7, -7, -7};
  UnionAddF32(a, ma, 2, b, mb, 3, 2, part, 1, 3);
  UnionAddI8(qa, ma, 2, qb, mb, 3, 2, rq, qpart, 1, 3);
  EXPECT_EQ(part[0], -1.0f);
  EXPECT_EQ(part[6], -1.0f);
  EXPECT_EQ(qpart[1], -7);
  EXPECT_EQ(qpart[7], -7);
  for (int r = 0; r < 3; ++r) {
    UnionAddF32(a, ma, 2, b, mb, 3, 2, part, cuts[r], cuts[r + 1]);
    UnionAddI8(qa, ma, 2, qb, mb, 3, 2, rq, qpart, cuts[r], cuts[r + 1]);
  }
  for (int i = 0; i < 8; ++i) {
    EXPECT_FLOAT_EQ(part[i], ref[i]) << i;
    EXPECT_EQ(qpart[i], qref[i]) << i;
  }
}

TEST(GatherRowsTest, CompactsRows) {
  const std::int8_t src[] = {1, 2, 3, 4, 5, 6};
  const std::int32_t rows[] = {2, 0};
  std::int8_t dst[4];
  GatherRows(src, 2, rows, 2, dst);
  EXPECT_EQ(dst[0], 5);
  EXPECT_EQ(dst[3], 2);
  const float fs[] = {1, 2, 3};
  float fd[2];
  const std::int32_t r1[] = {2, 1};
  GatherRows(fs, 1, r1, 2, fd);
  EXPECT_EQ(fd[0], 3.0f);
  EXPECT_EQ(fd[1], 2.0f);
}

}  // namespace
}  // namespace voxtrav::kernels

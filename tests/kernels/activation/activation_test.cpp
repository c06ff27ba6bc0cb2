// fp32 activation kernels (activation.hpp): the scalar specification against std::expm1 and
// 1 / (1 + exp(-x)) in double over a dense sweep of every float (the stated ulp bounds) and on the
// special values; every compiled variant this CPU runs against the scalar one bit for bit, on the
// same sweep and at every length around its vector width (tails); the code that ran reports
// itself; ApplyActivation (quant.hpp) runs the same kernels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/activation.hpp"
#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/quant.hpp"

namespace voxtrav::kernels {
namespace {

// Bounds stated in activation.hpp.
constexpr double kExpm1MaxUlp = 2.0;
constexpr double kSigmoidMaxUlp = 3.0;
constexpr double kSigmoidTinyAbs = 1e-38;

std::uint32_t Bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

float FromBits(std::uint32_t b) {
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
}

ActivationKernel Resolve(Variant v) {
  ActivationKernel k;
  const Status st = ResolveActivation(v, &k);
  EXPECT_TRUE(st.ok()) << st.message();
  return k;
}

Variant ActivationCode(Variant v) { return FamilyVariant(Family::kActivation, v); }

std::vector<Variant> RunnableVariants() {
  std::vector<Variant> out;
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    if (VariantRunnable(v, DetectCpuFeatures())) out.push_back(v);
  }
  return out;
}

// Every float whose bit pattern is a multiple of `stride` (both signs, NaNs and infinities
// included), then the specials, then every (stride / 2)-th float in [-20, -2^-25] (where ELU
// matters), handed to `fn(x, n)` in chunks of at most 1 M + 3 floats (an odd length: tails).
template <typename Fn>
void ForEachChunk(std::uint32_t stride, Fn fn) {
  constexpr std::size_t kChunk = (std::size_t{1} << 20) + 3;
  std::vector<float> v;
  v.reserve(kChunk);
  auto push = [&](float f) {
    v.push_back(f);
    if (v.size() == kChunk) {
      fn(v.data(), v.size());
      v.clear();
    }
  };
  for (std::uint64_t b = 0; b <= 0xffffffffu; b += stride) push(FromBits(static_cast<std::uint32_t>(b)));
  const float f_max = std::numeric_limits<float>::max();
  const float f_min = std::numeric_limits<float>::denorm_min();
  for (float s : {0.0f, -0.0f, f_min, -f_min, 2.98023224e-8f, -2.98023224e-8f, 2.9802321e-8f, -2.9802321e-8f,
                  1e-7f, -1e-7f, 0.3465736f, -0.3465736f, 0.3465737f, -0.3465737f, -17.32868f, -17.3287f, -20.0f,
                  -20.000002f, -19.999998f, 88.7f, 88.72283f, 88.722839f, 88.8f, 88.80001f, 100.0f, -100.0f,
                  f_max, -f_max, std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                  std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN()}) {
    push(s);
  }
  for (std::uint32_t b = Bits(-20.0f); b >= Bits(-2.98023224e-8f); b -= stride / 2) push(FromBits(b));
  if (!v.empty()) fn(v.data(), v.size());
}

// Stride 61: ~70 M + 8 M floats natively. Under emulation (VOXTRAV_EXPECT_KERNELS is set by the
// ARM / x86-emulation jobs) 1021 (~4.7 M floats) keeps the test within its timeout.
std::uint32_t SweepStride() { return std::getenv("VOXTRAV_EXPECT_KERNELS") != nullptr ? 1021u : 61u; }

// |got - exact| in units of the last place of the float nearest `exact` (subnormal spacing at
// least); infinite if `got` is not finite where `exact` is, or is NaN.
double UlpError(float got, double exact) {
  if (std::isnan(got)) return std::numeric_limits<double>::infinity();
  const double e = static_cast<float>(exact);  // the correctly rounded result (or +-inf)
  if (std::isinf(e)) return std::isinf(got) && (got > 0) == (e > 0) ? 0.0 : std::numeric_limits<double>::infinity();
  if (std::isinf(got)) return std::numeric_limits<double>::infinity();
  int exp = 0;
  std::frexp(e, &exp);  // |e| in [2^(exp-1), 2^exp)
  const double ulp = std::ldexp(1.0, std::max(exp - 24, -149));
  return std::fabs(static_cast<double>(got) - exact) / ulp;
}

std::vector<float> Applied(ActivationFn f, std::vector<float> x, Variant* ran) {
  f(x.data(), x.size(), ran);
  return x;
}

TEST(ActivationScalar, Expm1IsWithinTheStatedUlpOnTheSweep) {
  const ActivationKernel k = Resolve(Variant::kScalar);
  double worst = 0.0, worst_abs_near0 = 0.0;
  float worst_x = 0.0f;
  std::size_t finite = 0, nan_mismatch = 0;
  std::vector<float> y;
  ForEachChunk(SweepStride(), [&](const float* x, std::size_t n) {
    y.assign(x, x + n);
    Variant ran = Variant::kNeon;
    k.expm1(y.data(), n, &ran);
    EXPECT_EQ(ran, Variant::kScalar);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(x[i])) {
        nan_mismatch += Bits(y[i]) != Bits(x[i]);  // the same NaN
        continue;
      }
      const double exact = std::expm1(static_cast<double>(x[i]));
      const double err = UlpError(y[i], exact);
      if (err > worst) {
        worst = err;
        worst_x = x[i];
      }
      if (std::fabs(x[i]) < 1e-3f) worst_abs_near0 = std::max(worst_abs_near0, std::fabs(y[i] - exact));
      ++finite;
    }
  });
  EXPECT_EQ(nan_mismatch, 0u);
  std::printf("expm1: %zu non-NaN floats, max error %.3f ulp at x = %.9g (bound %.1f); max abs error for |x| < 1e-3: %.3g\n",
              finite, worst, static_cast<double>(worst_x), kExpm1MaxUlp, worst_abs_near0);
  EXPECT_LE(worst, kExpm1MaxUlp) << "at x = " << worst_x;
}

TEST(ActivationScalar, EluAndSigmoidAreWithinTheStatedBoundsOnTheSweep) {
  const ActivationKernel k = Resolve(Variant::kScalar);
  double worst_elu = 0.0, worst_sig = 0.0, worst_sig_abs = 0.0;
  float worst_sig_x = 0.0f;
  std::size_t bad = 0;  // NaN not kept, ELU not the identity for x > 0, sigmoid outside [0, 1]
  std::vector<float> elu, sig;
  ForEachChunk(SweepStride(), [&](const float* x, std::size_t n) {
    elu.assign(x, x + n);
    sig.assign(x, x + n);
    k.elu(elu.data(), n, nullptr);
    k.sigmoid(sig.data(), n, nullptr);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(x[i])) {
        bad += !std::isnan(elu[i]) || !std::isnan(sig[i]);
        continue;
      }
      const double d = x[i];
      if (x[i] > 0.0f) {
        bad += Bits(elu[i]) != Bits(x[i]);
      } else {
        worst_elu = std::max(worst_elu, UlpError(elu[i], std::expm1(d)));
      }
      const double s = 1.0 / (1.0 + std::exp(-d));
      if (s < 1e-37) {
        worst_sig_abs = std::max(worst_sig_abs, std::fabs(sig[i] - s));
      } else {
        const double err = UlpError(sig[i], s);
        if (err > worst_sig) {
          worst_sig = err;
          worst_sig_x = x[i];
        }
      }
      bad += !(sig[i] >= 0.0f && sig[i] <= 1.0f);
    }
  });
  EXPECT_EQ(bad, 0u);
  std::printf("elu: max error %.3f ulp for x <= 0; sigmoid: max error %.3f ulp at x = %.9g, %.3g absolute where "
              "sigmoid < 1e-37\n",
              worst_elu, worst_sig, static_cast<double>(worst_sig_x), worst_sig_abs);
  EXPECT_LE(worst_elu, kExpm1MaxUlp);
  EXPECT_LE(worst_sig, kSigmoidMaxUlp) << "at x = " << worst_sig_x;
  EXPECT_LE(worst_sig_abs, kSigmoidTinyAbs);
}

TEST(ActivationScalar, SpecialValues) {
  const ActivationKernel k = Resolve(Variant::kScalar);
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto one = [](ActivationFn f, float x) {
    f(&x, 1, nullptr);
    return x;
  };
  EXPECT_EQ(one(k.expm1, -inf), -1.0f);
  EXPECT_EQ(one(k.expm1, -20.0f), -1.0f);
  EXPECT_EQ(one(k.expm1, -17.5f), -1.0f);
  EXPECT_EQ(one(k.expm1, -1000.0f), -1.0f);
  EXPECT_EQ(one(k.expm1, inf), inf);
  EXPECT_EQ(one(k.expm1, 88.73f), inf);
  EXPECT_TRUE(std::isfinite(one(k.expm1, 88.72f)));
  EXPECT_EQ(one(k.expm1, std::numeric_limits<float>::max()), inf);
  EXPECT_EQ(Bits(one(k.expm1, -0.0f)), Bits(-0.0f));
  EXPECT_EQ(Bits(one(k.expm1, 0.0f)), Bits(0.0f));
  EXPECT_EQ(one(k.expm1, 1e-30f), 1e-30f);
  EXPECT_EQ(one(k.expm1, -1e-30f), -1e-30f);
  EXPECT_TRUE(std::isnan(one(k.expm1, nan)));
  EXPECT_EQ(one(k.elu, -inf), -1.0f);
  EXPECT_EQ(one(k.elu, inf), inf);
  EXPECT_EQ(one(k.elu, 3.5f), 3.5f);
  EXPECT_EQ(Bits(one(k.elu, -0.0f)), Bits(-0.0f));
  EXPECT_TRUE(std::isnan(one(k.elu, nan)));
  EXPECT_EQ(one(k.sigmoid, 0.0f), 0.5f);
  EXPECT_EQ(one(k.sigmoid, inf), 1.0f);
  EXPECT_EQ(one(k.sigmoid, 30.0f), 1.0f);
  EXPECT_EQ(one(k.sigmoid, -inf), 0.0f);
  EXPECT_EQ(one(k.sigmoid, -200.0f), 0.0f);
  EXPECT_TRUE(std::isnan(one(k.sigmoid, nan)));
}

// The results are the same bits on every machine: an FNV-1a digest of expm1, ELU and sigmoid of
// the active variant on the stride-1021 sweep (~4.7 M floats), recorded on x86-64 and checked on
// aarch64 by the ARM job (and on every variant, as the variants are bit-exact with scalar).
TEST(ActivationScalar, SweepDigestIsTheSameOnEveryMachine) {
  constexpr std::uint64_t kRecorded = 0xca41c1787e6a9dddULL;
  const ActivationKernel k = Resolve(ActiveVariant());
  std::uint64_t h = 1469598103934665603ULL;
  std::vector<float> y;
  for (ActivationFn f : {k.expm1, k.elu, k.sigmoid}) {
    ForEachChunk(1021u, [&](const float* x, std::size_t n) {
      y.assign(x, x + n);
      f(y.data(), n, nullptr);
      for (float v : y) {
        const std::uint32_t b = Bits(v);
        for (int byte = 0; byte < 4; ++byte) h = (h ^ ((b >> (8 * byte)) & 0xffu)) * 1099511628211ULL;
      }
    });
  }
  std::printf("activation digest (%s): %016llx\n", VariantName(k.variant), static_cast<unsigned long long>(h));
  EXPECT_EQ(h, kRecorded);
}

// Every variant gives the scalar variant's bits on the whole sweep, NaNs included, and reports
// the code that ran.
TEST(ActivationVariants, EveryRunnableVariantMatchesScalarBitForBit) {
  const ActivationKernel ref = Resolve(Variant::kScalar);
  int compared = 0;
  for (Variant v : RunnableVariants()) {
    const ActivationKernel k = Resolve(v);
    EXPECT_EQ(k.variant, ActivationCode(v));
    const ActivationFn fns[3] = {k.expm1, k.elu, k.sigmoid};
    const ActivationFn refs[3] = {ref.expm1, ref.elu, ref.sigmoid};
    std::size_t count = 0;
    std::vector<float> got, want;
    for (int f = 0; f < 3; ++f) {
      std::size_t mismatches = 0;
      float first = 0.0f, first_got = 0.0f, first_want = 0.0f;
      count = 0;
      ForEachChunk(SweepStride(), [&](const float* x, std::size_t n) {
        got.assign(x, x + n);
        want.assign(x, x + n);
        Variant ran = v == Variant::kScalar ? Variant::kNeon : Variant::kScalar;
        fns[f](got.data(), n, &ran);
        refs[f](want.data(), n, nullptr);
        EXPECT_EQ(ran, ActivationCode(v)) << VariantName(v);
        for (std::size_t i = 0; i < n; ++i) {
          if (Bits(got[i]) != Bits(want[i]) && mismatches++ == 0) {
            first = x[i];
            first_got = got[i];
            first_want = want[i];
          }
        }
        count += n;
      });
      EXPECT_EQ(mismatches, 0u) << VariantName(v) << " function " << f << ": first at x = " << first << " got "
                                << first_got << " want " << first_want;
    }
    std::printf("activation %s (code %s): bit-exact with scalar on %zu floats x 3 functions\n", VariantName(v),
                VariantName(k.variant), count);
    ++compared;
  }
  EXPECT_GE(compared, 1);
}

// Lengths 0 .. 40 at every offset of a guarded buffer: the tail is right and nothing outside
// [0, n) is written.
TEST(ActivationVariants, TailsAndUnalignedArrays) {
  const ActivationKernel ref = Resolve(Variant::kScalar);
  for (Variant v : RunnableVariants()) {
    const ActivationKernel k = Resolve(v);
    for (std::size_t off = 0; off < 8; ++off) {
      for (std::size_t n = 0; n <= 40; ++n) {
        std::vector<float> buf(off + n + 8, 12345.0f);
        for (std::size_t i = 0; i < n; ++i) buf[off + i] = -3.0f + 0.37f * static_cast<float>(i);
        std::vector<float> want(buf.begin() + static_cast<std::ptrdiff_t>(off),
                                buf.begin() + static_cast<std::ptrdiff_t>(off + n));
        ref.elu(want.data(), want.size(), nullptr);
        k.elu(buf.data() + off, n, nullptr);
        for (std::size_t i = 0; i < buf.size(); ++i) {
          const bool inside = i >= off && i < off + n;
          ASSERT_EQ(buf[i], inside ? want[i - off] : 12345.0f) << VariantName(v) << " off " << off << " n " << n;
        }
      }
    }
  }
}

TEST(ActivationVariants, VariantMapping) {
  EXPECT_EQ(ActivationCode(Variant::kScalar), Variant::kScalar);
  if (VariantCompiled(Variant::kAvx2)) {
    EXPECT_EQ(ActivationCode(Variant::kAvx2), Variant::kAvx2);
    EXPECT_EQ(ActivationCode(Variant::kAvx512vnni), Variant::kAvx512vnni);
  }
  if (VariantCompiled(Variant::kNeon)) {
    EXPECT_EQ(ActivationCode(Variant::kNeon), Variant::kNeon);
    EXPECT_EQ(ActivationCode(Variant::kNeondot), Variant::kNeon);
  }
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    if (VariantRunnable(v, DetectCpuFeatures())) continue;
    ActivationKernel k;
    EXPECT_EQ(ResolveActivation(v, &k).code(), StatusCode::kUnsupported) << VariantName(v);
  }
}

// ApplyActivation (quant.hpp): one value runs the scalar code, arrays the process-wide variant's;
// both give the kernels' bits. Under the ARM / x86-emulation jobs VOXTRAV_EXPECT_KERNELS names the
// variant the emulated CPU must take.
TEST(ActivationDispatch, ApplyActivationRunsTheActiveVariant) {
  const ActivationKernel active = Resolve(ActiveVariant());
  EXPECT_EQ(active.variant, ActivationCode(ActiveVariant()));
  std::vector<float> x;
  for (int i = -400; i < 400; ++i) x.push_back(0.031f * static_cast<float>(i));
  for (Activation act : {Activation::kElu, Activation::kSigmoid}) {
    Variant ran = Variant::kScalar;
    const std::vector<float> want = Applied(act == Activation::kElu ? active.elu : active.sigmoid, x, &ran);
    EXPECT_EQ(ran, ActivationCode(ActiveVariant()));
    std::vector<float> got = x;
    ApplyActivation(act, got.data(), got.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      ASSERT_EQ(Bits(got[i]), Bits(want[i])) << x[i];
      ASSERT_EQ(Bits(ApplyActivation(act, x[i])), Bits(want[i])) << x[i];
    }
  }
  std::vector<float> same = x;
  ApplyActivation(Activation::kNone, same.data(), same.size());
  EXPECT_EQ(same, x);
  std::printf("active kernel variant: %s, activation ran: %s\n", VariantName(ActiveVariant()),
              VariantName(active.variant));
  if (const char* expect = std::getenv("VOXTRAV_EXPECT_KERNELS")) {
    Variant e = Variant::kScalar;
    ASSERT_TRUE(ParseVariant(expect, &e)) << expect;
    EXPECT_EQ(active.variant, ActivationCode(e));
  }
}

}  // namespace
}  // namespace voxtrav::kernels

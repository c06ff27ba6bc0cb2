// Dispatch: the pure choice function, names, and the process-wide choice.
#include "voxtrav/kernels/dispatch.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

namespace voxtrav::kernels {
namespace {

TEST(DispatchTest, NamesRoundTrip) {
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    Variant back = Variant::kScalar;
    ASSERT_TRUE(ParseVariant(VariantName(v), &back));
    EXPECT_EQ(back, v);
  }
  Variant untouched = Variant::kAvx2;
  EXPECT_FALSE(ParseVariant("sse2", &untouched));
  EXPECT_FALSE(ParseVariant(nullptr, &untouched));
  EXPECT_EQ(untouched, Variant::kAvx2);
}

TEST(DispatchTest, ScalarAlwaysCompiledAndRunnable) {
  EXPECT_TRUE(VariantCompiled(Variant::kScalar));
  EXPECT_TRUE(VariantRunnable(Variant::kScalar, CpuFeatures{}));
  const DispatchChoice c = ChooseVariant(CpuFeatures{}, nullptr);
  EXPECT_EQ(c.variant, Variant::kScalar);
  EXPECT_FALSE(c.forced);
  EXPECT_FALSE(c.forced_ignored);
}

TEST(DispatchTest, ForcingAndIgnoredForcing) {
  CpuFeatures all;
  all.avx2 = all.fma = all.avx512_vnni = all.neon = all.neon_dotprod = true;
  const DispatchChoice s = ChooseVariant(all, "scalar");
  EXPECT_EQ(s.variant, Variant::kScalar);
  EXPECT_TRUE(s.forced);
  const DispatchChoice bogus = ChooseVariant(all, "bogus");
  EXPECT_TRUE(bogus.forced_ignored);
  EXPECT_EQ(bogus.variant, ChooseVariant(all, nullptr).variant);
  EXPECT_EQ(ChooseVariant(all, "").variant, ChooseVariant(all, nullptr).variant);
  // Never chosen if the CPU lacks it, even when forced.
  EXPECT_TRUE(ChooseVariant(CpuFeatures{}, "neondot").forced_ignored);
  EXPECT_TRUE(ChooseVariant(CpuFeatures{}, "avx2").forced_ignored);
  EXPECT_EQ(ChooseVariant(CpuFeatures{}, "avx2").variant, Variant::kScalar);
}

TEST(DispatchTest, PreferenceFollowsCpuAndBuild) {
#if defined(__x86_64__)
  CpuFeatures avx2;
  avx2.avx2 = avx2.fma = true;
  EXPECT_EQ(ChooseVariant(avx2, nullptr).variant, Variant::kAvx2);
  CpuFeatures no_fma;
  no_fma.avx2 = true;
  EXPECT_EQ(ChooseVariant(no_fma, nullptr).variant, Variant::kScalar);
  EXPECT_FALSE(VariantCompiled(Variant::kNeon));
#elif defined(__aarch64__)
  CpuFeatures carmel;
  carmel.neon = true;
  EXPECT_EQ(ChooseVariant(carmel, nullptr).variant, Variant::kNeon);
  EXPECT_TRUE(ChooseVariant(carmel, "neondot").forced_ignored);
  EXPECT_EQ(ChooseVariant(carmel, "neondot").variant, Variant::kNeon);
  CpuFeatures orin = carmel;
  orin.neon_dotprod = true;
  EXPECT_EQ(ChooseVariant(orin, nullptr).variant, Variant::kNeondot);
  EXPECT_EQ(ChooseVariant(orin, "neon").variant, Variant::kNeon);
  EXPECT_FALSE(VariantCompiled(Variant::kAvx2));
#endif
}

// Every family's table entry for a variant is that variant's own code or an earlier variant's that
// a CPU running the variant can run too (the registry's fallback rule).
TEST(DispatchTest, FamilyVariantFallsBackToRunnableCode) {
  CpuFeatures avx2;
  avx2.avx2 = avx2.fma = true;
  CpuFeatures x86 = avx2;
  x86.avx512_vnni = true;
  CpuFeatures carmel;
  carmel.neon = true;
  CpuFeatures orin = carmel;
  orin.neon_dotprod = true;
  const CpuFeatures cpus[] = {CpuFeatures{}, avx2, x86, carmel, orin, DetectCpuFeatures()};
  for (int fi = 0; fi < kFamilyCount; ++fi) {
    const auto f = static_cast<Family>(fi);
    EXPECT_EQ(FamilyVariant(f, Variant::kScalar), Variant::kScalar);
    for (int i = 0; i < kVariantCount; ++i) {
      const auto v = static_cast<Variant>(i);
      const Variant code = FamilyVariant(f, v);
      EXPECT_LE(code, v) << VariantName(v);
      EXPECT_TRUE(VariantCompiled(code)) << VariantName(v);
      for (const CpuFeatures& cpu : cpus) {
        if (VariantRunnable(v, cpu)) {
          EXPECT_TRUE(VariantRunnable(code, cpu)) << VariantName(v);
        }
      }
    }
  }
#if defined(__x86_64__)
  EXPECT_EQ(FamilyVariant(Family::kSparseConv, Variant::kAvx512vnni), Variant::kAvx512vnni);
  EXPECT_EQ(FamilyVariant(Family::kRayWalk, Variant::kAvx512vnni), Variant::kAvx2);
  EXPECT_EQ(FamilyVariant(Family::kRayWalk, Variant::kNeondot), Variant::kScalar);  // not built
#elif defined(__aarch64__)
  EXPECT_EQ(FamilyVariant(Family::kSparseConv, Variant::kNeondot), Variant::kNeondot);
  EXPECT_EQ(FamilyVariant(Family::kRayWalk, Variant::kNeondot), Variant::kNeon);
  EXPECT_EQ(FamilyVariant(Family::kRayWalk, Variant::kAvx512vnni), Variant::kScalar);  // not built
#endif
}

// The process-wide choice equals the pure choice for this CPU and environment, and under the ARM
// CI job (VOXTRAV_EXPECT_KERNELS set) it is the variant the emulated CPU must take.
TEST(DispatchTest, ActiveChoiceMatchesEnvironment) {
  const DispatchChoice expected = ChooseVariant(DetectCpuFeatures(), std::getenv("VOXTRAV_KERNELS"));
  EXPECT_EQ(ActiveVariant(), expected.variant);
  EXPECT_EQ(ActiveDispatch().forced, expected.forced);
  EXPECT_TRUE(VariantRunnable(ActiveVariant(), DetectCpuFeatures()));
  const CpuFeatures f = DetectCpuFeatures();
  std::printf("cpu: avx2=%d fma=%d avx512vnni=%d neon=%d dotprod=%d -> %s\n", f.avx2, f.fma, f.avx512_vnni, f.neon,
              f.neon_dotprod, VariantName(ActiveVariant()));
  if (const char* expect = std::getenv("VOXTRAV_EXPECT_KERNELS")) {
    EXPECT_STREQ(VariantName(ActiveVariant()), expect);
  }
}

}  // namespace
}  // namespace voxtrav::kernels

// The kernel registry with one more line: tests/kernels/CMakeLists.txt registers a throwaway
// ray-walk variant (ray_walk/walk_throwaway.cpp) in a copy of the kernels built for this test only,
// exactly as a new ISA variant would be added to kernels/CMakeLists.txt. The variant must be named,
// compiled and runnable (it needs no CPU feature), preferred by automatic dispatch (it is the last
// line), accepted when forced, run by the ray-walk table and equal to the scalar reference in the
// comparison ray_walk_test.cpp runs on every variant; the sparse convolution, which has no
// throwaway line, must fall back to its scalar code. VOXTRAV_EXPECT_KERNELS (what the production
// registry must choose under the CI emulators) does not apply to this binary.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "kernel_testing.hpp"
#include "ray_walk/ray_walk_testing.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/sparse_conv.hpp"

namespace voxtrav::kernels {
namespace {

TEST(RegistryTest, ThrowawayIsNamedCompiledAndRunnable) {
  Variant t = Variant::kScalar;
  ASSERT_TRUE(ParseVariant("throwaway", &t));
  EXPECT_EQ(t, Variant::kThrowaway);
  EXPECT_STREQ(VariantName(Variant::kThrowaway), "throwaway");
  EXPECT_EQ(static_cast<int>(Variant::kThrowaway), kVariantCount - 1);
  EXPECT_TRUE(VariantCompiled(Variant::kThrowaway));
  EXPECT_TRUE(VariantRunnable(Variant::kThrowaway, CpuFeatures{}));
}

TEST(RegistryTest, ThrowawayIsPreferredAndCanBeForced) {
  const CpuFeatures cpu = DetectCpuFeatures();
  EXPECT_EQ(ChooseVariant(cpu, nullptr).variant, Variant::kThrowaway);
  EXPECT_EQ(ChooseVariant(CpuFeatures{}, nullptr).variant, Variant::kThrowaway);
  const DispatchChoice forced = ChooseVariant(cpu, "throwaway");
  EXPECT_TRUE(forced.forced);
  EXPECT_EQ(forced.variant, Variant::kThrowaway);
  const DispatchChoice scalar = ChooseVariant(cpu, "scalar");
  EXPECT_TRUE(scalar.forced);
  EXPECT_EQ(scalar.variant, Variant::kScalar);
  EXPECT_EQ(ActiveVariant(), ChooseVariant(cpu, std::getenv("VOXTRAV_KERNELS")).variant);
}

// The throwaway line changes no other variant's table, and a family without a throwaway line runs
// its best code that needs no CPU feature: scalar.
TEST(RegistryTest, TablesRunTheThrowawayCodeOrFallBack) {
  EXPECT_EQ(FamilyVariant(Family::kRayWalk, Variant::kThrowaway), Variant::kThrowaway);
  EXPECT_EQ(FamilyVariant(Family::kSparseConv, Variant::kThrowaway), Variant::kScalar);
  for (int i = 0; i + 1 < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    EXPECT_NE(FamilyVariant(Family::kRayWalk, v), Variant::kThrowaway) << VariantName(v);
    EXPECT_NE(FamilyVariant(Family::kSparseConv, v), Variant::kThrowaway) << VariantName(v);
  }
  RayWalkKernel k;
  ASSERT_TRUE(ResolveRayWalk(Variant::kThrowaway, &k).ok());
  EXPECT_EQ(k.variant, Variant::kThrowaway);
}

TEST(RegistryTest, ThrowawayWalkEqualsScalar) {
  std::mt19937_64 rng(17);
  testing::ExpectWalkEqualsScalar(Variant::kThrowaway, rng);
  testing::ExpectPrepEqualsScalar(Variant::kThrowaway, rng);
}

TEST(RegistryTest, ConvolutionUnderThrowawayRunsScalar) {
  std::mt19937 rng(19);
  RulebookBuilder b(testing::kWindow);
  const CoordSet in = testing::RandomSet(testing::SetShape::kSurface, testing::kWindow, 0, 500, rng);
  Rulebook rb = testing::RoomRb();
  ASSERT_TRUE(b.Submanifold(in, 3, &rb).ok());
  QuantizedConv q;
  q.kvol = rb.kvol;
  q.cin = 5;
  q.cout = 7;
  for (int i = 0; i < q.kvol * q.cin * q.cout; ++i) q.weights.push_back(static_cast<std::int8_t>(static_cast<int>(rng() % 255) - 127));
  q.bias.assign(7, 100);
  q.requant.assign(7, QuantizeMultiplier(1.0 / 300.0));
  std::vector<std::int8_t> x(static_cast<std::size_t>(rb.n_in) * 5);
  for (auto& v : x) v = static_cast<std::int8_t>(static_cast<int>(rng() % 256) - 128);
  std::vector<std::int8_t> want(static_cast<std::size_t>(rb.n_out) * 7), got(want.size());
  SparseConvI8 ref, conv;
  ASSERT_TRUE(ref.Plan(q, rb.n_out, Variant::kScalar).ok());
  ASSERT_TRUE(conv.Plan(q, rb.n_out, Variant::kThrowaway).ok());
  ASSERT_TRUE(ref.Run(rb, x.data(), want.data()).ok());
  ASSERT_TRUE(conv.Run(rb, x.data(), got.data()).ok());
  EXPECT_EQ(conv.variant(), Variant::kThrowaway);
  EXPECT_EQ(conv.last_ran(), Variant::kScalar);
  EXPECT_EQ(got, want);
}

}  // namespace
}  // namespace voxtrav::kernels

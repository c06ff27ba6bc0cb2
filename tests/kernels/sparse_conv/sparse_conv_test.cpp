// Sparse convolution: the scalar reference against brute force, and every variant this CPU can run
// against the scalar reference: int8 bit for bit, fp32 within 1e-5 relative. Each comparison
// asserts which variant's code actually ran (reported by the variant itself). Every run through
// RunI8 / RunF32 / ConstantInput is repeated on worker pools of 2 and 3 threads, which must give
// the same bytes as the one-thread run (int8 and fp32), and report the same variant.
#include "voxtrav/kernels/sparse_conv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <set>
#include <string>

#include "alloc_counter.hpp"
#include "kernel_testing.hpp"
#include "voxtrav/kernels/worker_pool.hpp"

namespace voxtrav::kernels {
namespace {

using testing::kWindow;
using testing::RunnableVariants;
using testing::SetShape;

struct Layer {
  CoordSet in = testing::Room();
  Rulebook rb = testing::RoomRb();
  int cin = 1, cout = 1;
};

const int kChannels[] = {1, 2, 3, 4, 5, 7, 8, 9, 12, 15, 16, 17, 24, 31, 32, 33, 48, 63, 64, 65, 100, 127, 128};

// A random layer: random kind / kernel / coordinate shape, channels from kChannels, shrunk until
// pairs * cin * cout <= mac_budget so the scalar reference stays fast (also under qemu).
Layer RandomLayer(std::mt19937& rng, RulebookBuilder& b, long mac_budget) {
  Layer l;
  const auto shapes = testing::AllShapes();
  const SetShape shape = shapes[rng() % shapes.size()];
  const int voxels = static_cast<int>(rng() % 4 == 0 ? rng() % 20001 : rng() % 3000);
  const int kind = static_cast<int>(rng() % 5);
  Status s;
  CoordSet out = testing::Room();
  if (kind == 0) {
    l.in = testing::RandomSet(shape, kWindow, 0, voxels, rng);
    s = b.Strided(l.in, 2 + static_cast<int>(rng() % 3), &out, &l.rb);
  } else if (kind == 1) {
    l.in = testing::RandomSet(shape, kWindow, 1 + static_cast<int>(rng() % 2), voxels / 8, rng);
    s = b.Transposed(l.in, rng() % 2 ? 2 : 4, &out, &l.rb);
  } else {
    l.in = testing::RandomSet(shape, kWindow, 0, voxels, rng);
    s = b.Submanifold(l.in, kind == 2 ? 1 : 3, &l.rb);
  }
  EXPECT_TRUE(s.ok()) << s.message();
  l.cin = kChannels[rng() % (sizeof(kChannels) / sizeof(kChannels[0]))];
  l.cout = kChannels[rng() % (sizeof(kChannels) / sizeof(kChannels[0]))];
  while (static_cast<long>(l.rb.pairs()) * l.cin * l.cout > mac_budget && (l.cin > 1 || l.cout > 1)) {
    if (l.cin >= l.cout) {
      l.cin = (l.cin + 1) / 2 - (l.cin % 4 == 0 ? 1 : 0);
    } else {
      l.cout = (l.cout + 1) / 2;
    }
    if (l.cin < 1) l.cin = 1;
  }
  return l;
}

// Pools of 2 and 3 threads shared by the whole test (3 > this machine's cores is on purpose: a
// descheduled worker must cost nothing but time). Plans ask for kPlanThreads participants.
constexpr int kPoolSizes[] = {2, 3};
constexpr int kPlanThreads = 3;
WorkerPool& TestPool(int threads) {
  static WorkerPool pools[2];
  WorkerPool& p = pools[threads == 2 ? 0 : 1];
  if (p.size() != threads) {
    const Status s = p.Start(threads, "vt-test-w");
    EXPECT_TRUE(s.ok()) << s.message();
  }
  return p;
}

std::vector<std::int8_t> RandomI8(std::size_t n, int lo, int hi, std::mt19937& rng) {
  std::vector<std::int8_t> v(n);
  std::uniform_int_distribution<int> d(lo, hi);
  for (auto& x : v) x = static_cast<std::int8_t>(d(rng));
  return v;
}

// Random int8 layer parameters: weights in [-127, 127]; per-channel multipliers scaled so that
// most outputs are neither 0 nor saturated, with a few channels saturating or vanishing.
QuantizedConv RandomQuantized(const Layer& l, std::mt19937& rng) {
  QuantizedConv q;
  q.kvol = l.rb.kvol;
  q.cin = l.cin;
  q.cout = l.cout;
  q.weights = RandomI8(static_cast<std::size_t>(q.kvol) * q.cin * q.cout, -127, 127, rng);
  q.bias.resize(static_cast<std::size_t>(q.cout));
  q.requant.resize(static_cast<std::size_t>(q.cout));
  const double pairs_per_out = l.rb.n_out > 0 ? static_cast<double>(l.rb.pairs()) / l.rb.n_out : 1.0;
  const double typical = std::sqrt(pairs_per_out * l.cin) * 73.0 * 73.0 + 1.0;
  for (int c = 0; c < q.cout; ++c) {
    q.bias[static_cast<std::size_t>(c)] = static_cast<std::int32_t>(rng() % 200001) - 100000;
    double m = 60.0 / typical * std::ldexp(1.0, static_cast<int>(rng() % 7) - 3);
    if (rng() % 10 == 0) m *= 1e4;   // saturating channel
    if (rng() % 10 == 0) m *= 1e-9;  // vanishing channel
    q.requant[static_cast<std::size_t>(c)] = QuantizeMultiplier(m);
  }
  if (rng() % 3 == 0) {
    q.has_lut = true;
    q.lut = BuildActivationLut(rng() % 2 ? Activation::kElu : Activation::kSigmoid, 0.05f, 0.03f);
  }
  return q;
}

std::vector<std::int8_t> RunI8(const QuantizedConv& q, const Layer& l, const std::vector<std::int8_t>& x,
                               Variant v) {
  SparseConvI8 conv;
  const Status ps = conv.Plan(q, l.rb.n_out, v, kPlanThreads);
  EXPECT_TRUE(ps.ok()) << ps.message();
  std::vector<std::int8_t> y(static_cast<std::size_t>(l.rb.n_out) * l.cout + 1, 77);
  const Status rs = conv.Run(l.rb, x.data(), y.data());
  EXPECT_TRUE(rs.ok()) << rs.message();
  EXPECT_EQ(conv.last_ran(), testing::ConvCodeOf(v))
      << "asked for " << VariantName(v) << ", ran " << VariantName(conv.last_ran());
  EXPECT_EQ(y.back(), 77) << "wrote past the output";
  for (int threads : kPoolSizes) {
    std::vector<std::int8_t> yt(y.size(), 77);
    const Status ts = conv.Run(l.rb, x.data(), yt.data(), &TestPool(threads));
    EXPECT_TRUE(ts.ok()) << ts.message();
    EXPECT_EQ(yt, y) << VariantName(v) << " on " << threads << " threads, " << l.rb.n_out << " rows";
    EXPECT_EQ(conv.last_ran(), testing::ConvCodeOf(v)) << VariantName(v) << " on " << threads << " threads";
  }
  y.pop_back();
  return y;
}

// Integer brute force from the coordinates (independent of the builder and of the kernels).
std::vector<std::int8_t> BruteI8(const QuantizedConv& q, const Layer& l, const std::vector<std::int8_t>& x) {
  testing::Triples t;
  CoordSet out = testing::Room();
  if (l.rb.kind == RulebookKind::kStrided) testing::BruteStrided(l.in, l.rb.kernel, &out, &t);
  if (l.rb.kind == RulebookKind::kTransposed) testing::BruteTransposed(l.in, l.rb.kernel, kWindow, &out, &t);
  if (l.rb.kind == RulebookKind::kSubmanifold) testing::BruteSubmanifold(l.in, l.rb.kernel, &t);
  std::vector<std::int64_t> acc(static_cast<std::size_t>(l.rb.n_out) * q.cout);
  for (std::int32_t o = 0; o < l.rb.n_out; ++o) {
    for (int c = 0; c < q.cout; ++c) acc[static_cast<std::size_t>(o) * q.cout + c] = q.bias[static_cast<std::size_t>(c)];
  }
  for (const auto& [k, i, o] : t) {
    for (int c = 0; c < q.cout; ++c) {
      std::int64_t s = 0;
      for (int ci = 0; ci < q.cin; ++ci) {
        s += q.weights[(static_cast<std::size_t>(k) * q.cout + c) * q.cin + ci] * x[static_cast<std::size_t>(i) * q.cin + ci];
      }
      acc[static_cast<std::size_t>(o) * q.cout + c] += s;
    }
  }
  std::vector<std::int8_t> y(acc.size());
  for (std::size_t j = 0; j < acc.size(); ++j) {
    const std::int8_t v = Requantize(static_cast<std::int32_t>(acc[j]), q.requant[j % static_cast<std::size_t>(q.cout)]);
    y[j] = q.has_lut ? q.lut[static_cast<std::size_t>(v + 128)] : v;
  }
  return y;
}

TEST(SparseConvI8Test, ScalarMatchesBruteForce) {
  std::mt19937 rng(11);
  RulebookBuilder b(kWindow);
  for (int t = 0; t < 12; ++t) {
    const Layer l = RandomLayer(rng, b, 300000);
    const QuantizedConv q = RandomQuantized(l, rng);
    const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
    ASSERT_EQ(RunI8(q, l, x, Variant::kScalar), BruteI8(q, l, x)) << "case " << t;
  }
}

TEST(SparseConvI8Test, EveryVariantBitExactOnRandomShapes) {
  const auto variants = RunnableVariants();
  ASSERT_FALSE(variants.empty());
  std::mt19937 rng(12);
  RulebookBuilder b(kWindow);
  int compared = 0;
  std::size_t outputs = 0, informative = 0;  // outputs that are neither 0 nor saturated
  for (int t = 0; t < 40; ++t) {
    const Layer l = RandomLayer(rng, b, 1500000);
    const QuantizedConv q = RandomQuantized(l, rng);
    const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
    const auto ref = RunI8(q, l, x, Variant::kScalar);
    outputs += ref.size();
    for (std::int8_t r : ref) informative += (r != 0 && r != 127 && r != -128) ? 1 : 0;
    for (Variant v : variants) {
      if (v == Variant::kScalar) continue;
      const auto y = RunI8(q, l, x, v);
      ASSERT_EQ(y, ref) << VariantName(v) << " case " << t << " kind " << static_cast<int>(l.rb.kind) << " k "
                        << l.rb.kernel << " cin " << l.cin << " cout " << l.cout << " voxels " << l.rb.n_in;
      ++compared;
    }
  }
  std::printf("compared %d int8 runs across %zu variants, %zu outputs, %zu informative\n", compared,
              variants.size(), outputs, informative);
  EXPECT_GT(informative, outputs / 2) << "the random layers mostly produce 0 or saturated outputs";
}

// Voxel counts at the ends of the range: 0, 1 and 20k.
TEST(SparseConvI8Test, EveryVariantBitExactAtVoxelCountExtremes) {
  std::mt19937 rng(13);
  RulebookBuilder b(kWindow);
  for (int n : {0, 1, 20000}) {
    Layer l;
    l.in = testing::RandomSet(n == 1 ? SetShape::kOne : (n == 0 ? SetShape::kEmpty : SetShape::kUniform), kWindow, 0,
                              n == 20000 ? 23000 : n, rng);
    ASSERT_TRUE(b.Submanifold(l.in, n == 20000 ? 1 : 3, &l.rb).ok());
    if (n == 20000) {
      ASSERT_GE(l.rb.n_in, 19000);
    }
    l.cin = 9;
    l.cout = 17;
    const QuantizedConv q = RandomQuantized(l, rng);
    const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
    const auto ref = RunI8(q, l, x, Variant::kScalar);
    for (Variant v : RunnableVariants()) ASSERT_EQ(RunI8(q, l, x, v), ref) << VariantName(v) << " n " << n;
  }
}

// Largest accumulators the scheme allows (-128 activations against -127 / 127 weights over a full
// 3x3x3 neighbourhood of 128 channels), the largest multiplier and extreme biases.
TEST(SparseConvI8Test, SaturationEdgeCases) {
  std::mt19937 rng(14);
  RulebookBuilder b(kWindow);
  Layer l;
  for (int x = 0; x < 3; ++x)
    for (int y = 0; y < 3; ++y)
      for (int z = 0; z < 3; ++z) ASSERT_TRUE(l.in.coords.PushBack(Coord{10 + x, 10 + y, 10 + z}));
  ASSERT_TRUE(b.Submanifold(l.in, 3, &l.rb).ok());
  l.cin = 128;
  l.cout = 12;
  QuantizedConv q;
  q.kvol = 27;
  q.cin = 128;
  q.cout = 12;
  q.weights.resize(static_cast<std::size_t>(27) * 128 * 12);
  for (int k = 0; k < 27; ++k)
    for (int c = 0; c < 12; ++c)
      for (int i = 0; i < 128; ++i) q.weights[(static_cast<std::size_t>(k) * 12 + c) * 128 + i] = static_cast<std::int8_t>(c % 2 ? -127 : 127);
  const std::int32_t worst = 27 * 128 * 128 * 127;
  const std::int32_t bmax = std::numeric_limits<std::int32_t>::max() - worst;
  q.bias = {0, 0, bmax, -bmax, 0, 0, 1, -1, 0, 0, 0, 0};
  q.requant = {QuantMultiplier{2147483647, 30}, QuantMultiplier{2147483647, 30}, QuantizeMultiplier(1.0 / 3e6),
               QuantizeMultiplier(1.0 / 3e6),   QuantMultiplier{1 << 30, -31},    QuantMultiplier{1 << 30, -31},
               QuantizeMultiplier(1e-6),        QuantizeMultiplier(1e-6),         QuantMultiplier{},
               QuantizeMultiplier(1.0),         QuantizeMultiplier(0.999),        QuantizeMultiplier(1.0 / 456789.0)};
  for (auto xs : {-128, 127}) {
    const std::vector<std::int8_t> x(static_cast<std::size_t>(27) * 128, static_cast<std::int8_t>(xs));
    const auto ref = RunI8(q, l, x, Variant::kScalar);
    EXPECT_EQ(ref, BruteI8(q, l, x));
    // The centre voxel sees all 27 neighbours: channel 0 saturates high for x = -128? -128 * 127 < 0.
    const std::size_t centre = 13 * 12;
    EXPECT_EQ(ref[centre + 0], xs < 0 ? -128 : 127);
    EXPECT_EQ(ref[centre + 1], xs < 0 ? 127 : -128);
    for (Variant v : RunnableVariants()) EXPECT_EQ(RunI8(q, l, x, v), ref) << VariantName(v);
  }
}

// Exact ties of the single rounding: a 1x1 layer with weight 1 and M = 0.5 (or 0.25) halves
// (quarters) odd accumulators; ties must go towards +infinity in every variant.
TEST(SparseConvI8Test, RoundingTiesInEveryVariant) {
  RulebookBuilder b(kWindow);
  Layer l;
  for (int i = 0; i < 256; ++i) ASSERT_TRUE(l.in.coords.PushBack(Coord{i / 40, i % 40, 0}));
  ASSERT_TRUE(b.Submanifold(l.in, 1, &l.rb).ok());
  l.cin = 1;
  l.cout = 3;
  QuantizedConv q;
  q.kvol = 1;
  q.cin = 1;
  q.cout = 3;
  q.weights = {1, 1, -1};
  q.bias = {0, 1, 0};
  q.requant = {QuantizeMultiplier(0.5), QuantizeMultiplier(0.25), QuantizeMultiplier(0.5)};
  std::vector<std::int8_t> x(256);
  for (int i = 0; i < 256; ++i) x[static_cast<std::size_t>(i)] = static_cast<std::int8_t>(i - 128);
  for (Variant v : RunnableVariants()) {
    const auto y = RunI8(q, l, x, v);
    for (int i = 0; i < 256; ++i) {
      const int a = i - 128;
      EXPECT_EQ(y[static_cast<std::size_t>(i) * 3 + 0], static_cast<int>(std::floor(a / 2.0 + 0.5))) << VariantName(v) << " " << a;
      EXPECT_EQ(y[static_cast<std::size_t>(i) * 3 + 1], static_cast<int>(std::floor((a + 1) / 4.0 + 0.5))) << VariantName(v);
      EXPECT_EQ(y[static_cast<std::size_t>(i) * 3 + 2], static_cast<int>(std::floor(-a / 2.0 + 0.5))) << VariantName(v);
    }
  }
}

// The same for small multipliers 2^-3 .. 2^-10 (the AVX2 32-bit requantization path) with +-1
// weights: ties at every multiple of 2^(e-1).
TEST(SparseConvI8Test, RoundingTiesSmallMultipliersInEveryVariant) {
  RulebookBuilder b(kWindow);
  Layer l;
  for (int i = 0; i < 256; ++i) ASSERT_TRUE(l.in.coords.PushBack(Coord{i / 40, i % 40, 0}));
  ASSERT_TRUE(b.Submanifold(l.in, 1, &l.rb).ok());
  l.cin = 2;
  l.cout = 8;
  QuantizedConv q;
  q.kvol = 1;
  q.cin = 2;
  q.cout = 8;
  q.bias.assign(8, 0);
  for (int c = 0; c < 8; ++c) {
    q.weights.push_back(static_cast<std::int8_t>(c % 2 ? -1 : 1));
    q.weights.push_back(static_cast<std::int8_t>(c % 2 ? -127 : 127));
    q.requant.push_back(QuantizeMultiplier(std::ldexp(1.0, -3 - c)));
    ASSERT_LE(q.requant.back().shift, -2);
  }
  std::vector<std::int8_t> x(512);
  for (int i = 0; i < 256; ++i) {
    x[static_cast<std::size_t>(2 * i)] = static_cast<std::int8_t>(i - 128);
    x[static_cast<std::size_t>(2 * i + 1)] = static_cast<std::int8_t>((i * 37) % 256 - 128);
  }
  for (Variant v : RunnableVariants()) {
    const auto y = RunI8(q, l, x, v);
    for (int i = 0; i < 256; ++i) {
      for (int c = 0; c < 8; ++c) {
        const int sign = c % 2 ? -1 : 1;
        const double acc = sign * (x[static_cast<std::size_t>(2 * i)] + 127.0 * x[static_cast<std::size_t>(2 * i + 1)]);
        const double ref = std::max(-128.0, std::min(127.0, std::floor(acc * std::ldexp(1.0, -3 - c) + 0.5)));
        ASSERT_EQ(y[static_cast<std::size_t>(i) * 8 + static_cast<std::size_t>(c)], static_cast<int>(ref))
            << VariantName(v) << " i " << i << " c " << c;
      }
    }
  }
}

TEST(SparseConvI8Test, RunDoesNotAllocate) {
  std::mt19937 rng(15);
  RulebookBuilder b(kWindow);
  Layer l;
  l.in = testing::RandomSet(SetShape::kSurface, kWindow, 0, 3000, rng);
  CoordSet out = testing::Room();
  ASSERT_TRUE(b.Strided(l.in, 4, &out, &l.rb).ok());
  l.cin = 8;
  l.cout = 16;
  QuantizedConv q = RandomQuantized(l, rng);
  q.has_lut = true;
  const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
  std::vector<std::int8_t> y(static_cast<std::size_t>(l.rb.n_out) * l.cout);
  for (Variant v : RunnableVariants()) {
    SparseConvI8 conv;
    ASSERT_TRUE(conv.Plan(q, l.rb.n_out, v).ok());
    test::AllocScope scope;
    ASSERT_TRUE(conv.Run(l.rb, x.data(), y.data()).ok());
    EXPECT_EQ(scope.allocations(), 0u) << VariantName(v);
    EXPECT_EQ(conv.last_ran(), testing::ConvCodeOf(v));
  }
}

// RunConstantInput on a strided map's offset masks equals Run on its rulebook with every input row
// the same value, against every variant's Run (which asserts the variant that ran), bit for bit;
// it does not allocate; it rejects a layer of more than one input channel and too many rows.
TEST(SparseConvI8Test, ConstantInputEqualsRunInEveryVariant) {
  std::mt19937 rng(23);
  RulebookBuilder b(kWindow);
  const std::int8_t values[] = {-128, -1, 0, 1, 57, 127};
  for (int t = 0; t < 24; ++t) {
    Layer l;
    const auto shapes = testing::AllShapes();
    l.in = testing::RandomSet(shapes[rng() % shapes.size()], kWindow, 0, 1 + static_cast<int>(rng() % 15000), rng);
    const int kernel = 2 + static_cast<int>(rng() % 3);
    CoordSet out = testing::Room(), mout = testing::Room();
    ASSERT_TRUE(b.Strided(l.in, kernel, &out, &l.rb).ok());
    auto masks = FixedBuffer<std::uint64_t>::Owning(std::size_t{1} << 18);
    ASSERT_TRUE(b.StridedOffsetMasks(l.in, kernel, &mout, &masks).ok());
    ASSERT_EQ(masks.size(), static_cast<std::size_t>(l.rb.n_out));
    l.cin = 1;
    l.cout = kChannels[rng() % (sizeof(kChannels) / sizeof(kChannels[0]))];
    const QuantizedConv q = RandomQuantized(l, rng);
    const std::int8_t value = values[t % 6];
    const std::vector<std::int8_t> x(static_cast<std::size_t>(l.rb.n_in), value);
    for (Variant v : RunnableVariants()) {
      const auto ref = RunI8(q, l, x, v);
      SparseConvI8 conv;
      ASSERT_TRUE(conv.Plan(q, l.rb.n_out, v).ok());
      std::vector<std::int8_t> y(ref.size() + 1, 77);
      {
        test::AllocScope scope;
        ASSERT_TRUE(conv.RunConstantInput(masks.data(), l.rb.n_out, value, y.data()).ok());
        EXPECT_EQ(scope.allocations(), 0u);
      }
      EXPECT_EQ(y.back(), 77) << "wrote past the output";
      y.pop_back();
      ASSERT_EQ(y, ref) << VariantName(v) << " case " << t << " k " << kernel << " cout " << l.cout << " x "
                        << static_cast<int>(value) << " lut " << q.has_lut;
      for (int threads : kPoolSizes) {
        std::vector<std::int8_t> yt(ref.size(), 77);
        WorkerPool& pool = TestPool(threads);
        test::AllocScope scope;
        ASSERT_TRUE(conv.RunConstantInput(masks.data(), l.rb.n_out, value, yt.data(), &pool).ok());
        EXPECT_EQ(scope.allocations(), 0u);
        ASSERT_EQ(yt, ref) << VariantName(v) << " on " << threads << " threads, case " << t;
      }
      EXPECT_EQ(conv.RunConstantInput(masks.data(), l.rb.n_out + 1, value, y.data()).code(),
                StatusCode::kBudgetExceeded);
    }
  }
  Layer l;
  l.in = testing::RandomSet(SetShape::kSurface, kWindow, 0, 100, rng);
  CoordSet out = testing::Room();
  ASSERT_TRUE(b.Strided(l.in, 4, &out, &l.rb).ok());
  l.cin = 2;
  l.cout = 8;
  SparseConvI8 conv;
  ASSERT_TRUE(conv.Plan(RandomQuantized(l, rng), l.rb.n_out).ok());
  std::vector<std::uint64_t> masks(static_cast<std::size_t>(l.rb.n_out), 1);
  std::vector<std::int8_t> y(static_cast<std::size_t>(l.rb.n_out) * 8);
  EXPECT_EQ(conv.RunConstantInput(masks.data(), l.rb.n_out, 1, y.data()).code(), StatusCode::kInvalidArgument);
  SparseConvI8 unplanned;
  EXPECT_EQ(unplanned.RunConstantInput(masks.data(), 0, 1, y.data()).code(), StatusCode::kInvalidArgument);
}

// 1x1 layers (the prune heads and the output head, which variants may stream without the pair
// lists) in every variant against the scalar reference, at row counts around the 16-row blocks;
// and kvol-1 rulebooks that are not the identity (shifted input rows, a subset of the outputs).
TEST(SparseConvI8Test, PointwiseLayersBitExactInEveryVariant) {
  std::mt19937 rng(29);
  RulebookBuilder b(kWindow);
  const int rows[] = {0, 1, 15, 16, 17, 33, 21600};
  int t = 0;
  for (int n : rows) {
    for (int cin : {4, 8, 5, 12, 64, 31, 260}) {  // 260: past the row-by-row paths' cin limits
      for (int cout : {1, 2}) {
        Layer l;
        l.in = testing::RandomSet(SetShape::kUniform, kWindow, 0, n, rng);
        ASSERT_TRUE(b.Submanifold(l.in, 1, &l.rb).ok());
        if (t % 3 == 1 && l.rb.n_out > 0) {  // input row p + 1 feeds output row p
          for (std::int32_t p = 0; p < l.rb.pairs(); ++p) l.rb.in[static_cast<std::size_t>(p)] = p + 1;
          --l.rb.n_out;
          ASSERT_TRUE(l.rb.in.Resize(static_cast<std::size_t>(l.rb.n_out)) &&
                      l.rb.out.Resize(static_cast<std::size_t>(l.rb.n_out)));
          l.rb.offset_begin[1] = l.rb.n_out;
        } else if (t % 3 == 2 && l.rb.n_out > 1) {  // every second output row has no input
          std::int32_t k = 0;
          for (std::int32_t p = 0; p < l.rb.n_out; p += 2, ++k) {
            l.rb.in[static_cast<std::size_t>(k)] = l.rb.out[static_cast<std::size_t>(k)] = p;
          }
          ASSERT_TRUE(l.rb.in.Resize(static_cast<std::size_t>(k)) && l.rb.out.Resize(static_cast<std::size_t>(k)));
          l.rb.offset_begin[1] = k;
        }
        l.cin = cin;
        l.cout = cout;
        QuantizedConv q = RandomQuantized(l, rng);
        q.has_lut = t % 2 == 0;
        q.lut = BuildActivationLut(Activation::kSigmoid, 0.05f, 1.0f / 127.0f);
        const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
        const auto ref = RunI8(q, l, x, Variant::kScalar);
        for (Variant v : RunnableVariants()) {
          ASSERT_EQ(RunI8(q, l, x, v), ref) << VariantName(v) << " rows " << n << " cin " << cin << " cout " << cout
                                            << " case " << t;
        }
        ++t;
      }
    }
  }
}

// Narrow layers (every cin <= 16 against cout <= 8, the shapes variants may read straight from the
// input row into a register, and just past them) in every variant against the scalar reference:
// 3x3x3 submanifold and strided rulebooks, with and without an activation table.
TEST(SparseConvI8Test, NarrowLayersBitExactInEveryVariant) {
  std::mt19937 rng(41);
  RulebookBuilder b(kWindow);
  int t = 0;
  for (int cin = 1; cin <= 17; ++cin) {
    for (int cout : {1, 3, 8, 9}) {
      Layer l;
      l.in = testing::RandomSet(SetShape::kUniform, kWindow, 0, 1500, rng);
      CoordSet out = testing::Room();
      ASSERT_TRUE((t % 4 == 3 ? b.Strided(l.in, 2, &out, &l.rb) : b.Submanifold(l.in, 3, &l.rb)).ok());
      l.cin = cin;
      l.cout = cout;
      QuantizedConv q = RandomQuantized(l, rng);
      q.has_lut = t % 2 == 0;
      q.lut = BuildActivationLut(Activation::kElu, 0.05f, 0.04f);
      const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
      const auto ref = RunI8(q, l, x, Variant::kScalar);
      for (Variant v : RunnableVariants()) {
        ASSERT_EQ(RunI8(q, l, x, v), ref) << VariantName(v) << " cin " << cin << " cout " << cout << " case " << t;
      }
      ++t;
    }
  }
}

// An arbitrary (non-monotone) activation table, every entry of it reached: each variant's table
// lookup equals the scalar one, on narrow, wide and 1x1 one-channel layers.
TEST(SparseConvI8Test, EveryTableEntryInEveryVariant) {
  std::mt19937 rng(37);
  RulebookBuilder b(kWindow);
  for (int cout : {8, 24, 1}) {
    Layer l;
    l.in = testing::RandomSet(SetShape::kUniform, kWindow, 0, 20000, rng);
    ASSERT_TRUE(b.Submanifold(l.in, 1, &l.rb).ok());
    l.cin = 4;
    l.cout = cout;
    QuantizedConv q = RandomQuantized(l, rng);
    for (auto& m : q.requant) m = QuantizeMultiplier(1.0 / 128.0);  // |acc| up to 65k spans int8
    for (auto& bias : q.bias) bias = 0;
    const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
    const auto raw = RunI8(q, l, x, Variant::kScalar);
    std::set<int> reached(raw.begin(), raw.end());
    ASSERT_EQ(reached.size(), 256u) << "cout " << cout;
    q.has_lut = true;
    for (auto& e : q.lut) e = static_cast<std::int8_t>(static_cast<int>(rng() % 256) - 128);
    const auto ref = RunI8(q, l, x, Variant::kScalar);
    for (Variant v : RunnableVariants()) ASSERT_EQ(RunI8(q, l, x, v), ref) << VariantName(v) << " cout " << cout;
  }
}

TEST(SparseConvI8Test, PlanAndRunRejectBadInput) {
  RulebookBuilder b(kWindow);
  Layer l;
  l.in = testing::SetOf(l.in.level, {{1, 1, 1}, {1, 1, 2}});
  ASSERT_TRUE(b.Submanifold(l.in, 3, &l.rb).ok());
  QuantizedConv q;
  q.kvol = 27;
  q.cin = 2;
  q.cout = 2;
  q.weights.assign(27 * 2 * 2, 1);
  q.bias = {0, 0};
  q.requant = {QuantizeMultiplier(0.5), QuantizeMultiplier(0.5)};
  SparseConvI8 conv;
  std::int8_t x[4] = {}, y[4] = {};
  EXPECT_EQ(conv.Run(l.rb, x, y).code(), StatusCode::kInvalidArgument);  // before Plan
  q.weights[5] = -128;
  EXPECT_EQ(conv.Plan(q, 2, Variant::kScalar).code(), StatusCode::kInvalidArgument);
  q.weights[5] = 1;
  q.requant[1].shift = 31;
  EXPECT_EQ(conv.Plan(q, 2, Variant::kScalar).code(), StatusCode::kInvalidArgument);
  q.requant[1].shift = 0;
  q.bias[0] = std::numeric_limits<std::int32_t>::max();
  EXPECT_EQ(conv.Plan(q, 2, Variant::kScalar).code(), StatusCode::kInvalidArgument);
  q.bias[0] = 0;
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    if (!VariantRunnable(v, DetectCpuFeatures())) {
      EXPECT_EQ(conv.Plan(q, 2, v).code(), StatusCode::kUnsupported);
    }
  }
  ASSERT_TRUE(conv.Plan(q, 1, Variant::kScalar).ok());
  EXPECT_EQ(conv.Run(l.rb, x, y).code(), StatusCode::kBudgetExceeded);  // 2 outputs, sized for 1
  ASSERT_TRUE(conv.Plan(q, 2, Variant::kScalar).ok());
  Rulebook k1 = testing::RoomRb();
  ASSERT_TRUE(b.Submanifold(l.in, 1, &k1).ok());
  EXPECT_EQ(conv.Run(k1, x, y).code(), StatusCode::kInvalidArgument);  // kvol 1 vs 27
  EXPECT_TRUE(conv.Run(l.rb, x, y).ok());
}

// Cross-platform identity: a fixed network of three layers on data from a portable generator
// (splitmix64; the standard fixes mt19937 but not the distributions) must give the same int8
// bytes on every machine and variant. The digest below was computed once; x86-64 (scalar, avx2,
// avx512vnni) and aarch64 under qemu (scalar, neon, neondot) all reproduce it.
std::uint64_t SplitMix(std::uint64_t* s) {
  std::uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

TEST(SparseConvI8Test, GoldenDigestOnEveryVariant) {
  std::uint64_t seed = 2022;
  std::set<Coord> cs;
  for (int i = 0; i < 3000; ++i) {
    const std::uint64_t r = SplitMix(&seed);
    cs.insert(Coord{static_cast<int>(r % 80), static_cast<int>((r >> 16) % 80), static_cast<int>((r >> 32) % 40)});
  }
  CoordSet l0 = testing::Finish(cs, 0), l1 = testing::Room(), back = testing::Room();
  RulebookBuilder b(kWindow);
  Rulebook strided = testing::RoomRb(), sub = testing::RoomRb(), up = testing::RoomRb();
  ASSERT_TRUE(b.Strided(l0, 4, &l1, &strided).ok());
  ASSERT_TRUE(b.Submanifold(l1, 3, &sub).ok());
  ASSERT_TRUE(b.Transposed(l1, 2, &back, &up).ok());
  auto layer = [&](const Rulebook& rb, int cin, int cout) {
    QuantizedConv q;
    q.kvol = rb.kvol;
    q.cin = cin;
    q.cout = cout;
    for (int i = 0; i < rb.kvol * cin * cout; ++i) q.weights.push_back(static_cast<std::int8_t>(static_cast<int>(SplitMix(&seed) % 255) - 127));
    for (int c = 0; c < cout; ++c) {
      const std::uint64_t r = SplitMix(&seed);
      q.bias.push_back(static_cast<std::int32_t>(r % 100001) - 50000);
      q.requant.push_back(QuantizeMultiplier(std::ldexp(1.0 + static_cast<double>((r >> 20) % 1000) / 1000.0, -(9 + static_cast<int>((r >> 40) % 6)))));
    }
    return q;
  };
  const QuantizedConv q1 = layer(strided, 13, 24), q2 = layer(sub, 24, 9), q3 = layer(up, 9, 5);
  std::vector<std::int8_t> x(static_cast<std::size_t>(l0.size()) * 13);
  for (auto& v : x) v = static_cast<std::int8_t>(static_cast<int>(SplitMix(&seed) % 256) - 128);
  for (Variant v : RunnableVariants()) {
    Layer a, c, d;
    a.rb = testing::Clone(strided);
    a.cin = 13;
    a.cout = 24;
    c.rb = testing::Clone(sub);
    c.cin = 24;
    c.cout = 9;
    d.rb = testing::Clone(up);
    d.cin = 9;
    d.cout = 5;
    const auto y1 = RunI8(q1, a, x, v);
    const auto y2 = RunI8(q2, c, y1, v);
    const auto y3 = RunI8(q3, d, y2, v);
    std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a over all three outputs
    for (const auto* y : {&y1, &y2, &y3}) {
      std::size_t informative = 0;
      for (std::int8_t byte : *y) {
        h = (h ^ static_cast<std::uint8_t>(byte)) * 0x100000001b3ull;
        informative += (byte != 0 && byte != 127 && byte != -128) ? 1 : 0;
      }
      EXPECT_GT(informative, y->size() / 2) << "layer outputs mostly 0 or saturated";
    }
    std::printf("int8 digest %s: %016llx (%zu + %zu + %zu outputs)\n", VariantName(v), static_cast<unsigned long long>(h),
                y1.size(), y2.size(), y3.size());
    EXPECT_EQ(h, 0xba56e3ad0dab34daull) << VariantName(v);
  }
}

// ---- fp32 ----

struct F32Layer {
  std::vector<float> w, bias, x;
};

F32Layer RandomF32(const Layer& l, std::mt19937& rng) {
  std::uniform_real_distribution<float> d(-1.0f, 1.0f);
  F32Layer f;
  f.w.resize(static_cast<std::size_t>(l.rb.kvol) * l.cin * l.cout);
  f.bias.resize(static_cast<std::size_t>(l.cout));
  f.x.resize(static_cast<std::size_t>(l.rb.n_in) * l.cin);
  for (auto& v : f.w) v = d(rng);
  for (auto& v : f.bias) v = d(rng);
  for (auto& v : f.x) v = d(rng) * 3.0f;
  return f;
}

// Per output: the exact sum (double) and the sum of |terms| (the scale for relative error).
void ExactF32(const Layer& l, const F32Layer& f, std::vector<double>* sum, std::vector<double>* mag) {
  sum->assign(static_cast<std::size_t>(l.rb.n_out) * l.cout, 0.0);
  mag->assign(sum->size(), 0.0);
  for (std::int32_t o = 0; o < l.rb.n_out; ++o) {
    for (int c = 0; c < l.cout; ++c) {
      (*sum)[static_cast<std::size_t>(o) * l.cout + c] = f.bias[static_cast<std::size_t>(c)];
      (*mag)[static_cast<std::size_t>(o) * l.cout + c] = std::fabs(f.bias[static_cast<std::size_t>(c)]);
    }
  }
  for (int k = 0; k < l.rb.kvol; ++k) {
    for (auto p = l.rb.offset_begin[static_cast<std::size_t>(k)]; p < l.rb.offset_begin[static_cast<std::size_t>(k) + 1]; ++p) {
      const auto i = static_cast<std::size_t>(l.rb.in[static_cast<std::size_t>(p)]);
      const auto o = static_cast<std::size_t>(l.rb.out[static_cast<std::size_t>(p)]);
      for (int c = 0; c < l.cout; ++c) {
        for (int ci = 0; ci < l.cin; ++ci) {
          const double t = static_cast<double>(f.w[(static_cast<std::size_t>(k) * l.cout + c) * l.cin + ci]) * f.x[i * l.cin + ci];
          (*sum)[o * l.cout + c] += t;
          (*mag)[o * l.cout + c] += std::fabs(t);
        }
      }
    }
  }
}

std::vector<float> RunF32(const Layer& l, const F32Layer& f, Variant v, Activation act = Activation::kNone) {
  SparseConvF32 conv;
  const Status ps = conv.Plan(f.w.data(), f.bias.data(), l.rb.kvol, l.cin, l.cout, act, l.rb.n_out, v, kPlanThreads);
  EXPECT_TRUE(ps.ok()) << ps.message();
  std::vector<float> y(static_cast<std::size_t>(l.rb.n_out) * l.cout);
  EXPECT_TRUE(conv.Run(l.rb, f.x.data(), y.data()).ok());
  EXPECT_EQ(conv.last_ran(), testing::F32CodeOf(v)) << VariantName(v);
  for (int threads : kPoolSizes) {  // the same bits, not just close: each row's sum order is fixed
    std::vector<float> yt(y.size(), -7.0f);
    EXPECT_TRUE(conv.Run(l.rb, f.x.data(), yt.data(), &TestPool(threads)).ok());
    EXPECT_EQ(std::memcmp(yt.data(), y.data(), y.size() * sizeof(float)), 0)
        << VariantName(v) << " on " << threads << " threads, " << l.rb.n_out << " rows";
    EXPECT_EQ(conv.last_ran(), testing::F32CodeOf(v)) << VariantName(v) << " on " << threads << " threads";
  }
  return y;
}

TEST(SparseConvF32Test, EveryVariantWithin1e5OfExact) {
  std::mt19937 rng(21);
  RulebookBuilder b(kWindow);
  for (int t = 0; t < 25; ++t) {
    const Layer l = RandomLayer(rng, b, 800000);
    const F32Layer f = RandomF32(l, rng);
    std::vector<double> exact, mag;
    ExactF32(l, f, &exact, &mag);
    const auto ref = RunF32(l, f, Variant::kScalar);
    for (Variant v : RunnableVariants()) {
      const auto y = v == Variant::kScalar ? ref : RunF32(l, f, v);
      for (std::size_t j = 0; j < y.size(); ++j) {
        // relative to the magnitude of the summed terms (the result itself may cancel to ~0)
        ASSERT_LE(std::fabs(y[j] - exact[j]), 1e-5 * mag[j] + 1e-30) << VariantName(v) << " case " << t << " at " << j;
        ASSERT_LE(std::fabs(y[j] - ref[j]), 1e-5 * mag[j] + 1e-30) << VariantName(v) << " vs scalar";
      }
    }
  }
}

TEST(SparseConvF32Test, ActivationAndAllocationFreeRun) {
  std::mt19937 rng(22);
  RulebookBuilder b(kWindow);
  Layer l;
  l.in = testing::RandomSet(SetShape::kSurface, kWindow, 0, 2000, rng);
  CoordSet out = testing::Room();
  ASSERT_TRUE(b.Strided(l.in, 4, &out, &l.rb).ok());
  l.cin = 16;
  l.cout = 32;
  const F32Layer f = RandomF32(l, rng);
  for (Variant v : RunnableVariants()) {
    const auto lin = RunF32(l, f, v);
    const auto elu = RunF32(l, f, v, Activation::kElu);
    for (std::size_t j = 0; j < lin.size(); ++j) EXPECT_FLOAT_EQ(elu[j], ApplyActivation(Activation::kElu, lin[j]));
    SparseConvF32 conv;
    ASSERT_TRUE(conv.Plan(f.w.data(), f.bias.data(), l.rb.kvol, l.cin, l.cout, Activation::kSigmoid, l.rb.n_out, v).ok());
    std::vector<float> y(lin.size());
    test::AllocScope scope;
    ASSERT_TRUE(conv.Run(l.rb, f.x.data(), y.data()).ok());
    EXPECT_EQ(scope.allocations(), 0u) << VariantName(v);
    // A pool larger than Plan's `threads` (1 here) has no scratch: refused, nothing written.
    std::vector<float> untouched(y.size(), -7.0f);
    EXPECT_EQ(conv.Run(l.rb, f.x.data(), untouched.data(), &TestPool(2)).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(untouched, std::vector<float>(y.size(), -7.0f));
  }
}

// The variant chosen at start-up is the one that runs by default. Under the ARM CI job
// VOXTRAV_EXPECT_KERNELS names the variant the emulated CPU must take; a mismatch fails.
TEST(SparseConvDispatchTest, ActiveVariantRunsByDefault) {
  std::mt19937 rng(23);
  RulebookBuilder b(kWindow);
  Layer l;
  l.in = testing::RandomSet(SetShape::kDenseBlock, kWindow, 0, 0, rng);
  ASSERT_TRUE(b.Submanifold(l.in, 3, &l.rb).ok());
  l.cin = 8;
  l.cout = 8;
  const QuantizedConv q = RandomQuantized(l, rng);
  SparseConvI8 conv;
  ASSERT_TRUE(conv.Plan(q, l.rb.n_out).ok());
  EXPECT_EQ(conv.variant(), ActiveVariant());
  const auto x = RandomI8(static_cast<std::size_t>(l.rb.n_in) * l.cin, -128, 127, rng);
  std::vector<std::int8_t> y(static_cast<std::size_t>(l.rb.n_out) * l.cout);
  ASSERT_TRUE(conv.Run(l.rb, x.data(), y.data()).ok());
  EXPECT_EQ(conv.last_ran(), testing::ConvCodeOf(ActiveVariant()));
  std::printf("active kernel variant: %s, ran: %s\n", VariantName(ActiveVariant()), VariantName(conv.last_ran()));
  if (const char* expect = std::getenv("VOXTRAV_EXPECT_KERNELS")) {
    EXPECT_STREQ(VariantName(conv.last_ran()), expect);
  }
}

}  // namespace
}  // namespace voxtrav::kernels

// Network executor: the fp32 graph equals an independent, slow reference written from SPEC.md's
// text (std::map over coordinates, double precision, no rulebooks); int8 files run on the same
// graph; Run is deterministic, allocation-free, fits its memory plan and enforces its budget, and
// gives the same bits on any number of threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "alloc_counter.hpp"
#include "network_testing.hpp"
#include "voxtrav/runtime/network/network.hpp"

namespace voxtrav::network {
namespace {

using testing::Key;
using testing::MakeModel;
using testing::RandomInput;
using testing::Small;
namespace w = voxtrav::weights;

using Feat = std::map<Key, std::vector<double>>;

double Elu(double x) { return x > 0 ? x : std::expm1(x); }

// Weight W[o][offset(d)][i] of a file tensor [out, kvol, in].
double Weight(const w::TensorView& t, int o, int kk, int i) {
  return t.f32()[(static_cast<std::size_t>(o) * t.dims[1] + static_cast<std::size_t>(kk)) * t.dims[2] +
                 static_cast<std::size_t>(i)];
}
int OffsetIndex(int k, int dx, int dy, int dz) {
  const int m = -((k - 1) / 2);
  return ((dx - m) * k + (dy - m)) * k + (dz - m);
}
std::vector<int> Offsets(int k) {
  std::vector<int> d;
  for (int v = -((k - 1) / 2); v <= k / 2; ++v) d.push_back(v);
  return d;
}

struct Reference {
  std::map<Key, std::vector<double>> out;  // kept level-0 voxels -> traversability
};

// SPEC.md section 3/4, literally.
Reference RunReference(const w::ModelFile& f, const std::vector<kernels::Coord>& input) {
  const w::Architecture& a = f.architecture();
  const int n = a.levels();
  auto ext = [&](int level, int axis) {
    const int dim = a.input_dims[static_cast<std::size_t>(axis)];
    return (dim + (1 << level) - 1) >> level;
  };
  std::vector<Feat> enc(static_cast<std::size_t>(n + 1));
  for (const auto& c : input) enc[0][{c.x, c.y, c.z}] = {1.0};
  for (int i = 0; i < n; ++i) {
    const int kk = a.encoder_kernel[static_cast<std::size_t>(i)];
    const auto& W = *f.FindTensor("enc" + std::to_string(i) + ".weight");
    const auto& B = *f.FindTensor("enc" + std::to_string(i) + ".bias");
    std::set<Key> outs;
    for (const auto& [key, v] : enc[static_cast<std::size_t>(i)]) outs.insert({key[0] / 2, key[1] / 2, key[2] / 2});
    for (const Key& o : outs) {
      std::vector<double> y(W.dims[0]);
      for (std::size_t c = 0; c < y.size(); ++c) y[c] = B.f32()[c];
      for (int dx : Offsets(kk)) for (int dy : Offsets(kk)) for (int dz : Offsets(kk)) {
        const Key p{2 * o[0] + dx, 2 * o[1] + dy, 2 * o[2] + dz};
        auto it = enc[static_cast<std::size_t>(i)].find(p);
        if (it == enc[static_cast<std::size_t>(i)].end()) continue;
        for (std::size_t c = 0; c < y.size(); ++c) {
          for (std::size_t ci = 0; ci < it->second.size(); ++ci) {
            y[c] += Weight(W, static_cast<int>(c), OffsetIndex(kk, dx, dy, dz), static_cast<int>(ci)) * it->second[ci];
          }
        }
      }
      for (auto& v : y) v = Elu(v);
      enc[static_cast<std::size_t>(i + 1)][o] = y;
    }
  }
  Feat cur = enc[static_cast<std::size_t>(n)];
  for (int j = 0; j < n; ++j) {
    const int level = n - 1 - j;
    const int kk = a.decoder_kernel[static_cast<std::size_t>(j)];
    const std::string name = "dec" + std::to_string(j);
    const auto& W = *f.FindTensor(name + ".weight");
    const auto& B = *f.FindTensor(name + ".bias");
    Feat y;
    for (const auto& [c, x] : cur) {
      for (int dx : Offsets(kk)) for (int dy : Offsets(kk)) for (int dz : Offsets(kk)) {
        const Key o{2 * c[0] + dx, 2 * c[1] + dy, 2 * c[2] + dz};
        if (o[0] < 0 || o[1] < 0 || o[2] < 0 || o[0] >= ext(level, 0) || o[1] >= ext(level, 1) ||
            o[2] >= ext(level, 2)) {
          continue;
        }
        auto& v = y[o];
        if (v.empty()) {
          v.resize(W.dims[0]);
          for (std::size_t ch = 0; ch < v.size(); ++ch) v[ch] = B.f32()[ch];
        }
        for (std::size_t ch = 0; ch < v.size(); ++ch) {
          for (std::size_t ci = 0; ci < x.size(); ++ci) {
            v[ch] += Weight(W, static_cast<int>(ch), OffsetIndex(kk, dx, dy, dz), static_cast<int>(ci)) * x[ci];
          }
        }
      }
    }
    for (auto& [o, v] : y) for (auto& e : v) e = Elu(e);
    if (a.decoder_skip[static_cast<std::size_t>(j)] == 1) {
      for (const auto& [o, e] : enc[static_cast<std::size_t>(level)]) {
        auto& v = y[o];
        if (v.empty()) v.assign(e.size(), 0.0);
        for (std::size_t ch = 0; ch < e.size(); ++ch) v[ch] += e[ch];
      }
    }
    const auto& PW = *f.FindTensor(name + ".prune.weight");
    const auto& PB = *f.FindTensor(name + ".prune.bias");
    Feat kept;
    for (const auto& [o, v] : y) {
      double logit = PB.f32()[0];
      for (std::size_t ch = 0; ch < v.size(); ++ch) logit += Weight(PW, 0, 0, static_cast<int>(ch)) * v[ch];
      if (logit > a.prune_threshold) kept[o] = v;
    }
    cur = kept;
  }
  Reference ref;
  const auto& HW = *f.FindTensor("head.weight");
  const auto& HB = *f.FindTensor("head.bias");
  for (const auto& [o, v] : cur) {
    std::vector<double> t(HW.dims[0]);
    for (std::size_t c = 0; c < t.size(); ++c) {
      double s = HB.f32()[c];
      for (std::size_t ch = 0; ch < v.size(); ++ch) s += Weight(HW, static_cast<int>(c), 0, static_cast<int>(ch)) * v[ch];
      t[c] = 1.0 / (1.0 + std::exp(-s));
    }
    ref.out[o] = t;
  }
  return ref;
}

class NetworkVsReference : public ::testing::TestWithParam<bool> {};

TEST_P(NetworkVsReference, Fp32EqualsTheDenseReference) {
  const auto file = MakeModel(Small("fp32", GetParam()), 11);
  std::unique_ptr<Network> net;
  ASSERT_TRUE(Network::Load(*file, &net).ok());
  NetworkConfig config;
  config.max_input_voxels = 2048;
  const Status planned = net->Plan(config);
  ASSERT_TRUE(planned.ok()) << planned.message();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto input = RandomInput(seed, 200);
    NetworkOutput out;
    const Status s = net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out);
    ASSERT_TRUE(s.ok()) << s.message();
    const Reference ref = RunReference(*file, input);
    ASSERT_GT(ref.out.size(), 0u) << "the reference pruned everything; pick another seed";
    ASSERT_EQ(static_cast<std::size_t>(out.size), ref.out.size());
    std::size_t i = 0;
    double max_diff = 0.0;
    for (const auto& [key, values] : ref.out) {
      ASSERT_EQ(out.coords[i].x, key[0]);
      ASSERT_EQ(out.coords[i].y, key[1]);
      ASSERT_EQ(out.coords[i].z, key[2]);
      for (int c = 0; c < out.channels; ++c) {
        const double got = out.traversability[i * static_cast<std::size_t>(out.channels) + static_cast<std::size_t>(c)];
        max_diff = std::max(max_diff, std::fabs(got - values[static_cast<std::size_t>(c)]));
        EXPECT_NEAR(out.Risk(static_cast<std::int32_t>(i), c), 1.0 - values[static_cast<std::size_t>(c)], 1e-5);
      }
      ++i;
    }
    EXPECT_LE(max_diff, 1e-5);
  }
}

INSTANTIATE_TEST_SUITE_P(Architectures, NetworkVsReference, ::testing::Values(false, true),
                         [](const auto& p) { return p.param ? std::string("k4_m2") : std::string("mixed_kernels"); });

TEST(Network, RunIsDeterministicAndAllocationFreeInBothPrecisions) {
  for (const char* mode : {"fp32", "int8"}) {
    const auto file = MakeModel(Small(mode, true), 5);
    std::unique_ptr<Network> net;
    ASSERT_TRUE(Network::Load(*file, &net).ok());
    ASSERT_EQ(net->int8(), std::string(mode) == "int8");
    NetworkConfig config;
    config.max_input_voxels = 2048;
    ASSERT_TRUE(net->Plan(config).ok());
    EXPECT_GT(net->planned_bytes(), 0u);
    const auto big = RandomInput(9, 900);
    const auto small = RandomInput(4, 150);
    NetworkOutput out;
    ASSERT_TRUE(net->Run(big.data(), static_cast<std::int32_t>(big.size()), &out).ok());
    const std::vector<float> first(out.traversability, out.traversability + out.size * out.channels);
    {
      voxtrav::test::AllocScope scope;
      for (const auto* in : {&small, &big}) {
        ASSERT_TRUE(net->Run(in->data(), static_cast<std::int32_t>(in->size()), &out).ok());
      }
      EXPECT_EQ(scope.allocations(), 0u) << mode;
    }
    ASSERT_EQ(first.size(), static_cast<std::size_t>(out.size * out.channels));
    EXPECT_TRUE(std::equal(first.begin(), first.end(), out.traversability)) << mode;
    for (std::size_t i = 0; i < first.size(); ++i) {
      ASSERT_GE(first[i], 0.0f);
      ASSERT_LE(first[i], 1.0f);
    }
  }
}

// NetworkConfig::threads: 2 and 3 threads give the same coordinates and values as 1, bit for bit, in
// both precisions and with pruning on and off, on a window large enough that every level-0 and
// level-1 layer spans several of the kernels' 512-row chunks; Run stays allocation-free on the
// calling thread (the workers run kernel code only); Plan refuses counts outside 1..kMaxThreads.
TEST(Network, ThreadCountsGiveIdenticalResults) {
  std::mt19937_64 rng(31);
  std::set<Key> keys;
  for (int x = 0; x < 48; ++x) {
    for (int y = 0; y < 48; ++y) {
      const int h = 3 + static_cast<int>((x / 6 + y / 9) % 4);
      for (int z = h - 1; z <= h; ++z) keys.insert({x, y, z});
    }
  }
  while (keys.size() < 6000) {
    keys.insert({static_cast<int>(rng() % 48), static_cast<int>(rng() % 48), static_cast<int>(rng() % 16)});
  }
  std::vector<kernels::Coord> input;
  for (const Key& k : keys) input.push_back({k[0], k[1], k[2]});
  for (const char* mode : {"fp32", "int8"}) {
    for (bool paper_like : {true, false}) {
      for (bool keep_encoder_sets : {false, true}) {
        w::Architecture a = Small(mode, paper_like);
        a.input_dims = {48, 48, 16};
        a.prune_threshold = -0.5;
        const auto file = MakeModel(a, 17);
        std::vector<float> ref_values;
        std::vector<kernels::Coord> ref_coords;
        for (int threads : {1, 2, 3}) {
          std::unique_ptr<Network> net;
          ASSERT_TRUE(Network::Load(*file, &net).ok());
          NetworkConfig config;
          config.max_input_voxels = 8000;
          config.keep_encoder_sets = keep_encoder_sets;
          config.threads = threads;
          const Status planned = net->Plan(config);
          ASSERT_TRUE(planned.ok()) << planned.message();
          NetworkOutput out;
          ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
          {
            voxtrav::test::AllocScope scope;
            ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
            EXPECT_EQ(scope.allocations(), 0u) << mode << " on " << threads << " threads";
          }
          const std::vector<float> values(out.traversability, out.traversability + out.size * out.channels);
          const std::vector<kernels::Coord> coords(out.coords, out.coords + out.size);
          if (threads == 1) {
            // With pruning, random weights keep what they keep; the kept sets must still match.
            if (keep_encoder_sets) {
              ASSERT_EQ(static_cast<std::size_t>(out.size), input.size());
            }
            ref_values = values;
            ref_coords = coords;
            continue;
          }
          EXPECT_EQ(coords, ref_coords) << mode << " paper_like " << paper_like << " on " << threads << " threads";
          ASSERT_EQ(values.size(), ref_values.size());
          EXPECT_EQ(std::memcmp(values.data(), ref_values.data(), values.size() * sizeof(float)), 0)
              << mode << " paper_like " << paper_like << " keep " << keep_encoder_sets << " on " << threads
              << " threads";
        }
      }
    }
  }
  const auto file = MakeModel(Small("int8", true), 3);
  std::unique_ptr<Network> net;
  ASSERT_TRUE(Network::Load(*file, &net).ok());
  NetworkConfig config;
  config.max_input_voxels = 100;
  for (int bad : {0, -1, NetworkConfig::kMaxThreads + 1}) {
    config.threads = bad;
    EXPECT_EQ(net->Plan(config).code(), StatusCode::kInvalidArgument) << bad;
  }
}

TEST(Network, KeepEncoderSetsReturnsTheInputVoxels) {
  const auto file = MakeModel(Small("int8", true), 6);
  std::unique_ptr<Network> net;
  ASSERT_TRUE(Network::Load(*file, &net).ok());
  NetworkConfig config;
  config.max_input_voxels = 1024;
  config.keep_encoder_sets = true;
  ASSERT_TRUE(net->Plan(config).ok());
  const auto input = RandomInput(2, 300);
  NetworkOutput out;
  ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
  ASSERT_EQ(static_cast<std::size_t>(out.size), input.size());
  for (std::size_t i = 0; i < input.size(); ++i) EXPECT_EQ(out.coords[i], input[i]);
}

// tests/weights_format/corpus/model_file/tiny_*.vxw were written by the Python writer
// (weights_format/python/voxtrav_weights.py): they load here and run, fp32 equal to the reference.
TEST(Network, RunsModelFilesWrittenByPython) {
  for (const char* name : {"tiny_fp32.vxw", "tiny_int8.vxw"}) {
    std::unique_ptr<w::ModelFile> file;
    const Status s = w::ModelFile::Open(std::string(VOXTRAV_PY_MODEL_DIR) + "/" + name, &file);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_NE(file->FindMeta("provenance.dataset"), nullptr);
    EXPECT_EQ(file->FindMeta("provenance.dataset")->s, "pytest");
    std::unique_ptr<Network> net;
    ASSERT_TRUE(Network::Load(*file, &net).ok());
    NetworkConfig config;
    config.max_input_voxels = 1024;
    ASSERT_TRUE(net->Plan(config).ok());
    const auto input = RandomInput(8, 300);
    NetworkOutput out;
    ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
    if (!net->int8()) {
      const Reference ref = RunReference(*file, input);
      ASSERT_EQ(static_cast<std::size_t>(out.size), ref.out.size()) << name;
      std::size_t i = 0;
      for (const auto& [key, values] : ref.out) {
        for (int c = 0; c < out.channels; ++c) {
          EXPECT_NEAR(out.traversability[i * static_cast<std::size_t>(out.channels) + static_cast<std::size_t>(c)],
                      values[static_cast<std::size_t>(c)], 1e-5);
        }
        ++i;
      }
    }
  }
}

// The memory plan is a worst-case bound, not a measurement: with every decoder voxel kept (the
// largest sets pruning allows) and max_input_voxels inputs shaped to maximise the coarse sets
// (spread), the decoder's growth (dense block) or neither (random), every Run fits the arena.
TEST(Network, MemoryPlanHoldsEveryInputUpToItsBudget) {
  for (bool paper_like : {false, true}) {
    for (const char* mode : {"fp32", "int8"}) {
      w::Architecture a = Small(mode, paper_like);
      a.prune_threshold = -1e30;  // keep everything
      const auto file = MakeModel(a, 21);
      std::unique_ptr<Network> net;
      ASSERT_TRUE(Network::Load(*file, &net).ok());
      for (int budget : {300, 16 * 16 * 8}) {
        NetworkConfig config;
        config.max_input_voxels = budget;
        ASSERT_TRUE(net->Plan(config).ok());
        std::vector<kernels::Coord> spread, block;
        for (int i = 0; i < 16 * 16 * 8 && static_cast<int>(spread.size()) < budget; i += 16 * 16 * 8 / budget) {
          spread.push_back({i / 128, i / 8 % 16, i % 8});
        }
        for (int i = 0; i < budget; ++i) block.push_back({i / 128, i / 8 % 16, i % 8});
        const std::vector<kernels::Coord> random = RandomInput(3, std::min(budget, 1500));
        const std::vector<kernels::Coord>* inputs[] = {&spread, &block, &random};
        voxtrav::test::AllocScope scope;
        for (const std::vector<kernels::Coord>* in : inputs) {
          NetworkOutput out;
          const Status st = net->Run(in->data(), static_cast<std::int32_t>(in->size()), &out);
          ASSERT_TRUE(st.ok()) << mode << " budget " << budget << ": " << st.message();
          EXPECT_GE(out.size, static_cast<std::int32_t>(in->size()));  // nothing pruned, skips add
        }
        EXPECT_EQ(scope.allocations(), 0u);
      }
    }
  }
}

TEST(Network, BudgetAndInputValidation) {
  const auto file = MakeModel(Small("fp32", false), 1);
  std::unique_ptr<Network> net;
  ASSERT_TRUE(Network::Load(*file, &net).ok());
  const auto input = RandomInput(1, 200);
  NetworkOutput out;
  EXPECT_FALSE(net->Run(input.data(), 10, &out).ok());  // before Plan
  NetworkConfig config;
  config.max_input_voxels = 100;
  ASSERT_TRUE(net->Plan(config).ok());
  EXPECT_EQ(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).code(),
            StatusCode::kBudgetExceeded);
  std::vector<kernels::Coord> unsorted = {{3, 3, 3}, {1, 1, 1}};
  EXPECT_FALSE(net->Run(unsorted.data(), 2, &out).ok());
  std::vector<kernels::Coord> outside = {{1, 1, 1}, {1, 1, 8}};
  EXPECT_FALSE(net->Run(outside.data(), 2, &out).ok());
  config.max_input_voxels = 16 * 16 * 8 + 1;
  EXPECT_EQ(net->Plan(config).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace voxtrav::network

// Calibration and post-training quantization (model_export/): an fp32 network observed by a
// RangeRecorder, quantized, runs as int8 close to the fp32 network on the same weights; the
// recorder sees every layer and ignores what it was not built for; bad ranges are rejected.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <vector>

#include "network_testing.hpp"
#include "voxtrav/model_export/calibration.hpp"
#include "voxtrav/model_export/quantize.hpp"
#include "voxtrav/runtime/network/network.hpp"

namespace voxtrav::model_export {
namespace {

using network::Network;
using network::NetworkConfig;
using network::NetworkOutput;
using network::testing::Key;
using network::testing::MakeModel;
using network::testing::RandomInput;
using network::testing::Small;
namespace w = voxtrav::weights;

// Post-training quantization of the same weights. Two measurements, printed for the record:
//  - with the decoder sets fixed (keep_encoder_sets), both precisions see the same voxels and
//    only the values differ;
//  - with real pruning, the kept sets are compared (intersection over union). Random weights put
//    many pruning logits right at the threshold, so int8 rounding flips some decisions and a flip
//    at a coarse level removes or adds all its children: the bound here is looser than the 99%
//    expected of a trained model (whose logits are far from the threshold).
TEST(Network, QuantizedModelAgreesWithFp32OnTheSameWeights) {
  const auto fp32_file = MakeModel(Small("fp32", true), 21);
  for (bool fixed_sets : {true, false}) {
    std::unique_ptr<Network> fp32;
    ASSERT_TRUE(Network::Load(*fp32_file, &fp32).ok());
    NetworkConfig config;
    config.max_input_voxels = 2048;
    config.keep_encoder_sets = fixed_sets;
    ASSERT_TRUE(fp32->Plan(config).ok());
    model_export::RangeRecorder recorder(fp32->architecture());
    fp32->SetObserver(&recorder);
    NetworkOutput out;
    for (std::uint64_t seed = 100; seed < 106; ++seed) {
      const auto calib = RandomInput(seed, 400);
      ASSERT_TRUE(fp32->Run(calib.data(), static_cast<std::int32_t>(calib.size()), &out).ok());
    }
    fp32->SetObserver(nullptr);
    w::ModelWriter writer;
    const Status qs = QuantizeModel(*fp32_file, recorder.ranges(), &writer);
    ASSERT_TRUE(qs.ok()) << qs.message();
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(writer.Serialize(&bytes).ok());
    std::unique_ptr<w::ModelFile> int8_file;
    const Status ls = w::ModelFile::FromBytes(bytes.data(), bytes.size(), &int8_file);
    ASSERT_TRUE(ls.ok()) << ls.message();
    std::unique_ptr<Network> int8;
    ASSERT_TRUE(Network::Load(*int8_file, &int8).ok());
    ASSERT_TRUE(int8->Plan(config).ok());

    std::size_t both = 0, either = 0;
    double max_diff = 0.0, sum_diff = 0.0;
    for (std::uint64_t seed = 200; seed < 205; ++seed) {
      const auto input = RandomInput(seed, 400);
      ASSERT_TRUE(fp32->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
      std::map<Key, float> a;
      for (std::int32_t i = 0; i < out.size; ++i) a[{out.coords[i].x, out.coords[i].y, out.coords[i].z}] = out.traversability[i];
      ASSERT_TRUE(int8->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
      std::map<Key, float> b;
      for (std::int32_t i = 0; i < out.size; ++i) b[{out.coords[i].x, out.coords[i].y, out.coords[i].z}] = out.traversability[i];
      std::set<Key> keys;
      for (const auto& [k, v] : a) keys.insert(k);
      for (const auto& [k, v] : b) keys.insert(k);
      either += keys.size();
      for (const auto& [k, v] : a) {
        auto it = b.find(k);
        if (it == b.end()) continue;
        ++both;
        const double d = std::fabs(static_cast<double>(v) - it->second);
        max_diff = std::max(max_diff, d);
        sum_diff += d;
      }
    }
    ASSERT_GT(both, 0u);
    const double agreement = static_cast<double>(both) / static_cast<double>(either);
    std::printf("int8 vs fp32 (%s): kept-set agreement %.4f over %zu voxels, |traversability "
                "diff| mean %.4f max %.4f\n",
                fixed_sets ? "decoder sets fixed" : "real pruning", agreement, either,
                sum_diff / static_cast<double>(both), max_diff);
    if (fixed_sets) {
      EXPECT_EQ(both, either);
      EXPECT_LE(max_diff, 0.05);
      EXPECT_LE(sum_diff / static_cast<double>(both), 0.01);
    } else {
      EXPECT_GE(agreement, 0.9);
      EXPECT_LE(max_diff, 0.1);
    }
  }
}

// The recorder sees all 3L + 1 layers of an fp32 Run (every range positive after one frame) and
// nothing of an int8 network; ranges of the wrong length do not quantize.
TEST(Calibration, RecordsEveryLayerOfFp32RunsOnly) {
  const auto fp32_file = MakeModel(Small("fp32", true), 5);
  std::unique_ptr<Network> net;
  ASSERT_TRUE(Network::Load(*fp32_file, &net).ok());
  NetworkConfig config;
  config.max_input_voxels = 2048;
  config.keep_encoder_sets = true;
  ASSERT_TRUE(net->Plan(config).ok());
  RangeRecorder recorder(net->architecture());
  ASSERT_EQ(recorder.ranges().size(), 3u * 3u + 1u);
  net->SetObserver(&recorder);
  const auto input = RandomInput(7, 500);
  NetworkOutput out;
  ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
  for (float r : recorder.ranges()) EXPECT_GT(r, 0.0f);
  const std::vector<float> first = recorder.ranges();
  net->SetObserver(nullptr);
  ASSERT_TRUE(net->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
  EXPECT_EQ(recorder.ranges(), first);  // detached: nothing recorded

  w::ModelWriter writer;
  std::vector<float> short_ranges(first.begin(), first.end() - 1);
  EXPECT_EQ(QuantizeModel(*fp32_file, short_ranges, &writer).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(QuantizeModel(*fp32_file, first, &writer).ok());
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(writer.Serialize(&bytes).ok());
  std::unique_ptr<w::ModelFile> int8_file;
  ASSERT_TRUE(w::ModelFile::FromBytes(bytes.data(), bytes.size(), &int8_file).ok());
  EXPECT_EQ(QuantizeModel(*int8_file, first, &writer).code(), StatusCode::kInvalidArgument);
  std::unique_ptr<Network> int8;
  ASSERT_TRUE(Network::Load(*int8_file, &int8).ok());
  ASSERT_TRUE(int8->Plan(config).ok());
  RangeRecorder unused(int8->architecture());
  int8->SetObserver(&unused);
  ASSERT_TRUE(int8->Run(input.data(), static_cast<std::int32_t>(input.size()), &out).ok());
  for (float r : unused.ranges()) EXPECT_EQ(r, 0.0f);
}

}  // namespace
}  // namespace voxtrav::model_export

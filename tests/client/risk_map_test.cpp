// client::RiskMap: decoding from hand-built risk PointCloud2 and voxtrav_msgs/RiskMap messages
// (values, channel names, positions, index lookup), duplicate merging, swap, the CSV snapshot and
// the no-allocation contract of decoding into a planned map.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "risk_test_util.hpp"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/client/risk_map_io.hpp"
#include "temp_path.hpp"

namespace voxtrav::client {
namespace {

using test::CloudSpec;
using test::MakeNativeMap;
using test::MakeRiskCloud;
using test::NativeVoxel;
using test::TestVoxel;

std::vector<TestVoxel> RandomVoxels(std::size_t n, std::size_t channels, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> coord(-40, 39);
  std::uniform_real_distribution<float> risk(0.0f, 1.0f);
  std::vector<TestVoxel> out;
  std::vector<std::int64_t> used;
  while (out.size() < n) {
    TestVoxel v{coord(rng), coord(rng), coord(rng) / 2, {}};
    const std::int64_t key = (std::int64_t{v.x} * 1000 + v.y) * 1000 + v.z;
    if (std::find(used.begin(), used.end(), key) != used.end()) continue;
    used.push_back(key);
    for (std::size_t c = 0; c < channels; ++c) v.risk.push_back(risk(rng));
    out.push_back(v);
  }
  return out;
}

TEST(RiskMapCloud, RoundTripValuesNamesAndLookup) {
  const std::size_t channels = 3;
  const auto voxels = RandomVoxels(500, channels, 1);
  CloudSpec spec = MakeRiskCloud(voxels, channels);
  RiskMap map;
  ASSERT_TRUE(map.Plan(1000, 4).ok());
  RiskDecodeError error = RiskDecodeError::kCount;
  const Status s = DecodeRiskCloud(spec.Message(), RiskCloudOptions{}, &map, &error);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(error, RiskDecodeError::kNone);
  EXPECT_EQ(map.source(), RiskSource::kPointCloud2);
  EXPECT_EQ(map.frame_id(), "odom");
  EXPECT_EQ(map.stamp_ns(), 1700000000LL * 1000000000LL + 123456789);
  EXPECT_FLOAT_EQ(map.resolution_m(), 0.1f);
  EXPECT_FALSE(map.base().known());
  EXPECT_TRUE(std::isnan(map.base().x));
  ASSERT_EQ(map.channel_count(), channels);
  EXPECT_EQ(map.channel_name(0), "risk_orientation_0");
  EXPECT_EQ(map.channel_name(2), "risk_orientation_2");
  ASSERT_EQ(map.size(), voxels.size());
  EXPECT_EQ(map.merged_duplicates(), 0u);
  std::size_t traversable = 0;
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    const TestVoxel& v = voxels[i];
    EXPECT_EQ(map.index(i), (VoxelIndex{v.x, v.y, v.z})) << i;
    EXPECT_FLOAT_EQ(map.position(i).x(), static_cast<float>((v.x + 0.5) * 0.1f));
    EXPECT_FLOAT_EQ(map.position(i).z(), static_cast<float>((v.z + 0.5) * 0.1f));
    float lo = 1.0f;
    for (std::size_t c = 0; c < channels; ++c) {
      EXPECT_EQ(map.risk(i, c), v.risk[c]);  // bit-exact: float in, float out
      EXPECT_FLOAT_EQ(map.Traversability(i, c), 1.0f - v.risk[c]);
      lo = std::min(lo, v.risk[c]);
    }
    EXPECT_EQ(map.MinRisk(i), lo);
    EXPECT_FLOAT_EQ(map.Traversability(i), 1.0f - lo);
    traversable += lo < 0.5f ? 1 : 0;
    EXPECT_EQ(map.Find({v.x, v.y, v.z}), static_cast<std::ptrdiff_t>(i));
    EXPECT_EQ(map.FindContaining(map.position(i)), static_cast<std::ptrdiff_t>(i));
    EXPECT_EQ(map.IndexOf(map.position(i)), map.index(i));
  }
  EXPECT_EQ(map.CountTraversable(0.5f), traversable);
  EXPECT_DOUBLE_EQ(map.FractionTraversable(0.5f),
                   static_cast<double>(traversable) / static_cast<double>(voxels.size()));
  // Indices that are not in the map.
  EXPECT_EQ(map.Find({1000, 1000, 1000}), -1);
  EXPECT_EQ(map.Find({-41, 0, 0}), -1);
  EXPECT_EQ(map.FindContaining(Eigen::Vector3f(100.f, 100.f, 100.f)), -1);
}

TEST(RiskMapCloud, SingleChannelNamedRisk) {
  CloudSpec spec = MakeRiskCloud({{0, 0, 0, {0.25f}}, {1, 0, 0, {0.75f}}}, 1);
  RiskMap map;
  ASSERT_TRUE(map.Plan(16, 1).ok());
  ASSERT_TRUE(DecodeRiskCloud(spec.Message(), {}, &map).ok());
  ASSERT_EQ(map.channel_count(), 1u);
  EXPECT_EQ(map.channel_name(0), "risk");
  EXPECT_EQ(map.risk(1, 0), 0.75f);
  EXPECT_EQ(map.CountTraversable(), 1u);
  EXPECT_DOUBLE_EQ(map.FractionTraversable(), 0.5);
  EXPECT_EQ(map.Find({1, 0, 0}), 1);
  // Negative coordinates: floor, not truncation.
  EXPECT_EQ(map.IndexOf(Eigen::Vector3f(-0.05f, -0.15f, 0.05f)), (VoxelIndex{-1, -2, 0}));
}

TEST(RiskMapCloud, BigEndianOrganizedPaddedLayoutDecodesTheSame) {
  const auto voxels = RandomVoxels(12, 2, 2);
  // 2 rows of 6 points, fields out of order with padding, rows padded by 8 bytes, big endian.
  CloudSpec spec;
  spec.big_endian = true;
  spec.fields = {{"risk_total_1", 0, 7, 1}, {"x", 8, 7, 1}, {"y", 12, 7, 1},
                 {"z", 20, 7, 1},           {"risk_total_0", 24, 7, 1}};
  spec.point_step = 32;
  spec.width = 6;
  spec.height = 2;
  spec.row_step = 6 * 32 + 8;
  spec.data.assign(std::size_t{spec.row_step} * 2, 0xAB);
  for (std::size_t n = 0; n < voxels.size(); ++n) {
    spec.SetFloat(n, 1, static_cast<float>((voxels[n].x + 0.5) * 0.1));
    spec.SetFloat(n, 2, static_cast<float>((voxels[n].y + 0.5) * 0.1));
    spec.SetFloat(n, 3, static_cast<float>((voxels[n].z + 0.5) * 0.1));
    spec.SetFloat(n, 4, voxels[n].risk[0]);
    spec.SetFloat(n, 0, voxels[n].risk[1]);
  }
  RiskMap map;
  ASSERT_TRUE(map.Plan(64, 2).ok());
  const Status s = DecodeRiskCloud(spec.View(), {}, &map);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(map.size(), voxels.size());
  // Channel order is the order of the channel fields in the field table.
  EXPECT_EQ(map.channel_name(0), "risk_total_0");
  EXPECT_EQ(map.channel_name(1), "risk_total_1");
  for (std::size_t n = 0; n < voxels.size(); ++n) {
    EXPECT_EQ(map.index(n), (VoxelIndex{voxels[n].x, voxels[n].y, voxels[n].z}));
    EXPECT_EQ(map.risk(n, 0), voxels[n].risk[0]);
    EXPECT_EQ(map.risk(n, 1), voxels[n].risk[1]);
  }
}

TEST(RiskMapCloud, DuplicateVoxelsAreMergedWithTheMaximumRisk) {
  // The rotated window can sample one map voxel from two cells.
  CloudSpec spec = MakeRiskCloud(
      {{0, 0, 0, {0.1f, 0.9f}}, {1, 0, 0, {0.2f, 0.2f}}, {0, 0, 0, {0.6f, 0.3f}}}, 2);
  RiskMap map;
  ASSERT_TRUE(map.Plan(8, 2).ok());
  ASSERT_TRUE(DecodeRiskCloud(spec.Message(), {}, &map).ok());
  ASSERT_EQ(map.size(), 2u);
  EXPECT_EQ(map.merged_duplicates(), 1u);
  EXPECT_EQ(map.Find({0, 0, 0}), 0);
  EXPECT_EQ(map.risk(0, 0), 0.6f);
  EXPECT_EQ(map.risk(0, 1), 0.9f);
  EXPECT_EQ(map.MinRisk(0), 0.6f);
  EXPECT_EQ(map.Find({1, 0, 0}), 1);
}

TEST(RiskMapNative, RoundTripValuesNamesBaseAndLookup) {
  std::vector<NativeVoxel> voxels;
  for (std::int16_t i = 0; i < 40; ++i) {
    voxels.push_back({i, static_cast<std::int16_t>(79 - i), static_cast<std::int16_t>(i % 7),
                      {static_cast<std::uint8_t>(i * 6), static_cast<std::uint8_t>(255 - i),
                       static_cast<std::uint8_t>(128)}});
  }
  const voxtrav_msgs::msg::RiskMap msg = MakeNativeMap(voxels, 3, 0.1f);
  RiskMap map;
  ASSERT_TRUE(map.Plan(kNativeMaxVoxels, kMaxChannels).ok());
  const Status s = DecodeRiskMap(msg, &map);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(map.source(), RiskSource::kRiskMap);
  EXPECT_EQ(map.frame_id(), "odom");
  EXPECT_EQ(map.stamp_ns(), 1700000001LL * 1000000000LL + 500);
  EXPECT_EQ(map.sequence(), 7u);
  ASSERT_TRUE(map.base().known());
  EXPECT_EQ(map.base().x, 0.25f);
  EXPECT_EQ(map.base().y, -0.5f);
  EXPECT_EQ(map.base().z, 0.6f);
  EXPECT_EQ(map.base().yaw, 0.3f);
  ASSERT_EQ(map.channel_count(), 3u);
  EXPECT_EQ(map.channel_name(1), "risk_orientation_1");
  ASSERT_EQ(map.size(), voxels.size());
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    const VoxelIndex k{-40 + voxels[i].x, -40 + voxels[i].y, -20 + voxels[i].z};
    EXPECT_EQ(map.index(i), k);
    EXPECT_FLOAT_EQ(map.position(i).x(), static_cast<float>((k.x + 0.5) * 0.1));
    EXPECT_FLOAT_EQ(map.position(i).y(), static_cast<float>((k.y + 0.5) * 0.1));
    EXPECT_FLOAT_EQ(map.position(i).z(), static_cast<float>((k.z + 0.5) * 0.1));
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_FLOAT_EQ(map.risk(i, c), voxels[i].risk[c] / 255.0f);
    }
    const auto lo = *std::min_element(voxels[i].risk.begin(), voxels[i].risk.end());
    EXPECT_FLOAT_EQ(map.MinRisk(i), lo / 255.0f);
    EXPECT_EQ(map.Find(k), static_cast<std::ptrdiff_t>(i));
    EXPECT_EQ(map.FindContaining(map.position(i)), static_cast<std::ptrdiff_t>(i));
  }
  EXPECT_EQ(map.Find({-41, 39, -20}), -1);
}

TEST(RiskMapNative, AllNanBasePoseIsUnknown) {
  voxtrav_msgs::msg::RiskMap msg = MakeNativeMap({{1, 2, 3, {10}}}, 1);
  const float nan = std::nanf("");
  msg.base_x(nan);
  msg.base_y(nan);
  msg.base_z(nan);
  msg.base_yaw(nan);
  RiskMap map;
  ASSERT_TRUE(map.Plan(4, 1).ok());
  ASSERT_TRUE(DecodeRiskMap(msg, &map).ok());
  EXPECT_FALSE(map.base().known());
  EXPECT_EQ(map.size(), 1u);
}

TEST(RiskMap, RedecodingForgetsThePreviousVoxels) {
  RiskMap map;
  ASSERT_TRUE(map.Plan(64, 1).ok());
  ASSERT_TRUE(DecodeRiskCloud(MakeRiskCloud({{5, 5, 5, {0.1f}}, {6, 5, 5, {0.1f}}}, 1).Message(), {},
                              &map)
                  .ok());
  EXPECT_EQ(map.Find({6, 5, 5}), 1);
  ASSERT_TRUE(DecodeRiskCloud(MakeRiskCloud({{1, 1, 1, {0.2f}}}, 1).Message(), {}, &map).ok());
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.Find({6, 5, 5}), -1);
  EXPECT_EQ(map.Find({5, 5, 5}), -1);
  EXPECT_EQ(map.Find({1, 1, 1}), 0);
  map.Clear();
  EXPECT_EQ(map.size(), 0u);
  EXPECT_EQ(map.Find({1, 1, 1}), -1);
  EXPECT_EQ(map.source(), RiskSource::kNone);
}

TEST(RiskMap, SwapExchangesContentWithoutAllocating) {
  RiskMap a;
  RiskMap b;
  ASSERT_TRUE(a.Plan(8, 1).ok());
  ASSERT_TRUE(b.Plan(8, 1).ok());
  ASSERT_TRUE(DecodeRiskCloud(MakeRiskCloud({{1, 2, 3, {0.5f}}}, 1).Message(), {}, &a).ok());
  {
    voxtrav::test::AllocScope scope;
    a.swap(b);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(a.size(), 0u);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b.Find({1, 2, 3}), 0);
  EXPECT_EQ(a.Find({1, 2, 3}), -1);
}

TEST(RiskMap, PlanRejectsOutOfRangeBudgets) {
  RiskMap map;
  EXPECT_EQ(map.Plan(0, 1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(map.Plan(kMaxPlanVoxels + 1, 1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(map.Plan(10, 0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(map.Plan(10, kMaxChannels + 1).code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(map.planned());
  EXPECT_TRUE(map.Plan(10, kMaxChannels).ok());
  EXPECT_TRUE(map.planned());
}

TEST(RiskMap, DecodingIntoAPlannedMapNeverAllocates) {
  const std::size_t channels = kMaxChannels;
  const auto voxels = RandomVoxels(2000, channels, 3);
  const sensor_msgs::msg::PointCloud2 cloud = MakeRiskCloud(voxels, channels).Message();
  std::vector<NativeVoxel> native;
  for (const TestVoxel& v : voxels) {
    NativeVoxel n{static_cast<std::int16_t>(v.x + 40), static_cast<std::int16_t>(v.y + 40),
                  static_cast<std::int16_t>(v.z + 20), {}};
    for (float r : v.risk) n.risk.push_back(static_cast<std::uint8_t>(r * 255.0f));
    native.push_back(n);
  }
  const voxtrav_msgs::msg::RiskMap msg = MakeNativeMap(native, channels);
  sensor_msgs::msg::PointCloud2 bad = cloud;
  bad.data()[bad.point_step() * 7 + 12] = 0xFF;  // a NaN risk in point 7
  bad.data()[bad.point_step() * 7 + 13] = 0xFF;
  bad.data()[bad.point_step() * 7 + 14] = 0xFF;
  bad.data()[bad.point_step() * 7 + 15] = 0xFF;

  RiskMap map;
  ASSERT_TRUE(map.Plan(kNativeMaxVoxels, kMaxChannels).ok());
  std::size_t sizes[3] = {};
  Status bad_status;
  {
    voxtrav::test::AllocScope scope;
    for (int round = 0; round < 3; ++round) {
      const Status a = DecodeRiskCloud(cloud, RiskCloudOptions{}, &map);
      sizes[0] = a.ok() ? map.size() : 0;
      const Status b = DecodeRiskMap(msg, &map);
      sizes[1] = b.ok() ? map.size() : 0;
      bad_status = DecodeRiskCloud(bad, RiskCloudOptions{}, &map);
      sizes[2] = map.size();
      for (std::size_t i = 0; i < 100 && i < voxels.size(); ++i) {
        (void)map.Find({voxels[i].x, voxels[i].y, voxels[i].z});
      }
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(sizes[0], voxels.size());
  EXPECT_EQ(sizes[1], voxels.size());
  EXPECT_EQ(sizes[2], 0u);
  EXPECT_EQ(bad_status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(bad_status.message()).find("point 7"), std::string::npos)
      << bad_status.message();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(RiskMapCsv, NativeMapSnapshotIsExactlyTheDocumentedFormat) {
  voxtrav_msgs::msg::RiskMap msg =
      MakeNativeMap({{40, 40, 20, {0, 255}}, {41, 39, 21, {51, 102}}}, 2, 0.1f);
  msg.stamp().sec(12);
  msg.stamp().nanosec(345);
  RiskMap map;
  ASSERT_TRUE(map.Plan(8, 2).ok());
  ASSERT_TRUE(DecodeRiskMap(msg, &map).ok());
  const std::string path = voxtrav::test::TempPath("risk_native.csv");
  const Status s = WriteRiskMapCsv(map, path);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(ReadFile(path),
            "# voxtrav risk map frame=odom stamp_ns=12000000345 resolution_m=0.1 "
            "base_x=0.250000 base_y=-0.500000 base_z=0.600000 base_yaw=0.300000\n"
            "x,y,z,risk_orientation_0,risk_orientation_1\n"
            "0.050,0.050,0.050,0.0000,1.0000\n"
            "0.150,-0.050,0.150,0.2000,0.4000\n");
  std::remove(path.c_str());
}

TEST(RiskMapCsv, CloudMapHasNanBasePose) {
  CloudSpec spec = MakeRiskCloud({{-3, 2, 0, {0.125f}}}, 1);
  spec.sec = 1;
  spec.nanosec = 2;
  spec.frame_id = "map";
  RiskMap map;
  ASSERT_TRUE(map.Plan(8, 1).ok());
  ASSERT_TRUE(DecodeRiskCloud(spec.Message(), {}, &map).ok());
  const std::string path = voxtrav::test::TempPath("risk_cloud.csv");
  ASSERT_TRUE(WriteRiskMapCsv(map, path).ok());
  EXPECT_EQ(ReadFile(path),
            "# voxtrav risk map frame=map stamp_ns=1000000002 resolution_m=0.1 "
            "base_x=nan base_y=nan base_z=nan base_yaw=nan\n"
            "x,y,z,risk\n"
            "-0.250,0.250,0.050,0.1250\n");
  std::remove(path.c_str());
  EXPECT_EQ(WriteRiskMapCsv(map, "/nonexistent-dir/x.csv").code(), StatusCode::kIoError);
}

}  // namespace
}  // namespace voxtrav::client

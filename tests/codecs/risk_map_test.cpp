// codecs/risk_map.hpp: the native RiskMap's quantization, encoder steps and validation, on their
// own (the runtime's encoder and the client's decoder have their own tests on top).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "voxtrav/codecs/risk_map.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::codecs {
namespace {

using voxtrav_msgs::msg::RiskMap;

RiskMapHeader Header() {
  RiskMapHeader h;
  h.stamp_ns = -1;  // 1 ns before the epoch: sec -1, nanosec 999999999
  h.index = 42;
  h.resolution_m = 0.1;
  h.base_x = -0.05;  // voxel -1
  h.base_y = 3.0;
  h.base_z = 0.55;
  h.base_yaw = 0.5;
  return h;
}

RiskMap Planned(std::size_t voxels, std::vector<std::string> names) {
  RiskMap m;
  EXPECT_TRUE(PlanRiskMapNames(names, "odom", &m).ok());
  ReserveRiskMap(voxels, names.size(), &m);
  return m;
}

TEST(RiskQuantization, ClampsRoundsHalfToEvenAndInverts) {
  EXPECT_EQ(QuantizeRisk(0.0f), 0);
  EXPECT_EQ(QuantizeRisk(1.0f), 255);
  EXPECT_EQ(QuantizeRisk(-0.5f), 0);
  EXPECT_EQ(QuantizeRisk(2.0f), 255);
  EXPECT_EQ(QuantizeRisk(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(QuantizeRisk(0.5f), 128);  // 127.5 -> 128 (even)
  EXPECT_EQ(QuantizeRisk(1.5f / 255.0f), 2);  // 1.5 -> 2 (even)
  for (int q = 0; q < 256; ++q) {
    EXPECT_EQ(QuantizeRisk(DequantizeRisk(static_cast<std::uint8_t>(q))), q);
  }
}

TEST(RiskMapCodec, EncodesAndValidatesARoundTripWithoutAllocating) {
  RiskMap m = Planned(8, {"risk_orientation_0", "risk_orientation_1"});
  const VoxelIndex keys[3] = {{-1, 30, 5}, {-32769, 30, 5}, {10, 32797, -32763}};
  const float risks[6] = {0.0f, 1.0f, 0.25f, 0.5f, 0.75f, 0.2f};
  RiskDecodeError error = RiskDecodeError::kCount;
  {
    test::AllocScope scope;
    ASSERT_TRUE(EncodeRiskMap(Header(), keys, risks, 3, 2, &m).ok());
    ASSERT_TRUE(ValidateRiskMap(m, 8, 2, &error).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(error, RiskDecodeError::kNone);
  EXPECT_EQ(m.stamp().sec(), -1);
  EXPECT_EQ(m.stamp().nanosec(), 999999999u);
  EXPECT_EQ(m.index(), 42u);
  EXPECT_EQ(std::string(m.frame_id().c_str()), "odom");
  EXPECT_EQ(m.channel_count(), 2);
  EXPECT_EQ(m.origin_x(), -1);
  EXPECT_EQ(m.origin_y(), 30);
  EXPECT_EQ(m.origin_z(), 5);
  EXPECT_FLOAT_EQ(m.base_yaw(), 0.5f);
  ASSERT_EQ(m.voxels().size(), 3u);
  EXPECT_EQ(m.voxels()[1].x(), -32768);
  EXPECT_EQ(m.voxels()[2].y(), 32767);
  EXPECT_EQ(m.voxels()[2].z(), -32768);
  for (std::size_t v = 0; v < 3; ++v) {
    EXPECT_EQ(RiskVoxelIndex(m, v), keys[v]) << v;
    for (std::size_t c = 0; c < 2; ++c) {
      EXPECT_NEAR(DequantizeRisk(m.risk()[v * 2 + c]), risks[v * 2 + c], 0.5 / 255.0 + 1e-6);
    }
  }
}

TEST(RiskMapCodec, RefusesVoxelsBeyondInt16AndOverCapacity) {
  RiskMap m = Planned(2, {"risk"});
  const VoxelIndex far[2] = {{0, 0, 5}, {32767, 30, 5}};  // x offset 32768 from origin -1
  const float risks[3] = {0.1f, 0.2f, 0.3f};
  EXPECT_EQ(EncodeRiskMap(Header(), far, risks, 2, 1, &m).code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(m.voxels().empty());
  EXPECT_TRUE(m.risk().empty());
  EXPECT_EQ(m.index(), 0u);  // the header is not written
  const VoxelIndex three[3] = {{0, 30, 5}, {1, 30, 5}, {2, 30, 5}};
  EXPECT_EQ(EncodeRiskMap(Header(), three, risks, 3, 1, &m).code(), StatusCode::kBudgetExceeded);
  EXPECT_EQ(EncodeRiskMap(Header(), three, risks, 1, 2, &m).code(), StatusCode::kBudgetExceeded);
}

TEST(RiskMapCodec, LayoutBoundsAreTheIdlsBounds) {
  EXPECT_EQ(kRiskMapMaxChannelName, 31u);
  EXPECT_EQ(kRiskMapMaxFrameId, 63u);
  EXPECT_FALSE(CheckRiskMapLayout({}, "odom").ok());
  EXPECT_FALSE(CheckRiskMapLayout(std::vector<std::string>(19, "risk"), "odom").ok());
  EXPECT_FALSE(CheckRiskMapLayout({std::string(32, 'r')}, "odom").ok());
  EXPECT_FALSE(CheckRiskMapLayout({"risk"}, std::string(64, 'o')).ok());
  EXPECT_TRUE(CheckRiskMapLayout({std::string(31, 'r')}, std::string(63, 'o')).ok());
  RiskMap m;
  EXPECT_EQ(PlanRiskMapNames({}, "odom", &m).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.channel_count(), 0);
}

// Malformed input: each mutation of a valid message is refused with its reason.
TEST(RiskMapCodec, ValidationNamesTheFieldAtFault) {
  RiskMap valid = Planned(4, {"risk_a_0", "risk_a_1"});
  const VoxelIndex keys[2] = {{0, 30, 5}, {1, 31, 6}};
  const float risks[4] = {0.1f, 0.2f, 0.3f, 0.4f};
  ASSERT_TRUE(EncodeRiskMap(Header(), keys, risks, 2, 2, &valid).ok());
  struct Case {
    void (*mutate)(RiskMap&);
    std::size_t max_voxels, max_channels;
    RiskDecodeError error;
    const char* reason;
  };
  const Case cases[] = {
      {[](RiskMap& m) { m.stamp().nanosec(1000000000u); }, 4, 2, RiskDecodeError::kInvalidStamp,
       "nanosec 1000000000"},
      {[](RiskMap& m) { m.resolution_m(std::numeric_limits<float>::infinity()); }, 4, 2,
       RiskDecodeError::kInvalidResolution, "resolution_m inf"},
      {[](RiskMap&) {}, 4, 1, RiskDecodeError::kTooManyChannels, "planned for 1"},
      {[](RiskMap&) {}, 1, 2, RiskDecodeError::kOverBudget, "2 voxels, the map is planned for 1"},
      {[](RiskMap& m) { m.channel_names()[1] = "risk_a_0"; }, 4, 2, RiskDecodeError::kDuplicateName,
       "appears twice"},
      {[](RiskMap& m) { m.risk().pop_back(); }, 4, 2, RiskDecodeError::kRiskSizeMismatch,
       "risk has 3 bytes"},
      {[](RiskMap& m) { m.base_z(std::numeric_limits<float>::quiet_NaN()); }, 4, 2,
       RiskDecodeError::kInvalidBasePose, "all finite or all NaN"},
      {[](RiskMap& m) { m.origin_x(INT32_MAX); }, 4, 2, RiskDecodeError::kIndexOutOfRange,
       "voxel 0 index 2147483648 on axis 0"},
  };
  for (const Case& c : cases) {
    RiskMap m = valid;
    c.mutate(m);
    RiskDecodeError error = RiskDecodeError::kNone;
    const Status s = ValidateRiskMap(m, c.max_voxels, c.max_channels, &error);
    EXPECT_FALSE(s.ok()) << c.reason;
    EXPECT_EQ(error, c.error) << RiskDecodeErrorName(error) << ": " << s.message();
    EXPECT_NE(std::string(s.message()).find(c.reason), std::string::npos) << s.message();
  }
  RiskMap all_nan = valid;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  all_nan.base_x(nan);
  all_nan.base_y(nan);
  all_nan.base_z(nan);
  all_nan.base_yaw(nan);
  EXPECT_TRUE(ValidateRiskMap(all_nan, 4, 2, nullptr).ok());  // unknown base pose
}

}  // namespace
}  // namespace voxtrav::codecs

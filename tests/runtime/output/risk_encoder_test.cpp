// The risk encoders (runtime/include/voxtrav/runtime/output/risk_encoder.hpp): both message
// layouts from one frame, allocation-free writes, the native type's bounds.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "risk_frame_builder.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/runtime/output/risk_encoder.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::output {
namespace {

using postprocess::FrameBuilder;
using postprocess::kSec;

class RiskEncoderTest : public ::testing::Test {
 protected:
  void Plan(std::vector<std::string> names, std::size_t max_voxels = 4096) {
    ASSERT_TRUE(out_.Plan(names, "odom", max_voxels).ok());
    out_.PlanCloud(&cloud_);
    ASSERT_TRUE(out_.PlanRiskMap(&map_).ok());
  }
  RiskEncoder out_;
  sensor_msgs::msg::PointCloud2 cloud_;
  voxtrav_msgs::msg::RiskMap map_;
};

TEST_F(RiskEncoderTest, CloudAndNativeMapCarryTheSameVoxels) {
  Plan({"risk_orientation_0", "risk_orientation_1"});
  FrameBuilder fb(2);
  fb.Add(40, 40, 15, 0.0f);
  fb.Add(0, 79, 39, 1.0f);
  fb.frame.Risk(1, 1) = 0.5f;
  fb.frame.pose_ns = 1700000000LL * kSec + 123456789;
  fb.frame.yaw = 0.25;
  {
    test::AllocScope scope;
    ASSERT_TRUE(out_.WriteCloud(fb.frame, &cloud_).ok());
    ASSERT_TRUE(out_.WriteRiskMap(fb.frame, 7, &map_).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  ASSERT_EQ(cloud_.fields().size(), 5u);
  EXPECT_EQ(cloud_.fields()[4].name(), "risk_orientation_1");
  EXPECT_EQ(cloud_.point_step(), 20u);
  EXPECT_EQ(cloud_.width(), 2u);
  EXPECT_EQ(cloud_.header().frame_id(), "odom");
  EXPECT_EQ(cloud_.header().stamp().sec(), 1700000000);
  EXPECT_EQ(cloud_.header().stamp().nanosec(), 123456789u);
  float p[5];
  std::memcpy(p, cloud_.data().data() + 20, 20);
  EXPECT_FLOAT_EQ(p[0], -3.95f);  // (0 - 39.5) * 0.1
  EXPECT_FLOAT_EQ(p[1], 3.95f);
  EXPECT_FLOAT_EQ(p[2], 2.45f);   // (39 - 14.5) * 0.1
  EXPECT_FLOAT_EQ(p[3], 1.0f);
  EXPECT_FLOAT_EQ(p[4], 0.5f);

  EXPECT_EQ(map_.index(), 7u);
  EXPECT_EQ(std::string(map_.frame_id().c_str()), "odom");
  EXPECT_EQ(map_.channel_count(), 2);
  ASSERT_EQ(map_.channel_names().size(), 2u);
  EXPECT_EQ(std::string(map_.channel_names()[1].c_str()), "risk_orientation_1");
  EXPECT_EQ(map_.origin_x(), 0);
  EXPECT_EQ(map_.origin_z(), 5);  // floor(0.5 / 0.1)
  EXPECT_FLOAT_EQ(map_.base_yaw(), 0.25f);
  ASSERT_EQ(map_.voxels().size(), 2u);
  // Voxel 1 is map voxel (-40, 39, 24): relative to the origin (0, 0, 5).
  EXPECT_EQ(map_.voxels()[1].x(), -40);
  EXPECT_EQ(map_.voxels()[1].y(), 39);
  EXPECT_EQ(map_.voxels()[1].z(), 19);
  ASSERT_EQ(map_.risk().size(), 4u);
  EXPECT_EQ(map_.risk()[0], 0);
  EXPECT_EQ(map_.risk()[2], 255);
  EXPECT_EQ(map_.risk()[3], 128);  // round(0.5 * 255) = 127.5 -> 128 (ties to even: 128)
  EXPECT_EQ(map_.stamp().sec(), 1700000000);
}

TEST_F(RiskEncoderTest, FramesBeyondTheNativeBoundAreRefusedNotTruncated) {
  const std::size_t max_voxels = voxtrav_msgs::msg::RiskMap_Constants::MAX_VOXELS + 10;
  Plan({"risk"}, max_voxels);
  FrameBuilder fb(1, max_voxels);
  for (std::size_t n = 0; n < max_voxels; ++n) {
    fb.Add(static_cast<int>(n % 80), static_cast<int>((n / 80) % 80), static_cast<int>(n / 6400), 0.3f);
  }
  EXPECT_TRUE(out_.WriteCloud(fb.frame, &cloud_).ok());
  EXPECT_EQ(cloud_.width(), max_voxels);
  EXPECT_EQ(out_.WriteRiskMap(fb.frame, 0, &map_).code(), StatusCode::kBudgetExceeded);
}

TEST(RiskEncoderPlan, RefusesModelsTheNativeTypeCannotCarry) {
  RiskEncoder out;
  EXPECT_FALSE(out.Plan(std::vector<std::string>(19, "risk"), "odom", 100).ok());
  EXPECT_FALSE(out.Plan({std::string(32, 'r')}, "odom", 100).ok());
  EXPECT_FALSE(out.Plan({"risk"}, std::string(64, 'o'), 100).ok());
  EXPECT_TRUE(out.Plan({std::string(31, 'r')}, std::string(63, 'o'), 100).ok());
  EXPECT_TRUE(out.Plan(std::vector<std::string>(18, "risk"), "odom", 100).ok());
}

}  // namespace
}  // namespace voxtrav::output

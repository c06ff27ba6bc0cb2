// PackPointCloud2: the RoboSense XYZIRT layout, sizes, allocation-free re-packing, and a round trip
// through the runtime's CloudDecoder.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>

#include "alloc_counter.hpp"
#include "voxtrav/runtime/input/cloud_decoder.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/pointcloud2.hpp"

namespace voxtrav::sim {
namespace {

// One demo sweep (front sensor, moving robot): many returns and many no-return (sky) points.
class PackTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sweep_ = new SweepOutput();
    Scene scene;
    ASSERT_TRUE(MakeDemoScene(&scene).ok());
    Trajectory traj;
    ASSERT_TRUE(Trajectory::Create(DemoPath(), *scene.ground(), TrajectoryConfig{}, &traj).ok());
    const LidarMount mount = FrontLidarMount();
    ASSERT_TRUE(sweep_->Allocate(mount.pattern).ok());
    ASSERT_TRUE(SimulateSweep(scene, traj, mount, 1234.5678, 3, sweep_).ok());
  }
  static void TearDownTestSuite() { delete sweep_; }
  static SweepOutput* sweep_;
};
SweepOutput* PackTest::sweep_ = nullptr;

using sim_pipeline_pointcloud2 = PackTest;

template <typename T>
T Read(const std::vector<std::uint8_t>& data, std::size_t at) {
  T v;
  std::memcpy(&v, data.data() + at, sizeof(T));
  return v;
}

TEST_F(sim_pipeline_pointcloud2, LayoutAndSizes) {
  const SweepOutput& sw = *sweep_;
  ASSERT_GT(sw.returns, 1000u);
  ASSERT_LT(sw.returns, sw.points.size());
  sensor_msgs::msg::PointCloud2 msg;
  ASSERT_TRUE(PackPointCloud2(sw, "lidar_front", msg).ok());
  EXPECT_EQ(msg.header().frame_id(), "lidar_front");
  EXPECT_EQ(msg.header().stamp().sec(), 1234);
  EXPECT_NEAR(msg.header().stamp().nanosec(), 567800000u, 1u);
  EXPECT_EQ(msg.height(), 32u);
  EXPECT_EQ(msg.width(), 900u);
  EXPECT_EQ(msg.point_step(), 32u);
  EXPECT_EQ(msg.row_step(), 32u * 900u);
  EXPECT_EQ(msg.data().size(), 32u * 900u * 32u);
  EXPECT_FALSE(msg.is_bigendian());
  EXPECT_FALSE(msg.is_dense());
  struct Expected {
    const char* name;
    std::uint32_t offset;
    std::uint8_t datatype;
  };
  const Expected fields[] = {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}, {"intensity", 16, 7},
                             {"ring", 20, 4}, {"timestamp", 24, 8}};
  ASSERT_EQ(msg.fields().size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(msg.fields()[i].name(), fields[i].name);
    EXPECT_EQ(msg.fields()[i].offset(), fields[i].offset);
    EXPECT_EQ(msg.fields()[i].datatype(), fields[i].datatype);
    EXPECT_EQ(msg.fields()[i].count(), 1u);
  }
  EXPECT_EQ(kXyzirtOffsetTimestamp, 24u);
  // Every point's bytes, padding zero.
  for (int ring = 0; ring < 32; ++ring) {
    for (int k = 0; k < 900; ++k) {
      const std::size_t at = static_cast<std::size_t>(ring) * msg.row_step() +
                             static_cast<std::size_t>(k) * msg.point_step();
      const LidarPoint& p = sw.at(ring, k);
      const float x = Read<float>(msg.data(), at + 0);
      if (std::isnan(p.x)) {
        EXPECT_TRUE(std::isnan(x));
      } else {
        EXPECT_EQ(x, p.x);
      }
      if (!std::isnan(p.x)) {
        EXPECT_EQ(Read<float>(msg.data(), at + 4), p.y);
        EXPECT_EQ(Read<float>(msg.data(), at + 8), p.z);
      }
      EXPECT_EQ(Read<std::uint32_t>(msg.data(), at + 12), 0u);
      EXPECT_EQ(Read<float>(msg.data(), at + 16), p.intensity);
      EXPECT_EQ(Read<std::uint16_t>(msg.data(), at + 20), ring);
      EXPECT_EQ(Read<std::uint16_t>(msg.data(), at + 22), 0u);
      EXPECT_EQ(Read<double>(msg.data(), at + 24), p.timestamp);
      if (HasFailure()) return;
    }
  }
}

TEST_F(sim_pipeline_pointcloud2, RoundTripThroughCloudDecoder) {
  const SweepOutput& sw = *sweep_;
  sensor_msgs::msg::PointCloud2 msg;
  ASSERT_TRUE(PackPointCloud2(sw, "lidar_front", msg).ok());
  input::CloudDecoderConfig cfg;
  cfg.max_points = sw.points.size();
  std::unique_ptr<input::CloudDecoder> decoder;
  ASSERT_TRUE(input::CloudDecoder::Create(cfg, &decoder).ok());
  input::PointBuffer buffer;
  ASSERT_TRUE(decoder->PlanBuffer(&buffer).ok());
  const Status st = decoder->Decode(msg, &buffer);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(buffer.time_form(), input::TimeForm::kAbsoluteSeconds);
  EXPECT_EQ(buffer.frame_id(), "lidar_front");
  EXPECT_EQ(buffer.height(), 32u);
  EXPECT_EQ(buffer.width(), 900u);
  EXPECT_EQ(buffer.size(), sw.returns);
  EXPECT_EQ(buffer.non_finite(), sw.points.size() - sw.returns);
  EXPECT_EQ(buffer.stamp_ns(), 1234567800000LL);
  // Kept points in row-major order, with x, y, z, intensity and the per-point absolute time.
  std::size_t j = 0;
  for (const LidarPoint& p : sw.points) {
    if (std::isnan(p.x)) continue;
    ASSERT_LT(j, buffer.size());
    const input::Point& q = buffer[j++];
    EXPECT_EQ(q.x, p.x);
    EXPECT_EQ(q.y, p.y);
    EXPECT_EQ(q.z, p.z);
    EXPECT_EQ(q.intensity, p.intensity);
    EXPECT_NEAR(static_cast<double>(q.t_ns), p.timestamp * 1e9, 1.0);
    if (HasFailure()) return;
  }
  EXPECT_EQ(j, buffer.size());
  std::int64_t min_t = buffer[0].t_ns;
  for (const input::Point& q : buffer) min_t = std::min(min_t, q.t_ns);
  EXPECT_EQ(buffer.min_time_ns(), min_t);
  EXPECT_GE(min_t, buffer.stamp_ns());
  EXPECT_NEAR(static_cast<double>(buffer.max_time_ns() - buffer.stamp_ns()), 0.1e9,
              0.1e9 / 900 + 1);
}

TEST_F(sim_pipeline_pointcloud2, RepackDoesNotAllocate) {
  const SweepOutput& sw = *sweep_;
  sensor_msgs::msg::PointCloud2 msg;
  ASSERT_TRUE(PackPointCloud2(sw, "lidar_front_long_name", msg).ok());
  voxtrav::test::AllocScope scope;
  ASSERT_TRUE(PackPointCloud2(sw, "lidar_front_long_name", msg).ok());
  ASSERT_TRUE(PackPointCloud2(sw, "lidar_back", msg).ok());  // shorter frame id: no allocation
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(msg.header().frame_id(), "lidar_back");
}

TEST_F(sim_pipeline_pointcloud2, RejectsBadSweeps) {
  sensor_msgs::msg::PointCloud2 msg;
  SweepOutput empty;
  EXPECT_EQ(PackPointCloud2(empty, "f", msg).code(), StatusCode::kInvalidArgument);
  SweepOutput copy = *sweep_;
  copy.t_start = -1.0;
  EXPECT_EQ(PackPointCloud2(copy, "f", msg).code(), StatusCode::kInvalidArgument);
  copy.t_start = NAN;
  EXPECT_EQ(PackPointCloud2(copy, "f", msg).code(), StatusCode::kInvalidArgument);
  copy = *sweep_;
  copy.points.pop_back();
  EXPECT_EQ(PackPointCloud2(copy, "f", msg).code(), StatusCode::kInvalidArgument);
  // A stamp just below a whole second rounds up cleanly.
  copy = *sweep_;
  copy.t_start = 7.9999999999;
  ASSERT_TRUE(PackPointCloud2(copy, "f", msg).ok());
  EXPECT_EQ(msg.header().stamp().sec(), 8);
  EXPECT_EQ(msg.header().stamp().nanosec(), 0u);
}

}  // namespace
}  // namespace voxtrav::sim

// Tests of runtime/src/input/scan_assembly: deskew puts every point at its world position with its
// own origin (and without deskew the same cloud would smear), points without a pose or too close
// are dropped and counted; sweep assembly merges both sensors of one sweep once the poses cover it,
// times out a silent sensor, keeps a sensor a sweep ahead apart, ends its pose wait, and without TF
// rejects a cloud in another frame. Synthetic clouds and poses (synthetic_sweep.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "synthetic_sweep.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"

namespace {

using voxtrav::test::InsertPose;
using voxtrav::test::kMs;
using voxtrav::test::kT0;
using voxtrav::test::MakeCloud;
using voxtrav::test::SweepPoints;
using voxtrav::test::TestConfig;
using voxtrav::test::TrueOdomBase;
using voxtrav::test::WorldPoint;

using voxtrav::input::PoseBuffer;
using voxtrav::input::Scan;
using voxtrav::input::SweepAssembler;
using voxtrav::pipeline::PipelineConfig;

TEST(DeskewTest, EveryPointLandsOnItsWorldPositionWithItsOwnOrigin) {
  PipelineConfig cfg = TestConfig();
  cfg.sensors.resize(1);
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg.Sweep()).ok());
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(64).ok());
  for (int k = 0; k <= 4; ++k) InsertPose(&poses, kT0 + k * 50 * kMs);
  const Eigen::Isometry3d T_bs = cfg.sensors[0].T_base_sensor();
  // 900 points over 100 ms, as one sweep; the base moves 0.1 m and turns 0.05 rad meanwhile.
  const std::vector<WorldPoint> pts = SweepPoints(kT0 + 50 * kMs, 900, 111111, 0.0);
  const auto msg = MakeCloud("lidar_front", kT0 + 50 * kMs, T_bs, pts);
  ASSERT_TRUE(as.Offer(0, msg, 0).ok());
  voxtrav::input::Scan scan;
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  ASSERT_TRUE(as.TryAssemble(1, poses, &scan));
  ASSERT_EQ(scan.count, pts.size());
  double worst_end = 0.0, worst_origin = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto& r = scan.rays[i];
    const Eigen::Vector3d o = (TrueOdomBase(pts[i].t_ns) * T_bs).translation();
    worst_end = std::max(worst_end, (Eigen::Vector3d(r.ex, r.ey, r.ez) - pts[i].p_odom).norm());
    worst_origin = std::max(worst_origin, (Eigen::Vector3d(r.ox, r.oy, r.oz) - o).norm());
  }
  EXPECT_LT(worst_end, 1e-5);  // float32 cloud coordinates
  EXPECT_LT(worst_origin, 1e-5);
  // The window pose is the newest pose in the buffer.
  EXPECT_EQ(scan.pose_ns, kT0 + 200 * kMs);
  EXPECT_NEAR(scan.p_odom_base.x(), 0.2, 1e-12);
  EXPECT_NEAR(scan.yaw, 0.1, 1e-9);
}

TEST(DeskewTest, WithoutDeskewTheSameCloudWouldBeSmeared) {
  // Guards the test above: a single pose for the whole sweep misplaces points by centimetres.
  const Eigen::Isometry3d T_bs = PipelineConfig::Defaults().sensors[0].T_base_sensor();
  const std::vector<WorldPoint> pts = SweepPoints(kT0, 900, 111111, 0.0);
  double worst = 0.0;
  for (const auto& p : pts) {
    const Eigen::Vector3d seen = (TrueOdomBase(p.t_ns) * T_bs).inverse() * p.p_odom;
    worst = std::max(worst, ((TrueOdomBase(kT0) * T_bs) * seen - p.p_odom).norm());
  }
  EXPECT_GT(worst, 0.05);
}

TEST(DeskewTest, DropsPointsWithoutPoseAndTooCloseAndCountsThem) {
  PipelineConfig cfg = TestConfig();
  cfg.sensors.resize(1);
  cfg.pose_wait_ms = 10.0;
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg.Sweep()).ok());
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(16).ok());
  InsertPose(&poses, kT0 + 50 * kMs);
  InsertPose(&poses, kT0 + 100 * kMs);
  const Eigen::Isometry3d T_bs = cfg.sensors[0].T_base_sensor();
  std::vector<WorldPoint> pts = SweepPoints(kT0, 100, kMs, 0.0);  // t in [0, 99] ms
  // One point 0.1 m from the sensor at t = 80 ms.
  const std::int64_t t_close = kT0 + 80 * kMs;
  pts[80].p_odom = (TrueOdomBase(t_close) * T_bs) * Eigen::Vector3d(0.1, 0.0, 0.0);
  const auto msg = MakeCloud("lidar_front", kT0, T_bs, pts);
  ASSERT_TRUE(as.Offer(0, msg, 0).ok());
  voxtrav::input::Scan scan;
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  ASSERT_TRUE(as.TryAssemble(20 * kMs, poses, &scan));
  EXPECT_EQ(as.counters().points_no_pose.load(), 50u);  // t < 50 ms
  EXPECT_EQ(as.counters().points_too_close.load(), 1u);
  EXPECT_EQ(scan.count, 49u);
  EXPECT_EQ(as.counters().points_kept.load(), 49u);
}

class AssemblyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cfg_ = TestConfig();
    ASSERT_TRUE(as_.Plan(cfg_.Sweep()).ok());
    ASSERT_TRUE(poses_.Plan(64).ok());
    ASSERT_TRUE(scan_.Plan(as_.max_rays()).ok());
  }
  sensor_msgs::msg::PointCloud2 Cloud(std::size_t s, std::int64_t stamp, int n = 200) {
    return MakeCloud(cfg_.sensors[s].frame_id, stamp, cfg_.sensors[s].T_base_sensor(),
                     SweepPoints(stamp, n, 99 * kMs / n, 0.3 * static_cast<double>(s)));
  }
  PipelineConfig cfg_;
  voxtrav::input::SweepAssembler as_;
  PoseBuffer poses_;
  voxtrav::input::Scan scan_;
};

TEST_F(AssemblyTest, MergesBothSensorsOfOneSweepOnceThePosesCoverIt) {
  InsertPose(&poses_, kT0);
  const auto front = Cloud(0, kT0 + 100 * kMs);
  const auto back = Cloud(1, kT0 + 100 * kMs + 2 * kMs);  // 2 ms apart: same sweep
  const std::int64_t rx = 1000 * kMs;
  ASSERT_TRUE(as_.Offer(0, front, rx).ok());
  EXPECT_FALSE(as_.TryAssemble(rx + kMs, poses_, &scan_)) << "waits for the back sensor";
  ASSERT_TRUE(as_.Offer(1, back, rx + kMs).ok());
  EXPECT_FALSE(as_.TryAssemble(rx + 2 * kMs, poses_, &scan_)) << "waits for a pose after the sweep";
  InsertPose(&poses_, kT0 + 100 * kMs);
  InsertPose(&poses_, kT0 + 200 * kMs + 5 * kMs);
  ASSERT_TRUE(as_.TryAssemble(rx + 3 * kMs, poses_, &scan_));
  EXPECT_EQ(scan_.sensor_mask, 3u);
  EXPECT_EQ(scan_.count, 400u);
  EXPECT_EQ(scan_.stamp_ns, kT0 + 100 * kMs);
  EXPECT_EQ(scan_.first_receive_ns, rx);
  EXPECT_EQ(as_.counters().sweeps.load(), 1u);
  EXPECT_EQ(as_.counters().incomplete_sweeps.load(), 0u);
  EXPECT_FALSE(as_.pending(0));
  EXPECT_FALSE(as_.pending(1));
  EXPECT_FALSE(as_.TryAssemble(rx + 4 * kMs, poses_, &scan_));
}

TEST_F(AssemblyTest, SilentSensorGivesAnIncompleteSweepAfterTheTimeout) {
  InsertPose(&poses_, kT0);
  InsertPose(&poses_, kT0 + 200 * kMs);
  const std::int64_t rx = 1000 * kMs;
  ASSERT_TRUE(as_.Offer(0, Cloud(0, kT0 + 100 * kMs), rx).ok());
  EXPECT_FALSE(as_.TryAssemble(rx + 149 * kMs, poses_, &scan_));
  ASSERT_TRUE(as_.TryAssemble(rx + 150 * kMs, poses_, &scan_));
  EXPECT_EQ(scan_.sensor_mask, 1u);
  EXPECT_EQ(scan_.count, 200u);
  EXPECT_EQ(as_.counters().incomplete_sweeps.load(), 1u);
}

TEST_F(AssemblyTest, ASensorAheadByASweepDoesNotJoinTheEarlierOne) {
  InsertPose(&poses_, kT0);
  InsertPose(&poses_, kT0 + 300 * kMs);
  const std::int64_t rx = 1000 * kMs;
  ASSERT_TRUE(as_.Offer(0, Cloud(0, kT0 + 100 * kMs), rx).ok());
  ASSERT_TRUE(as_.Offer(1, Cloud(1, kT0 + 200 * kMs), rx).ok());
  // Both sensors settled: the earlier sweep goes out without the back sensor, at once.
  ASSERT_TRUE(as_.TryAssemble(rx, poses_, &scan_));
  EXPECT_EQ(scan_.sensor_mask, 1u);
  EXPECT_TRUE(as_.pending(1));
}

TEST_F(AssemblyTest, PoseWaitEndsAndPointsWithoutPoseAreDropped) {
  InsertPose(&poses_, kT0);
  InsertPose(&poses_, kT0 + 150 * kMs);  // covers half of the sweep [100, 199] ms
  const std::int64_t rx = 1000 * kMs;
  ASSERT_TRUE(as_.Offer(0, Cloud(0, kT0 + 100 * kMs), rx).ok());
  ASSERT_TRUE(as_.Offer(1, Cloud(1, kT0 + 100 * kMs), rx).ok());
  EXPECT_FALSE(as_.TryAssemble(rx + 149 * kMs, poses_, &scan_));
  ASSERT_TRUE(as_.TryAssemble(rx + 150 * kMs, poses_, &scan_));
  EXPECT_GT(as_.counters().points_no_pose.load(), 150u);
  EXPECT_LT(scan_.count, 250u);
}

TEST_F(AssemblyTest, CloudInAnotherFrameIsRejectedAndCountedWithoutTf) {
  cfg_.tf.enabled = false;  // with TF the frame is resolved at assembly (scan_assembly_tf_test.cpp)
  ASSERT_TRUE(as_.Plan(cfg_.Sweep()).ok());
  auto msg = Cloud(0, kT0);
  msg.header().frame_id("lidar_back");
  const voxtrav::Status s = as_.Offer(0, msg, 0);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("expected 'lidar_front'"), std::string::npos);
  EXPECT_FALSE(as_.pending(0));
  EXPECT_EQ(as_.counters().frame_mismatch[0].load(), 1u);
  msg.point_step(3);  // malformed: counted by the decoder with its reason
  EXPECT_FALSE(as_.Offer(0, msg, 0).ok());
  EXPECT_EQ(as_.decoder(0).counters().TotalRejected(), 1u);
}

}  // namespace

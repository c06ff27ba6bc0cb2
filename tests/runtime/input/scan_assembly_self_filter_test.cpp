// The robot URDF in scan assembly: extrinsics resolved from the URDF (and the single source of
// them, SweepAssembler::T_base_sensor), and the self filter: a sweep whose points include hits on
// the robot's own trunk box plus ground points loses exactly the trunk points (counted in
// AssemblyCounters::points_self_filtered), keeps the ground points at their world positions, and
// assembling with the filter active does not allocate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "synthetic_sweep.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "temp_path.hpp"

namespace {

using voxtrav::test::InsertPose;
using voxtrav::test::kMs;
using voxtrav::test::kT0;
using voxtrav::test::MakeCloud;
using voxtrav::test::TrueOdomBase;
using voxtrav::test::WorldPoint;

using voxtrav::input::PoseBuffer;
using voxtrav::input::ExtrinsicSource;
using voxtrav::pipeline::PipelineConfig;
using voxtrav::input::Scan;
using voxtrav::input::SweepAssembler;


// A robot whose trunk is a 0.6 x 0.3 x 0.2 m box centred on base, with a LiDAR on a fixed joint
// above its front (origin (0.3, 0, 0.4), rpy (0, 0.3, 3.0)), a second one on the rear through a
// fixed mount link, and a leg camera on a revolute joint.
constexpr const char* kUrdf = R"(<?xml version="1.0"?>
<robot name="box_robot">
  <link name="base">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.6 0.3 0.2"/></geometry>
    </collision>
  </link>
  <joint name="base_to_lidar_front" type="fixed">
    <parent link="base"/><child link="lidar_front"/>
    <origin xyz="0.3 0 0.4" rpy="0 0.3 3.0"/>
  </joint>
  <link name="lidar_front"/>
  <joint name="base_to_rear_mount" type="fixed">
    <parent link="base"/><child link="rear_mount"/>
    <origin xyz="-0.3 0 0.1" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="rear_mount"/>
  <joint name="rear_mount_to_lidar_back" type="fixed">
    <parent link="rear_mount"/><child link="lidar_back"/>
    <origin xyz="0.05 0 0.3" rpy="0 0 0"/>
  </joint>
  <link name="lidar_back"/>
  <joint name="hip" type="revolute">
    <parent link="base"/><child link="leg"/>
    <origin xyz="0.3 0.2 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
  <link name="leg"/>
</robot>
)";

// By hand from the URDF above: rpy -> Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Isometry3d HandFront() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.3, 0.0, 0.4);
  return T;
}
Eigen::Isometry3d HandBack() {
  // rear_mount at (-0.3, 0, 0.1) turned 180 deg; lidar 0.05 m along the mount's x (= base -x).
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.35, 0.0, 0.4);
  return T;
}





// n points over 90 ms from t0: every third on the trunk box (top face z = 0.1 and the front
// face x = 0.3 in the base frame, also within the 3 cm padding), the rest on the ground (odom
// z = 0.02) 1 - 3.5 m around the base, plus a few just outside the padded box (kept).
std::vector<WorldPoint> SweepPoints(std::int64_t t0, int n, double phase) {
  std::vector<WorldPoint> pts;
  const std::int64_t dt = 90 * kMs / n;
  for (int i = 0; i < n; ++i) {
    const std::int64_t t = t0 + dt * i;
    const Eigen::Isometry3d T_odom_base = TrueOdomBase(t);
    const double a = phase + 2.0 * M_PI * i / n;
    const double f = ((i * 7) % 13) / 13.0;  // 0 .. 1
    if (i % 3 == 0) {
      Eigen::Vector3d p_base;
      switch ((i / 3) % 4) {
        case 0: p_base = Eigen::Vector3d(-0.28 + 0.56 * f, 0.14 * std::sin(a), 0.1); break;
        case 1: p_base = Eigen::Vector3d(-0.28 + 0.56 * f, 0.1 * std::cos(a), 0.125); break;
        case 2: p_base = Eigen::Vector3d(0.3, 0.14 * std::sin(a), -0.09 + 0.18 * f); break;
        default: p_base = Eigen::Vector3d(0.32, 0.1 * std::sin(a), 0.05 * std::cos(a)); break;
      }
      pts.push_back({T_odom_base * p_base, t, true});
    } else if (i % 17 == 1) {
      // Just outside the padded trunk (0.3 + 0.03 = 0.33 in x; 0.1 + 0.03 = 0.13 in z): kept.
      const Eigen::Vector3d p_base =
          (i % 2) ? Eigen::Vector3d(0.345, 0.0, 0.0) : Eigen::Vector3d(0.0, 0.05, 0.145);
      pts.push_back({T_odom_base * p_base, t, false});
    } else {
      const double r = 1.0 + 2.5 * f;
      const Eigen::Vector3d c = T_odom_base.translation();
      pts.push_back({Eigen::Vector3d(c.x() + r * std::cos(a), c.y() + r * std::sin(a), 0.02), t,
                     false});
    }
  }
  return pts;
}

class SelfFilterAssemblyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    urdf_path_ = voxtrav::test::TempPath("voxtrav_self_filter_box_robot.urdf");
    std::ofstream(urdf_path_) << kUrdf;
    cfg_ = PipelineConfig::Defaults();
    for (auto& s : cfg_.sensors) {
      s.max_points = 4096;
      s.extrinsic_from_config = false;  // both from the URDF links lidar_front / lidar_back
      s.translation = Eigen::Vector3d(9, 9, 9);  // ignored
    }
    cfg_.robot.urdf_path = urdf_path_;
    cfg_.robot.self_filter = true;
    cfg_.robot.self_filter_padding_m = 0.03;
    ASSERT_EQ(cfg_.sensors[0].frame_id, "lidar_front");
    ASSERT_EQ(cfg_.sensors[1].frame_id, "lidar_back");
  }
  void TearDown() override { std::remove(urdf_path_.c_str()); }

  std::string urdf_path_;
  PipelineConfig cfg_;
};

TEST_F(SelfFilterAssemblyTest, ExtrinsicsFromTheUrdfEqualTheHandComputedOnes) {
  voxtrav::input::SweepAssembler as;
  const voxtrav::Status s = as.Plan(cfg_.Sweep());
  ASSERT_TRUE(s.ok()) << s.message();
  const Eigen::Isometry3d hand[2] = {HandFront(), HandBack()};
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(as.T_base_sensor(i).isApprox(hand[i], 1e-12))
        << i << "\n" << as.T_base_sensor(i).matrix() << "\nvs\n" << hand[i].matrix();
    EXPECT_EQ(as.extrinsic(i).source, voxtrav::input::ExtrinsicSource::kUrdf);
    // sensor(i) carries the resolved value too.
    EXPECT_TRUE(as.sensor(i).T_base_sensor().isApprox(hand[i], 1e-9));
  }
  EXPECT_TRUE(as.self_filter_active());
  EXPECT_EQ(as.self_filter().size(), 1u);
}

// A ROS robot's frames.base is base_link; the URDF's base link is `base`: an alias finds it.
TEST_F(SelfFilterAssemblyTest, TheUrdfBaseIsFoundUnderAnAlias) {
  cfg_.base_frame = "base_link";  // default aliases: base, base_link -> in effect: base
  voxtrav::input::SweepAssembler as;
  const voxtrav::Status s = as.Plan(cfg_.Sweep());
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(as.T_base_sensor(0).isApprox(HandFront(), 1e-12));
  EXPECT_EQ(as.extrinsic(0).source, voxtrav::input::ExtrinsicSource::kUrdf);
  EXPECT_TRUE(as.self_filter_active());
  cfg_.base_aliases.clear();
  const voxtrav::Status refused = as.Plan(cfg_.Sweep());
  EXPECT_EQ(refused.code(), voxtrav::StatusCode::kNotFound);
  EXPECT_NE(std::string(refused.message()).find("no link 'base_link'"), std::string::npos)
      << refused.message();
}

TEST_F(SelfFilterAssemblyTest, AConfigExtrinsicIsKeptAndComparedWithTheUrdf) {
  cfg_.sensors[0].extrinsic_from_config = true;
  cfg_.sensors[0].translation = HandFront().translation() + Eigen::Vector3d(0.0, 0.004, 0.0);
  cfg_.sensors[0].rotation = Eigen::Quaterniond(HandFront().linear());
  cfg_.sensors[1].extrinsic_from_config = true;
  cfg_.sensors[1].translation = HandBack().translation();
  cfg_.sensors[1].rotation = Eigen::Quaterniond(HandBack().linear());
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg_.Sweep()).ok());
  EXPECT_EQ(as.extrinsic(0).source, voxtrav::input::ExtrinsicSource::kConfig);
  EXPECT_TRUE(as.T_base_sensor(0).isApprox(cfg_.sensors[0].T_base_sensor(), 1e-12));
  EXPECT_TRUE(as.extrinsic(0).urdf_has_link);
  EXPECT_NEAR(as.extrinsic(0).urdf_difference_m, 0.004, 1e-9);
  EXPECT_TRUE(as.extrinsic(0).DiffersFromUrdf());
  EXPECT_FALSE(as.extrinsic(1).DiffersFromUrdf());
  EXPECT_LT(as.extrinsic(1).urdf_difference_deg, 1e-6);
}

TEST_F(SelfFilterAssemblyTest, PlanFailsForASensorOnAMovingOrMissingLink) {
  cfg_.sensors[1].frame_id = "leg";
  voxtrav::input::SweepAssembler as;
  voxtrav::Status s = as.Plan(cfg_.Sweep());
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("sensor back"), std::string::npos) << s.message();
  EXPECT_NE(std::string(s.message()).find("joint 'hip'"), std::string::npos) << s.message();
  cfg_.sensors[1].frame_id = "lidar_rear";
  // Not a URDF link: with TF the extrinsic is left to /tf_static ...
  ASSERT_TRUE(as.Plan(cfg_.Sweep()).ok());
  EXPECT_EQ(as.extrinsic(1).source, voxtrav::input::ExtrinsicSource::kTfStatic);
  EXPECT_FALSE(as.extrinsic(1).known);
  // ... without TF it is an error naming the link.
  cfg_.tf.enabled = false;
  s = as.Plan(cfg_.Sweep());
  EXPECT_EQ(s.code(), voxtrav::StatusCode::kNotFound) << s.message();
  EXPECT_NE(std::string(s.message()).find("'lidar_rear'"), std::string::npos) << s.message();
  cfg_.robot.urdf_path = voxtrav::test::TempPath("voxtrav_no_such_robot.urdf");
  s = as.Plan(cfg_.Sweep());
  EXPECT_NE(std::string(s.message()).find("robot.urdf"), std::string::npos) << s.message();
  EXPECT_NE(std::string(s.message()).find("voxtrav_no_such_robot.urdf"), std::string::npos);
}

// Runs one two-sensor sweep; returns the points offered and fills *scan.
struct SweepResult {
  std::size_t trunk = 0, kept_expected = 0;
  std::vector<WorldPoint> kept_points;  // in ray order
};

SweepResult RunSweep(voxtrav::input::SweepAssembler* as, PoseBuffer* poses, voxtrav::input::Scan* scan, int n) {
  SweepResult r;
  const Eigen::Isometry3d hand[2] = {HandFront(), HandBack()};
  const std::int64_t stamp = kT0 + 100 * kMs;
  for (std::size_t s = 0; s < 2; ++s) {
    const std::vector<WorldPoint> pts = SweepPoints(stamp, n, 0.7 * static_cast<double>(s));
    for (const WorldPoint& p : pts) {
      if (p.trunk) {
        ++r.trunk;
      } else {
        r.kept_points.push_back(p);
      }
    }
    const auto msg = MakeCloud(s == 0 ? "lidar_front" : "lidar_back", stamp, hand[s], pts);
    EXPECT_TRUE(as->Offer(s, msg, 0).ok());
  }
  r.kept_expected = r.kept_points.size();
  InsertPose(poses, kT0);
  InsertPose(poses, kT0 + 300 * kMs);
  EXPECT_TRUE(as->TryAssemble(kMs, *poses, scan));
  return r;
}

TEST_F(SelfFilterAssemblyTest, TrunkHitsAreRemovedAndCountedGroundPointsKept) {
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg_.Sweep()).ok());
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(64).ok());
  voxtrav::input::Scan scan;
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  const SweepResult r = RunSweep(&as, &poses, &scan, 900);
  ASSERT_EQ(r.trunk, 600u);
  EXPECT_EQ(as.counters().points_self_filtered.load(), r.trunk);
  EXPECT_EQ(as.counters().points_too_close.load(), 0u);
  EXPECT_EQ(as.counters().points_no_pose.load(), 0u);
  ASSERT_EQ(scan.count, r.kept_expected);
  EXPECT_EQ(as.counters().points_kept.load(), r.kept_expected);
  // Every kept ray ends on its world point: the URDF extrinsics are the true mounts.
  double worst = 0.0;
  for (std::size_t i = 0; i < scan.count; ++i) {
    const auto& ray = scan.rays[i];
    worst = std::max(worst, (Eigen::Vector3d(ray.ex, ray.ey, ray.ez) - r.kept_points[i].p_odom).norm());
  }
  EXPECT_LT(worst, 1e-5);
}

TEST_F(SelfFilterAssemblyTest, WithTheFilterOffTrunkHitsStay) {
  cfg_.robot.self_filter = false;
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg_.Sweep()).ok());
  EXPECT_FALSE(as.self_filter_active());
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(64).ok());
  voxtrav::input::Scan scan;
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  const SweepResult r = RunSweep(&as, &poses, &scan, 900);
  EXPECT_EQ(as.counters().points_self_filtered.load(), 0u);
  EXPECT_EQ(scan.count, r.kept_expected + r.trunk);
}

TEST_F(SelfFilterAssemblyTest, AssemblyWithTheFilterActiveDoesNotAllocate) {
  voxtrav::input::SweepAssembler as;
  ASSERT_TRUE(as.Plan(cfg_.Sweep()).ok());
  ASSERT_TRUE(as.self_filter_active());
  PoseBuffer poses;
  ASSERT_TRUE(poses.Plan(1024).ok());
  voxtrav::input::Scan scan;
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  constexpr int kWarmup = 3, kSweeps = 50;
  constexpr std::int64_t kPeriod = 100 * kMs;
  const Eigen::Isometry3d hand[2] = {HandFront(), HandBack()};
  std::vector<sensor_msgs::msg::PointCloud2> clouds;
  std::size_t trunk_per_sweep = 0;
  for (int k = 0; k < kWarmup + kSweeps; ++k) {
    const std::int64_t stamp = kT0 + k * kPeriod;
    for (std::size_t s = 0; s < 2; ++s) {
      const auto pts = SweepPoints(stamp, 3000, 0.2 * k + static_cast<double>(s));
      if (k == 0) {
        for (const auto& p : pts) trunk_per_sweep += p.trunk ? 1 : 0;
      }
      clouds.push_back(MakeCloud(s == 0 ? "lidar_front" : "lidar_back", stamp, hand[s], pts));
    }
  }
  InsertPose(&poses, kT0);
  std::uint64_t assembled = 0;
  auto run_sweep = [&](int k) {
    const std::int64_t end = kT0 + (k + 1) * kPeriod;
    const std::int64_t now = 1000 * kMs + end;
    for (std::size_t s = 0; s < 2; ++s) {
      if (!as.Offer(s, clouds[static_cast<std::size_t>(2 * k) + s], now).ok()) return;
    }
    const Eigen::Isometry3d T = TrueOdomBase(end);
    if (!poses.Insert(end, T.translation(), Eigen::Quaterniond(T.rotation())).ok()) return;
    if (as.TryAssemble(now, poses, &scan)) ++assembled;
  };
  for (int k = 0; k < kWarmup; ++k) run_sweep(k);
  const std::uint64_t filtered_before = as.counters().points_self_filtered.load();
  assembled = 0;
  std::uint64_t allocations = 0;
  {
    voxtrav::test::AllocScope scope;
    for (int k = kWarmup; k < kWarmup + kSweeps; ++k) run_sweep(k);
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(assembled, static_cast<std::uint64_t>(kSweeps));
  EXPECT_EQ(as.counters().points_self_filtered.load() - filtered_before,
            static_cast<std::uint64_t>(kSweeps) * trunk_per_sweep);
}

}  // namespace

// Scan assembly with the TF tree (pipeline/scan_assembly.hpp, input/transform_buffer.hpp):
// T_base_sensor taken from /tf_static gives the YAML extrinsic's rays bit for bit (and waits, then
// drops and counts, while /tf_static has not arrived), clouds already in odom are not deskewed,
// clouds in a base alias, a mount link, a frame on a moving /tf link or a frame beyond odom (map)
// land on their world points with the sensor's own origins, an unknown frame is dropped and
// counted after the pose wait, and assembling with TF does not allocate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "alloc_counter.hpp"
#include "synthetic_sweep.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/input/transform_buffer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"

namespace {

using voxtrav::input::LinkKind;
using voxtrav::input::PoseBuffer;
using voxtrav::input::TransformBuffer;
using voxtrav::input::ExtrinsicSource;
using voxtrav::pipeline::PipelineConfig;
using voxtrav::input::Scan;
using voxtrav::input::SweepAssembler;
using voxtrav::test::InsertPose;
using voxtrav::test::kMs;
using voxtrav::test::kT0;
using voxtrav::test::MakeCloud;
using voxtrav::test::TrueOdomBase;
using voxtrav::test::WorldPoint;

Eigen::Isometry3d Identity(std::int64_t) { return Eigen::Isometry3d::Identity(); }

// Ground and wall points around the base during one 100 ms sweep.
std::vector<WorldPoint> Points(std::int64_t t0, int n) {
  std::vector<WorldPoint> pts;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    const std::int64_t t = t0 + (99 * kMs / n) * i;
    const double bx = TrueOdomBase(t).translation().x();
    const double r = 1.5 + 2.0 * ((i * 7) % 13) / 13.0;
    pts.push_back(i % 3 == 0 ? WorldPoint{Eigen::Vector3d(bx + 3.0, r * std::sin(a), 0.3), t}
                             : WorldPoint{Eigen::Vector3d(bx + r * std::cos(a), r * std::sin(a),
                                                          0.02),
                                          t});
  }
  return pts;
}

// The spinner's rotation about base +z at 2 rad/s: slerp between samples is exact.
Eigen::Isometry3d BaseSpinner(std::int64_t t_ns) {
  const double t = static_cast<double>(t_ns - kT0) * 1e-9;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(2.0 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1, 0.0, 0.3);
  return T;
}

class TfAssemblyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cfg_ = PipelineConfig::Defaults();
    cfg_.sensors.resize(1);
    cfg_.sensors[0].max_points = 4096;
    cfg_.pose_wait_ms = 20.0;
    ASSERT_TRUE(poses_.Plan(64).ok());
    for (int k = 0; k <= 6; ++k) InsertPose(&poses_, kT0 + k * 50 * kMs);
    ASSERT_TRUE(tf_.Plan(cfg_.TransformBufferPlan()).ok());
    T_bs_ = cfg_.sensors[0].T_base_sensor();
    pts_ = Points(kT0 + 100 * kMs, 900);
  }

  // Plans `as` for `cfg` and a scan for it.
  void Plan(const PipelineConfig& cfg, voxtrav::input::SweepAssembler* as, voxtrav::input::Scan* scan) {
    const voxtrav::Status s = as->Plan(cfg.Sweep());
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(scan->Plan(as->max_rays()).ok());
  }

  // Ray ends against the world points, origins against the sensor at each point's time.
  void ExpectRaysOnTheWorldPoints(const voxtrav::input::Scan& scan, double tol) {
    ASSERT_EQ(scan.count, pts_.size());
    double worst_end = 0.0, worst_origin = 0.0;
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      const auto& r = scan.rays[i];
      const Eigen::Vector3d o = (TrueOdomBase(pts_[i].t_ns) * T_bs_).translation();
      worst_end = std::max(worst_end, (Eigen::Vector3d(r.ex, r.ey, r.ez) - pts_[i].p_odom).norm());
      worst_origin = std::max(worst_origin, (Eigen::Vector3d(r.ox, r.oy, r.oz) - o).norm());
    }
    EXPECT_LT(worst_end, tol);
    EXPECT_LT(worst_origin, tol);
  }

  void StaticLink(const char* parent, const char* child, const Eigen::Vector3d& t,
                  const Eigen::Quaterniond& q) {
    const voxtrav::Status s = tf_.Insert(parent, child, 0, t, q, LinkKind::kStatic);
    ASSERT_TRUE(s.ok()) << s.message();
  }

  PipelineConfig cfg_;
  PoseBuffer poses_;
  TransformBuffer tf_;
  Eigen::Isometry3d T_bs_;
  std::vector<WorldPoint> pts_;
};

TEST_F(TfAssemblyTest, ExtrinsicFromTfStaticGivesTheYamlRaysBitForBit) {
  const auto cloud = MakeCloud("lidar_front", kT0 + 100 * kMs, T_bs_, pts_);
  voxtrav::input::SweepAssembler yaml;
  voxtrav::input::Scan expected;
  Plan(cfg_, &yaml, &expected);
  ASSERT_TRUE(yaml.Offer(0, cloud, 0).ok());
  ASSERT_TRUE(yaml.TryAssemble(1, poses_, &expected, &tf_));
  ExpectRaysOnTheWorldPoints(expected, 1e-5);

  PipelineConfig cfg = cfg_;
  cfg.sensors[0].extrinsic_from_config = false;
  cfg.sensors[0].translation = Eigen::Vector3d::Zero();
  cfg.sensors[0].rotation = Eigen::Quaterniond::Identity();
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg, &as, &scan);
  EXPECT_EQ(as.extrinsic(0).source, voxtrav::input::ExtrinsicSource::kTfStatic);
  EXPECT_FALSE(as.counters().extrinsic_known[0].load());
  // No /tf_static yet: the sweep waits pose_wait_ms, then the cloud is dropped and counted.
  ASSERT_TRUE(as.Offer(0, cloud, 0).ok());
  EXPECT_FALSE(as.TryAssemble(19 * kMs, poses_, &scan, &tf_));
  EXPECT_TRUE(as.pending(0));
  EXPECT_FALSE(as.TryAssemble(20 * kMs, poses_, &scan, &tf_));
  EXPECT_FALSE(as.pending(0));
  EXPECT_EQ(as.counters().no_transform[0].load(), 1u);
  EXPECT_EQ(as.counters().sweeps.load(), 0u);

  // The mount as a three-link chain: base -> lidar_mount (translation) -> lidar_housing
  // (rotation) -> lidar_front (identity).
  StaticLink("base", "lidar_mount", cfg_.sensors[0].translation, Eigen::Quaterniond::Identity());
  StaticLink("lidar_mount", "lidar_housing", Eigen::Vector3d::Zero(), cfg_.sensors[0].rotation);
  StaticLink("lidar_housing", "lidar_front", Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  ASSERT_TRUE(as.Offer(0, cloud, 100 * kMs).ok());
  ASSERT_TRUE(as.TryAssemble(100 * kMs, poses_, &scan, &tf_));
  EXPECT_TRUE(as.extrinsic(0).known);
  EXPECT_TRUE(as.counters().extrinsic_known[0].load());
  EXPECT_EQ(as.T_base_sensor(0).matrix(), yaml.T_base_sensor(0).matrix());
  ASSERT_EQ(scan.count, expected.count);
  EXPECT_EQ(std::memcmp(scan.rays.get(), expected.rays.get(), scan.count * sizeof(scan.rays[0])), 0);

  // A new value on /tf_static is taken at the next sweep.
  StaticLink("base", "lidar_mount", Eigen::Vector3d(0.5, 0.0, 0.1), Eigen::Quaterniond::Identity());
  ASSERT_TRUE(as.Offer(0, cloud, 200 * kMs).ok());
  ASSERT_TRUE(as.TryAssemble(200 * kMs, poses_, &scan, &tf_));
  EXPECT_EQ(as.T_base_sensor(0).translation(), Eigen::Vector3d(0.5, 0.0, 0.1));
}

TEST_F(TfAssemblyTest, CloudAlreadyInOdomIsNotDeskewed) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  // A driver's registered cloud: world points, each with its firing time.
  const auto cloud = MakeCloud("odom", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(), pts_, Identity);
  ASSERT_TRUE(as.Offer(0, cloud, 0).ok());
  ASSERT_TRUE(as.TryAssemble(1, poses_, &scan, nullptr)) << "odom needs no TF";
  ExpectRaysOnTheWorldPoints(scan, 1e-5);
  for (std::size_t i = 0; i < scan.count; ++i) {  // the very points: no transform applied
    const float* p = reinterpret_cast<const float*>(cloud.data().data() + 16 * i);
    ASSERT_EQ(scan.rays[i].ex, p[0]);
    ASSERT_EQ(scan.rays[i].ey, p[1]);
    ASSERT_EQ(scan.rays[i].ez, p[2]);
  }
  EXPECT_EQ(as.counters().registered_clouds[0].load(), 1u);
}

TEST_F(TfAssemblyTest, CloudInABaseAliasOrAMountLinkIsDeskewedWithTheTree) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  // base_link is an alias of base (frames.base_aliases).
  const auto in_base = MakeCloud("base_link", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(), pts_);
  ASSERT_TRUE(as.Offer(0, in_base, 0).ok());
  ASSERT_TRUE(as.TryAssemble(1, poses_, &scan, &tf_));
  ExpectRaysOnTheWorldPoints(scan, 1e-5);
  // A mount link: base -> mount on /tf_static.
  Eigen::Isometry3d T_base_mount = Eigen::Isometry3d::Identity();
  T_base_mount.translation() = Eigen::Vector3d(0.2, -0.1, 0.4);
  T_base_mount.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  StaticLink("base_link", "mount", T_base_mount.translation(),
             Eigen::Quaterniond(T_base_mount.linear()));
  ASSERT_TRUE(as.Offer(0, MakeCloud("mount", kT0 + 100 * kMs, T_base_mount, pts_), 0).ok());
  ASSERT_TRUE(as.TryAssemble(2, poses_, &scan, &tf_));
  ExpectRaysOnTheWorldPoints(scan, 1e-5);
  EXPECT_EQ(as.counters().registered_clouds[0].load(), 0u);
}

Eigen::Isometry3d OdomSpinner(std::int64_t t_ns) { return TrueOdomBase(t_ns) * BaseSpinner(t_ns); }

TEST_F(TfAssemblyTest, CloudOnAMovingLinkIsPlacedAtEveryPointTime) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  for (int k = 0; k <= 6; ++k) {
    const std::int64_t t = kT0 + k * 50 * kMs;
    const Eigen::Isometry3d T = BaseSpinner(t);
    ASSERT_TRUE(tf_.Insert("base", "spinner", t, T.translation(), Eigen::Quaterniond(T.linear()),
                           LinkKind::kDynamic)
                    .ok());
  }
  ASSERT_TRUE(as.Offer(0, MakeCloud("spinner", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(),
                                    pts_, OdomSpinner),
                       0)
                  .ok());
  ASSERT_TRUE(as.TryAssemble(1, poses_, &scan, &tf_));
  ExpectRaysOnTheWorldPoints(scan, 1e-5);
  // Without samples for its times the points are dropped and counted (not as missing poses).
  voxtrav::input::SweepAssembler late;
  voxtrav::input::Scan late_scan;
  Plan(cfg_, &late, &late_scan);
  TransformBuffer young;
  ASSERT_TRUE(young.Plan(cfg_.TransformBufferPlan()).ok());
  ASSERT_TRUE(young.Insert("base", "spinner", kT0 + 150 * kMs, Eigen::Vector3d::Zero(),
                           Eigen::Quaterniond::Identity(), LinkKind::kDynamic)
                  .ok());
  ASSERT_TRUE(young.Insert("base", "spinner", kT0 + 300 * kMs, Eigen::Vector3d::Zero(),
                           Eigen::Quaterniond::Identity(), LinkKind::kDynamic)
                  .ok());
  ASSERT_TRUE(late.Offer(0, MakeCloud("spinner", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(),
                                      pts_, OdomSpinner),
                         0)
                  .ok());
  ASSERT_TRUE(late.TryAssemble(1, poses_, &late_scan, &young));
  EXPECT_GT(late.counters().points_no_transform.load(), 400u);  // t < 150 ms: half the sweep
  EXPECT_EQ(late.counters().points_no_pose.load(), 0u);
}

// Finding: a cloud on a moving /tf link was assembled as soon as its frame resolved, before the
// link's samples reached the sweep's points, so the newer half of it was dropped. It waits (up to
// pose_wait_ms, as for poses) for the link to cover its newest point.
TEST_F(TfAssemblyTest, CloudOnAMovingLinkWaitsForTheLinkToCoverItsPoints) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  const auto spin = [&](int k) {
    const std::int64_t t = kT0 + k * 50 * kMs;
    const Eigen::Isometry3d T = BaseSpinner(t);
    ASSERT_TRUE(tf_.Insert("base", "spinner", t, T.translation(), Eigen::Quaterniond(T.linear()),
                           LinkKind::kDynamic)
                    .ok());
  };
  for (int k = 0; k <= 3; ++k) spin(k);  // up to 150 ms; the points reach 199 ms
  ASSERT_TRUE(as.Offer(0, MakeCloud("spinner", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(),
                                    pts_, OdomSpinner),
                       0)
                  .ok());
  EXPECT_FALSE(as.TryAssemble(1, poses_, &scan, &tf_));
  EXPECT_TRUE(as.pending(0)) << "the cloud waits for /tf";
  for (int k = 4; k <= 6; ++k) spin(k);
  ASSERT_TRUE(as.TryAssemble(2, poses_, &scan, &tf_));
  ExpectRaysOnTheWorldPoints(scan, 1e-5);
  EXPECT_EQ(as.counters().points_no_transform.load(), 0u);
  // The wait is bounded: without more /tf the cloud goes at pose_wait_ms, its uncovered points
  // dropped and counted.
  voxtrav::input::SweepAssembler stalled;
  voxtrav::input::Scan stalled_scan;
  Plan(cfg_, &stalled, &stalled_scan);
  TransformBuffer young;
  ASSERT_TRUE(young.Plan(cfg_.TransformBufferPlan()).ok());
  for (int k = 0; k <= 3; ++k) {
    const std::int64_t t = kT0 + k * 50 * kMs;
    ASSERT_TRUE(young.Insert("base", "spinner", t, BaseSpinner(t).translation(),
                             Eigen::Quaterniond(BaseSpinner(t).linear()), LinkKind::kDynamic)
                    .ok());
  }
  ASSERT_TRUE(stalled.Offer(0, MakeCloud("spinner", kT0 + 100 * kMs,
                                         Eigen::Isometry3d::Identity(), pts_, OdomSpinner),
                            0)
                  .ok());
  EXPECT_FALSE(stalled.TryAssemble(19 * kMs, poses_, &stalled_scan, &young));
  ASSERT_TRUE(stalled.TryAssemble(20 * kMs, poses_, &stalled_scan, &young));
  EXPECT_GT(stalled.counters().points_no_transform.load(), 400u);  // t > 150 ms: half the sweep
  EXPECT_EQ(stalled.counters().no_transform[0].load(), 0u);
}

TEST_F(TfAssemblyTest, CloudInAFrameBeyondOdomIsTakenAtItsStamp) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  Eigen::Isometry3d T_map_odom = Eigen::Isometry3d::Identity();
  T_map_odom.translation() = Eigen::Vector3d(100.0, -20.0, 1.0);
  T_map_odom.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  StaticLink("map", "odom", T_map_odom.translation(), Eigen::Quaterniond(T_map_odom.linear()));
  const auto in_map = MakeCloud("map", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(), pts_,
                                +[](std::int64_t) {  // T_odom_map: the cloud's frame is map
                                  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
                                  T.translation() = Eigen::Vector3d(100.0, -20.0, 1.0);
                                  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())
                                                   .toRotationMatrix();
                                  return Eigen::Isometry3d(T.inverse(Eigen::Isometry));
                                });
  ASSERT_TRUE(as.Offer(0, in_map, 0).ok());
  ASSERT_TRUE(as.TryAssemble(1, poses_, &scan, &tf_));
  ExpectRaysOnTheWorldPoints(scan, 5e-5);  // float32 map coordinates near (100, -20)
  EXPECT_EQ(as.counters().registered_clouds[0].load(), 1u);
}

TEST_F(TfAssemblyTest, UnknownFrameWaitsThenIsDroppedAndCounted) {
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg_, &as, &scan);
  ASSERT_TRUE(as.Offer(0, MakeCloud("somewhere", kT0 + 100 * kMs, T_bs_, pts_), 0).ok());
  EXPECT_FALSE(as.TryAssemble(1, poses_, &scan, &tf_));
  EXPECT_TRUE(as.pending(0));
  EXPECT_FALSE(as.TryAssemble(20 * kMs, poses_, &scan, &tf_));
  EXPECT_EQ(as.counters().no_transform[0].load(), 1u);
  EXPECT_EQ(as.counters().frame_mismatch[0].load(), 0u);
  // Without TF the same cloud is a frame mismatch at once.
  PipelineConfig off = cfg_;
  off.tf.enabled = false;
  voxtrav::input::SweepAssembler no_tf;
  voxtrav::input::Scan s2;
  Plan(off, &no_tf, &s2);
  EXPECT_FALSE(no_tf.Offer(0, MakeCloud("somewhere", kT0 + 100 * kMs, T_bs_, pts_), 0).ok());
  EXPECT_EQ(no_tf.counters().frame_mismatch[0].load(), 1u);
}

// Finding: a sensor whose frame never resolves held every sweep for pose_wait_ms. Once one of
// its clouds was dropped as unresolvable, later ones are still resolved (and taken when they
// do) but no sweep waits for them.
TEST_F(TfAssemblyTest, AnUnresolvableSensorIsNotWaitedForOnceKnown) {
  PipelineConfig two = cfg_;
  two.sensors = PipelineConfig::Defaults().sensors;  // front and back
  for (auto& sc : two.sensors) sc.max_points = 4096;
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(two, &as, &scan);
  TransformBuffer tf;
  ASSERT_TRUE(tf.Plan(two.TransformBufferPlan()).ok());
  const Eigen::Isometry3d T_front = two.sensors[0].T_base_sensor();
  const auto sweep = [&](std::int64_t stamp, std::int64_t received, const char* back_frame) {
    ASSERT_TRUE(as.Offer(0, MakeCloud("lidar_front", stamp, T_front, pts_), received).ok());
    ASSERT_TRUE(as.Offer(1, MakeCloud(back_frame, stamp, T_front, pts_), received).ok());
  };
  // The first sweep waits pose_wait_ms for the back sensor's frame, then goes without it.
  sweep(kT0 + 100 * kMs, 0, "somewhere");
  EXPECT_FALSE(as.TryAssemble(1, poses_, &scan, &tf));
  ASSERT_TRUE(as.TryAssemble(20 * kMs, poses_, &scan, &tf));
  EXPECT_EQ(as.counters().no_transform[1].load(), 1u);
  EXPECT_TRUE(as.counters().unresolvable[1].load());
  // Known unresolvable: the next sweep goes at once, the back cloud dropped and counted.
  sweep(kT0 + 100 * kMs, 30 * kMs, "somewhere");
  ASSERT_TRUE(as.TryAssemble(30 * kMs + 1, poses_, &scan, &tf));
  EXPECT_FALSE(as.pending(1));
  EXPECT_EQ(as.counters().no_transform[1].load(), 2u);
  EXPECT_EQ(as.counters().no_transform_unwaited[1].load(), 1u);
  EXPECT_EQ(scan.count, pts_.size());
  // Still resolved at every sweep: once its frame is in the tree, its clouds are taken again.
  ASSERT_TRUE(tf.Insert("base", "somewhere", 0, T_front.translation(),
                        Eigen::Quaterniond(T_front.linear()), LinkKind::kStatic)
                  .ok());
  sweep(kT0 + 100 * kMs, 60 * kMs, "somewhere");
  ASSERT_TRUE(as.TryAssemble(60 * kMs + 1, poses_, &scan, &tf));
  EXPECT_EQ(as.counters().no_transform[1].load(), 2u);
  EXPECT_FALSE(as.counters().unresolvable[1].load());
  EXPECT_EQ(scan.count, 2 * pts_.size());
}

TEST_F(TfAssemblyTest, AssemblingWithTfDoesNotAllocate) {
  PipelineConfig cfg = cfg_;
  cfg.sensors[0].extrinsic_from_config = false;
  voxtrav::input::SweepAssembler as;
  voxtrav::input::Scan scan;
  Plan(cfg, &as, &scan);
  StaticLink("base", "lidar_mount", cfg_.sensors[0].translation, Eigen::Quaterniond::Identity());
  StaticLink("lidar_mount", "lidar_front", Eigen::Vector3d::Zero(), cfg_.sensors[0].rotation);
  for (int k = 0; k <= 6; ++k) {
    const std::int64_t t = kT0 + k * 50 * kMs;
    const Eigen::Isometry3d T = BaseSpinner(t);
    ASSERT_TRUE(tf_.Insert("base", "spinner", t, T.translation(), Eigen::Quaterniond(T.linear()),
                           LinkKind::kDynamic)
                    .ok());
  }
  const auto a = MakeCloud("lidar_front", kT0 + 100 * kMs, T_bs_, pts_);
  const auto b = MakeCloud("odom", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(), pts_, Identity);
  const auto c = MakeCloud("spinner", kT0 + 100 * kMs, Eigen::Isometry3d::Identity(), pts_,
                           OdomSpinner);
  std::uint64_t allocations = 0;
  std::size_t sweeps = 0;
  {
    voxtrav::test::AllocScope scope;
    for (const auto* cloud : {&a, &b, &c}) {
      if (as.Offer(0, *cloud, 0).ok() && as.TryAssemble(1, poses_, &scan, &tf_)) ++sweeps;
    }
    allocations = scope.allocations();
  }
  EXPECT_EQ(sweeps, 3u);
  EXPECT_EQ(allocations, 0u);
}

}  // namespace

// The moving part of the self filter: KinematicTree forward kinematics on the two-joint leg of
// data/test_leg.urdf against poses computed by hand, the JointStateBuffer (interpolation, gaps,
// names in another order, unknown names, wrap-around, no allocation) and the MovingSelfFilter
// (a point inside the moved leg dropped, kept with the leg moved away, the body poses following
// the joints across a sweep's point times).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sensor_msgs/msg/JointState.h"
#include "voxtrav/runtime/input/joint_state_buffer.hpp"
#include "voxtrav/runtime/input/moving_self_filter.hpp"
#include "voxtrav/runtime/input/robot_model.hpp"

namespace voxtrav::input {
namespace {

constexpr double kPi = 3.14159265358979323846;

KinematicTree LegTree(double padding_m = 0.0) {
  RobotModel robot;
  EXPECT_TRUE(robot.Load(VOXTRAV_TEST_LEG_URDF, "base").ok());
  KinematicTree tree;
  EXPECT_TRUE(robot.MovingTree(padding_m, &tree).ok());
  return tree;
}

// The foot centre in base for hip angle a and knee angle b (hand-derived: RotY(t) * (0, 0, -L) =
// (-L sin t, 0, -L cos t)).
Eigen::Vector3d Foot(double a, double b) {
  return {0.3 - 0.3 * std::sin(a) - 0.3 * std::sin(a + b), 0.2,
          -0.3 * std::cos(a) - 0.3 * std::cos(a + b)};
}

sensor_msgs::msg::JointState Msg(std::int64_t t_ns, std::vector<std::string> names,
                                 std::vector<double> q) {
  sensor_msgs::msg::JointState m;
  m.header().stamp().sec(static_cast<std::int32_t>(t_ns / 1000000000));
  m.header().stamp().nanosec(static_cast<std::uint32_t>(t_ns % 1000000000));
  m.name(std::move(names));
  m.position(std::move(q));
  return m;
}

TEST(KinematicTree, LegJointsLinksAndBodies) {
  const KinematicTree tree = LegTree(0.01);
  ASSERT_EQ(tree.joints().size(), 2u);
  EXPECT_EQ(tree.joints()[0].name, "hip");
  EXPECT_EQ(tree.joints()[0].parent, -1);
  EXPECT_EQ(tree.joints()[1].name, "knee");
  EXPECT_EQ(tree.joints()[1].parent, 0);
  // The fixed base_to_mount is folded into the hip's origin.
  EXPECT_TRUE(tree.joints()[0].T_parent_joint.translation().isApprox(Eigen::Vector3d(0.3, 0.2, 0)));
  ASSERT_EQ(tree.links().size(), 2u);  // thigh and foot (hip_mount and shank have no geometry)
  ASSERT_EQ(tree.bodies().size(), 2u);
  EXPECT_EQ(tree.bodies()[0].shape, BodyShape::kCylinder);
  EXPECT_NEAR(tree.bodies()[0].half_size.x(), 0.04, 1e-12);
  EXPECT_NEAR(tree.bodies()[0].half_size.z(), 0.16, 1e-12);
  EXPECT_EQ(tree.bodies()[1].shape, BodyShape::kSphere);
  EXPECT_NEAR(tree.bodies()[1].half_size.x(), 0.06, 1e-12);
  EXPECT_TRUE(tree.warning().empty());
}

TEST(KinematicTree, ForwardMatchesHandComputedPoses) {
  const KinematicTree tree = LegTree();
  std::size_t foot = 0, thigh = 0;
  for (std::size_t i = 0; i < tree.links().size(); ++i) {
    if (tree.links()[i].name == "foot") foot = i;
    if (tree.links()[i].name == "thigh") thigh = i;
  }
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{
           {0.0, 0.0}, {kPi / 2, -kPi / 2}, {0.3, 0.7}, {-1.1, 2.0}}) {
    const double q[2] = {a, b};
    Eigen::Isometry3d T[2];
    tree.Forward(q, T);
    const Eigen::Isometry3d T_base_foot = tree.TBaseLink(foot, T);
    EXPECT_TRUE(T_base_foot.translation().isApprox(Foot(a, b), 1e-12))
        << a << " " << b << ": " << T_base_foot.translation().transpose();
    // Both joints turn about y: the foot's frame is rotated by a + b about y.
    EXPECT_TRUE(T_base_foot.linear().isApprox(
        Eigen::AngleAxisd(a + b, Eigen::Vector3d::UnitY()).toRotationMatrix(), 1e-12));
    const Eigen::Isometry3d T_base_thigh = tree.TBaseLink(thigh, T);
    EXPECT_TRUE(T_base_thigh.translation().isApprox(Eigen::Vector3d(0.3, 0.2, 0), 1e-12));
  }
  // The hand-computed pose of one configuration, written out.
  EXPECT_TRUE(Foot(kPi / 2, -kPi / 2).isApprox(Eigen::Vector3d(0.0, 0.2, -0.3), 1e-12));
}

TEST(KinematicTree, PrismaticAndContinuousJoints) {
  const std::string urdf = R"(<robot name="r">
    <link name="base"/>
    <joint name="lift" type="prismatic"><parent link="base"/><child link="arm"/>
      <origin xyz="0 0 1"/><axis xyz="0 0 2"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
    <link name="arm"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
    <joint name="wheel" type="continuous"><parent link="arm"/><child link="w"/>
      <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
    <link name="w"><collision><origin xyz="1 0 0"/><geometry><sphere radius="0.1"/></geometry></collision></link>
    <joint name="free" type="floating"><parent link="base"/><child link="drone"/></joint>
    <link name="drone"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  </robot>)";
  RobotModel robot;
  ASSERT_TRUE(robot.LoadFromString(urdf, "base").ok());
  KinematicTree tree;
  ASSERT_TRUE(robot.MovingTree(0.0, &tree).ok());
  ASSERT_EQ(tree.joints().size(), 2u);
  EXPECT_EQ(tree.joints()[0].type, JointType::kPrismatic);
  EXPECT_EQ(tree.joints()[1].type, JointType::kContinuous);
  EXPECT_NE(tree.warning().find("'free'"), std::string::npos) << tree.warning();
  const double q[2] = {0.5, kPi / 2};
  Eigen::Isometry3d T[2];
  tree.Forward(q, T);
  EXPECT_TRUE(T[0].translation().isApprox(Eigen::Vector3d(0, 0, 1.5), 1e-12));  // unit axis
  const Eigen::Isometry3d T_base_body = T[1] * tree.bodies()[1].T_frame_collision;
  EXPECT_TRUE(T_base_body.translation().isApprox(Eigen::Vector3d(1, 1, 1.5), 1e-12));
}

class JointBufferTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(buf.Plan({{"hip", false}, {"knee", false}, {"wheel", true}}, 4, 50000000, 1000000000)
                    .ok());
  }
  JointStateBuffer buf;
};

TEST_F(JointBufferTest, InterpolatesBetweenSamples) {
  ASSERT_TRUE(buf.Insert(Msg(1000000000, {"hip", "knee", "wheel"}, {0.0, 1.0, 3.0})).ok());
  ASSERT_TRUE(buf.Insert(Msg(1010000000, {"hip", "knee", "wheel"}, {1.0, 0.0, -3.0})).ok());
  double q[3];
  ASSERT_EQ(buf.TryQuery(1002500000, q), JointQuery::kOk);
  EXPECT_NEAR(q[0], 0.25, 1e-12);
  EXPECT_NEAR(q[1], 0.75, 1e-12);
  // Continuous: 3.0 -> -3.0 is 0.283 rad forward through pi, not 6 rad back through 0.
  EXPECT_NEAR(q[2], 3.0 + 0.25 * (2 * kPi - 6.0), 1e-9);
  ASSERT_EQ(buf.TryQuery(1010000000, q), JointQuery::kOk);
  EXPECT_NEAR(q[0], 1.0, 1e-12);
  EXPECT_EQ(buf.TryQuery(999999999, q), JointQuery::kOutOfRange);
  EXPECT_EQ(buf.TryQuery(1010000001, q), JointQuery::kOutOfRange);
  EXPECT_TRUE(buf.Covers(1010000000));
  EXPECT_FALSE(buf.Covers(1010000001));
  EXPECT_TRUE(buf.Live(1050000000));   // newest 40 ms old: within the 50 ms gap
  EXPECT_FALSE(buf.Live(1070000000));  // 60 ms: stale
}

TEST_F(JointBufferTest, RefusesGapsAndCountsRejections) {
  ASSERT_TRUE(buf.Insert(Msg(1000000000, {"hip", "knee", "wheel"}, {0, 0, 0})).ok());
  ASSERT_TRUE(buf.Insert(Msg(1100000000, {"hip", "knee", "wheel"}, {1, 1, 1})).ok());  // 100 ms
  double q[3];
  EXPECT_EQ(buf.TryQuery(1050000000, q), JointQuery::kInGap);
  EXPECT_EQ(buf.counters().query_in_gap.load(), 1u);
  // Out of order, non-finite, malformed, bad stamp.
  ASSERT_TRUE(buf.Insert(Msg(1090000000, {"hip"}, {0.5})).ok());
  EXPECT_EQ(buf.counters().rejected_out_of_order.load(), 1u);
  ASSERT_TRUE(buf.Insert(Msg(1110000000, {"hip"}, {std::nan("")})).ok());
  EXPECT_EQ(buf.counters().rejected_non_finite.load(), 1u);
  EXPECT_FALSE(buf.Insert(Msg(1120000000, {"hip", "knee"}, {0.5})).ok());
  EXPECT_EQ(buf.counters().rejected_malformed.load(), 1u);
  sensor_msgs::msg::JointState bad = Msg(1130000000, {"hip"}, {0.5});
  bad.header().stamp().nanosec(1000000000u);
  EXPECT_FALSE(buf.Insert(bad).ok());
  EXPECT_EQ(buf.counters().rejected_invalid_stamp.load(), 1u);
  // A clock jump (far back) restarts the histories.
  ASSERT_TRUE(buf.Insert(Msg(10000000, {"hip", "knee", "wheel"}, {2, 2, 2})).ok());
  EXPECT_EQ(buf.counters().clock_jumps.load(), 1u);
  ASSERT_EQ(buf.TryQuery(10000000, q), JointQuery::kOk);
  EXPECT_EQ(q[0], 2.0);
}

TEST_F(JointBufferTest, NamesInAnotherOrderSubsetsAndUnknownNames) {
  ASSERT_TRUE(buf.Insert(Msg(1000000000, {"wheel", "knee", "hip"}, {3, 2, 1})).ok());
  double q[3];
  ASSERT_EQ(buf.TryQuery(1000000000, q), JointQuery::kOk);
  EXPECT_EQ(q[0], 1.0);
  EXPECT_EQ(q[1], 2.0);
  EXPECT_EQ(q[2], 3.0);
  EXPECT_EQ(buf.counters().remaps.load(), 1u);
  // The same layout again: no re-map. A leg published separately, with an unknown joint: re-map.
  ASSERT_TRUE(buf.Insert(Msg(1001000000, {"wheel", "knee", "hip"}, {3, 2, 1})).ok());
  EXPECT_EQ(buf.counters().remaps.load(), 1u);
  ASSERT_TRUE(buf.Insert(Msg(1002000000, {"gripper", "hip", std::string(100, 'x')}, {9, 5, 9})).ok());
  EXPECT_EQ(buf.counters().remaps.load(), 2u);
  EXPECT_EQ(buf.counters().unknown_names.load(), 2u);
  ASSERT_TRUE(buf.Insert(Msg(1003000000, {"gripper", "hip", std::string(100, 'y')}, {9, 6, 9})).ok());
  EXPECT_EQ(buf.counters().remaps.load(), 2u);  // an over-long name matches an over-long name
  EXPECT_EQ(buf.counters().unknown_names.load(), 4u);
  EXPECT_EQ(buf.size(0), 4u);
  EXPECT_EQ(buf.size(1), 2u);
  // hip has samples up to 1003 ms, knee only to 1001 ms: the query fails past knee's newest.
  EXPECT_EQ(buf.TryQuery(1002000000, q), JointQuery::kOutOfRange);
  EXPECT_FALSE(buf.Covers(1002000000));
}

TEST_F(JointBufferTest, InsertAndQueryDoNotAllocate) {
  const auto a = Msg(1000000000, {"hip_joint_with_a_long_name", "knee", "wheel"}, {0, 0, 0});
  const auto b = Msg(1000000000, {"knee", "hip_joint_with_a_long_name_2", "wheel", "hip"}, {0, 0, 0, 0});
  std::vector<sensor_msgs::msg::JointState> msgs;
  for (int i = 0; i < 20; ++i) {
    msgs.push_back(i % 2 ? a : b);
    msgs.back().header().stamp().nanosec(static_cast<std::uint32_t>(i * 1000000));
  }
  double q[3];
  std::uint64_t allocations = 0;
  bool ok = true;
  {
    test::AllocScope scope;
    for (const auto& m : msgs) ok &= buf.Insert(m).ok();
    ok &= buf.TryQuery(1017000000, q) == JointQuery::kOk;
    allocations = scope.allocations();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
}

TEST(JointBufferPlan, RefusesBadPlans) {
  JointStateBuffer b;
  EXPECT_FALSE(b.Plan({}, 4, 0, 0).ok());
  EXPECT_FALSE(b.Plan({{"a", false}, {"a", false}}, 4, 0, 0).ok());
  EXPECT_FALSE(b.Plan({{std::string(65, 'a'), false}}, 4, 0, 0).ok());
  EXPECT_FALSE(b.Plan({{"a", false}}, 1, 0, 0).ok());
}

class MovingFilterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    tree = LegTree();
    ASSERT_TRUE(filter.Plan(tree, 1000000, 300000000).ok());
    ASSERT_TRUE(joints.Plan({{"hip", false}, {"knee", false}}, 64, 50000000, 1000000000).ok());
  }
  KinematicTree tree;
  MovingSelfFilter filter;
  JointStateBuffer joints;
};

TEST_F(MovingFilterTest, PointInsideTheMovedLegDroppedKeptWhenTheLegMovedAway) {
  // The hip swings 0 -> pi/2 over 100 ms (10 ms samples); the knee stays straight.
  const std::int64_t t0 = 5000000000;
  for (int i = 0; i <= 10; ++i) {
    ASSERT_TRUE(joints.Insert(Msg(t0 + i * 10000000, {"knee", "hip"}, {0.0, kPi / 2 * i / 10})).ok());
  }
  filter.BeginSweep();
  const Eigen::Vector3f raised = Foot(kPi / 2, 0).cast<float>();   // (-0.3, 0.2, 0)
  const Eigen::Vector3f hanging = Foot(0, 0).cast<float>();        // (0.3, 0.2, -0.6)
  const Eigen::Vector3f halfway = Foot(kPi / 4, 0).cast<float>();
  EXPECT_EQ(filter.Test(raised, t0 + 100000000, joints), MovingHit::kInside);
  EXPECT_EQ(filter.Test(raised, t0, joints), MovingHit::kOutside);
  EXPECT_EQ(filter.Test(hanging, t0, joints), MovingHit::kInside);
  EXPECT_EQ(filter.Test(hanging, t0 + 100000000, joints), MovingHit::kOutside);
  // Across the sweep: the foot passes `halfway` at 50 ms, interpolated between samples.
  EXPECT_EQ(filter.Test(halfway, t0 + 50200000, joints), MovingHit::kInside);
  EXPECT_EQ(filter.Test(halfway, t0 + 20000000, joints), MovingHit::kOutside);
  EXPECT_EQ(filter.Test(halfway, t0 + 80000000, joints), MovingHit::kOutside);
  // The thigh's cylinder along the swing: at 25 ms (hip pi/8) its middle is 0.15 m along the leg.
  const Eigen::Vector3f thigh_mid(static_cast<float>(0.3 - 0.15 * std::sin(kPi / 8)), 0.2f,
                                  static_cast<float>(-0.15 * std::cos(kPi / 8)));
  EXPECT_EQ(filter.Test(thigh_mid, t0 + 25000000, joints), MovingHit::kInside);
  EXPECT_EQ(filter.Test(thigh_mid, t0 + 90000000, joints), MovingHit::kOutside);
  // No joint state at the time: nothing tested.
  EXPECT_EQ(filter.Test(raised, t0 + 200000000, joints), MovingHit::kNoJoints);
  EXPECT_EQ(filter.Test(raised, t0 - 1000000, joints), MovingHit::kNoJoints);
}

TEST_F(MovingFilterTest, BeginSweepSeesNewJointStatesAndTestDoesNotAllocate) {
  const std::int64_t t0 = 5000000000;
  ASSERT_TRUE(joints.Insert(Msg(t0, {"hip", "knee"}, {0.0, 0.0})).ok());
  const Eigen::Vector3f hanging = Foot(0, 0).cast<float>();
  filter.BeginSweep();
  EXPECT_EQ(filter.Test(hanging, t0 + 5000000, joints), MovingHit::kNoJoints);
  ASSERT_TRUE(joints.Insert(Msg(t0 + 10000000, {"hip", "knee"}, {0.0, 0.0})).ok());
  EXPECT_EQ(filter.Test(hanging, t0 + 5000000, joints), MovingHit::kNoJoints);  // cached
  test::AllocScope scope;
  filter.BeginSweep();
  int inside = 0;
  for (int i = 0; i < 10000; ++i) {
    inside += filter.Test(hanging, t0 + i * 1000, joints) == MovingHit::kInside;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(inside, 10000);
}

}  // namespace
}  // namespace voxtrav::input

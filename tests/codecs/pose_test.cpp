// codecs/stamp.hpp and codecs/pose.hpp: stamps both ways, pose messages decoded and encoded (the
// runtime's PoseDecoder / DecodeTf and the simulator's publisher build on these).
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "alloc_counter.hpp"
#include "builtin_interfaces/msg/Time.h"
#include "geometry_msgs/msg/PoseStamped.h"
#include "geometry_msgs/msg/TransformStamped.h"
#include "nav_msgs/msg/Odometry.h"
#include "voxtrav/codecs/pose.hpp"
#include "voxtrav/codecs/stamp.hpp"

namespace voxtrav::codecs {
namespace {

TEST(Stamp, ConvertsAndRejectsNanosecOfOneSecond) {
  std::int64_t ns = 0;
  ASSERT_TRUE(StampToNs(12, 345, &ns).ok());
  EXPECT_EQ(ns, 12'000'000'345);
  ASSERT_TRUE(StampToNs(-1, 999'999'999, &ns).ok());
  EXPECT_EQ(ns, -1);
  ASSERT_TRUE(StampToNs(std::numeric_limits<std::int32_t>::max(), 999'999'999, &ns).ok());
  EXPECT_EQ(ns, 2'147'483'647'999'999'999);
  ns = 42;
  const Status s = StampToNs(0, 1'000'000'000u, &ns);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("1000000000"), std::string::npos) << s.message();
  EXPECT_EQ(ns, 42);
}

TEST(Stamp, FromNsFloorsAndRoundTrips) {
  for (const std::int64_t t : {std::int64_t{0}, std::int64_t{-1}, std::int64_t{1'700'000'000'123'456'789},
                               std::int64_t{-1'500'000'000}}) {
    builtin_interfaces::msg::Time stamp;
    StampFromNs(t, &stamp);
    EXPECT_LT(stamp.nanosec(), 1'000'000'000u) << t;
    std::int64_t back = 0;
    ASSERT_TRUE(StampToNs(stamp, &back).ok());
    EXPECT_EQ(back, t);
  }
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  StampFromNs(-1'500'000'000, &sec, &nanosec);
  EXPECT_EQ(sec, -2);
  EXPECT_EQ(nanosec, 500'000'000u);
}

Eigen::Isometry3d SomePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.5, -2.0, 0.25);
  return T;
}

TEST(PoseCodec, OdometryPoseStampedAndTransformRoundTripWithoutAllocating) {
  const Eigen::Isometry3d T = SomePose();
  nav_msgs::msg::Odometry odom;
  geometry_msgs::msg::PoseStamped stamped;
  geometry_msgs::msg::TransformStamped tf;
  StampedPose a, b, c;
  {
    test::AllocScope scope;
    StampFromNs(100'250'000'000, &odom.header().stamp());
    StampFromNs(7'000'000'005, &stamped.header().stamp());
    StampFromNs(-5, &tf.header().stamp());
    EncodePose(T, &odom.pose().pose());
    EncodePose(T, &stamped.pose());
    EncodeTransform(T, &tf.transform());
    EncodeVector3(Eigen::Vector3d(0.1, 0.2, 0.3), &odom.twist().twist().linear());
    ASSERT_TRUE(DecodePose(odom, &a).ok());
    ASSERT_TRUE(DecodePose(stamped, &b).ok());
    ASSERT_TRUE(DecodePose(tf, &c).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(a.t_ns, 100'250'000'000);
  EXPECT_EQ(b.t_ns, 7'000'000'005);
  EXPECT_EQ(c.t_ns, -5);
  for (const StampedPose* p : {&a, &b, &c}) {
    EXPECT_TRUE(p->position.isApprox(T.translation()));
    EXPECT_TRUE(p->orientation.toRotationMatrix().isApprox(T.linear(), 1e-12));
  }
  EXPECT_EQ(odom.twist().twist().linear().y(), 0.2);
  // Exactly the fields: the translation goes out untouched.
  EXPECT_EQ(tf.transform().translation().x(), 1.5);
  EXPECT_EQ(odom.pose().pose().position().z(), 0.25);
}

TEST(PoseCodec, QuaternionsArePassedThroughAsReceived) {
  geometry_msgs::msg::PoseStamped msg;
  msg.pose().orientation().w(2.0);  // not unit, not normalised here
  msg.pose().orientation().x(0.0);
  StampedPose p;
  ASSERT_TRUE(DecodePose(msg, &p).ok());
  EXPECT_EQ(p.orientation.w(), 2.0);
}

TEST(PoseCodec, InvalidStampsAreRefusedAndLeaveTheOutputUntouched) {
  nav_msgs::msg::Odometry odom;
  odom.header().stamp().nanosec(1'000'000'000u);
  odom.pose().pose().position().x(9.0);
  StampedPose p;
  p.t_ns = 17;
  const Status s = DecodePose(odom, &p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("nanosec 1000000000"), std::string::npos) << s.message();
  EXPECT_EQ(p.t_ns, 17);
  EXPECT_EQ(p.position.x(), 0.0);
  geometry_msgs::msg::TransformStamped tf;
  tf.header().stamp().nanosec(4'000'000'000u);
  EXPECT_FALSE(DecodePose(tf, &p).ok());
}

}  // namespace
}  // namespace voxtrav::codecs

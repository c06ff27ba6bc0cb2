#include "voxtrav/runtime/input/pose_decoders.hpp"

#include <gtest/gtest.h>

#include <string>

#include "alloc_counter.hpp"
#include "geometry_msgs/msg/PoseStamped.h"
#include "nav_msgs/msg/Odometry.h"

namespace voxtrav::input {
namespace {

void Plan(PoseBuffer* b, std::size_t capacity) {
  const Status s = b->Plan(capacity);
  ASSERT_TRUE(s.ok()) << s.message();
}

void SetStamp(builtin_interfaces::msg::Time* t, std::int32_t sec, std::uint32_t nanosec) {
  t->sec(sec);
  t->nanosec(nanosec);
}

TEST(PoseDecoder, DecodesOdometry) {
  PoseBuffer buffer;
  Plan(&buffer, 8);
  nav_msgs::msg::Odometry odom;
  SetStamp(&odom.header().stamp(), 100, 250'000'000);
  auto& pose = odom.pose().pose();
  pose.position().x(1.5);
  pose.position().y(-2.0);
  pose.position().z(0.25);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  pose.orientation().w(q.w());
  pose.orientation().x(q.x());
  pose.orientation().y(q.y());
  pose.orientation().z(q.z());
  const Status s = PoseDecoder::Decode(odom, &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(buffer.size(), 1u);
  EXPECT_EQ(buffer.At(0).t_ns, 100'250'000'000);
  Eigen::Isometry3d T;
  ASSERT_TRUE(buffer.Query(100'250'000'000, &T).ok());
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(1.5, -2.0, 0.25)));
  EXPECT_TRUE(T.linear().isApprox(q.toRotationMatrix(), 1e-12));
}

TEST(PoseDecoder, DecodesPoseStampedAndNormalisesOrientation) {
  PoseBuffer buffer;
  Plan(&buffer, 8);
  geometry_msgs::msg::PoseStamped msg;
  SetStamp(&msg.header().stamp(), 7, 5);
  msg.pose().position().z(3.0);
  msg.pose().orientation().w(2.0);  // not unit: normalised on insert
  ASSERT_TRUE(PoseDecoder::Decode(msg, &buffer).ok());
  EXPECT_EQ(buffer.At(0).t_ns, 7'000'000'005);
  EXPECT_TRUE(buffer.At(0).orientation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs()));
  EXPECT_EQ(buffer.At(0).position.z(), 3.0);
}

TEST(PoseDecoder, RejectsInvalidStampsAndBadPoses) {
  PoseBuffer buffer;
  Plan(&buffer, 8);
  geometry_msgs::msg::PoseStamped msg;
  msg.pose().orientation().w(1.0);
  SetStamp(&msg.header().stamp(), 1, 1'000'000'000u);
  Status s = PoseDecoder::Decode(msg, &buffer);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("pose_stamped"), std::string::npos) << s.message();
  EXPECT_EQ(buffer.counters().rejected_invalid_stamp.load(), 1u);

  nav_msgs::msg::Odometry odom;
  odom.pose().pose().orientation().w(0.0);  // an all-zero quaternion
  SetStamp(&odom.header().stamp(), 1, 0);
  s = PoseDecoder::Decode(odom, &buffer);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("odometry"), std::string::npos) << s.message();
  EXPECT_EQ(buffer.counters().rejected_zero_quaternion.load(), 1u);
  EXPECT_TRUE(buffer.empty());
}

TEST(PoseDecoder, DecodeDoesNotAllocate) {
  PoseBuffer buffer;
  Plan(&buffer, 16);
  nav_msgs::msg::Odometry odom;
  odom.pose().pose().orientation().w(1.0);
  geometry_msgs::msg::PoseStamped bad;
  SetStamp(&bad.header().stamp(), 0, 2'000'000'000u);

  std::uint64_t allocations = 0;
  bool ok = true;
  {
    test::AllocScope scope;
    for (int i = 0; i < 5; ++i) {
      SetStamp(&odom.header().stamp(), i, 0);
      ok &= PoseDecoder::Decode(odom, &buffer).ok();
    }
    ok &= !PoseDecoder::Decode(bad, &buffer).ok();
    allocations = scope.allocations();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(buffer.size(), 5u);
}

}  // namespace
}  // namespace voxtrav::input

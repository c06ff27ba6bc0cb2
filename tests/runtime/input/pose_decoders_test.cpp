#include "voxtrav/runtime/input/pose_decoders.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "alloc_counter.hpp"
#include "geometry_msgs/msg/PoseStamped.h"
#include "nav_msgs/msg/Odometry.h"
#include "tf2_msgs/msg/TFMessage.h"
#include "voxtrav/runtime/input/ros_time.hpp"

namespace voxtrav::input {
namespace {

PoseDecoder MakeDecoder() {
  PoseDecoderConfig config;
  config.tf_parent_frame = "odom";
  config.tf_child_frame = "base_link";
  PoseDecoder decoder;
  const Status s = PoseDecoder::Create(config, &decoder);
  EXPECT_TRUE(s.ok()) << s.message();
  return decoder;
}

void Plan(PoseBuffer* b, std::size_t capacity) {
  const Status s = b->Plan(capacity);
  ASSERT_TRUE(s.ok()) << s.message();
}

void SetStamp(builtin_interfaces::msg::Time* t, std::int32_t sec, std::uint32_t nanosec) {
  t->sec(sec);
  t->nanosec(nanosec);
}

geometry_msgs::msg::TransformStamped MakeTf(const std::string& parent, const std::string& child,
                                            std::int32_t sec, double x) {
  geometry_msgs::msg::TransformStamped tf;
  tf.header().frame_id(parent);
  SetStamp(&tf.header().stamp(), sec, 0);
  tf.child_frame_id(child);
  tf.transform().translation().x(x);
  tf.transform().rotation().w(1.0);
  return tf;
}

TEST(RosTime, ConvertsAndRejectsNanosecOfOneSecond) {
  std::int64_t ns = 0;
  ASSERT_TRUE(RosTimeToNs(12, 345, &ns).ok());
  EXPECT_EQ(ns, 12'000'000'345);
  ASSERT_TRUE(RosTimeToNs(-1, 999'999'999, &ns).ok());
  EXPECT_EQ(ns, -1);
  ASSERT_TRUE(RosTimeToNs(std::numeric_limits<std::int32_t>::max(), 999'999'999, &ns).ok());
  EXPECT_EQ(ns, 2'147'483'647'999'999'999);
  ns = 42;
  const Status s = RosTimeToNs(0, 1'000'000'000u, &ns);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("1000000000"), std::string::npos) << s.message();
  EXPECT_EQ(ns, 42);
}

TEST(PoseDecoderConfig, RequiresDistinctNonEmptyFrames) {
  PoseDecoder decoder;
  PoseDecoderConfig config;
  EXPECT_FALSE(PoseDecoder::Create(config, &decoder).ok());
  config.tf_parent_frame = "odom";
  EXPECT_FALSE(PoseDecoder::Create(config, &decoder).ok());
  config.tf_child_frame = "odom";
  EXPECT_FALSE(PoseDecoder::Create(config, &decoder).ok());
  config.tf_child_frame = "base_link";
  EXPECT_TRUE(PoseDecoder::Create(config, &decoder).ok());
  EXPECT_EQ(decoder.config().tf_child_frame, "base_link");
}

TEST(PoseDecoder, DecodesOdometry) {
  const PoseDecoder decoder = MakeDecoder();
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
  const Status s = decoder.Decode(odom, &buffer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(buffer.size(), 1u);
  EXPECT_EQ(buffer.At(0).t_ns, 100'250'000'000);
  Eigen::Isometry3d T;
  ASSERT_TRUE(buffer.Query(100'250'000'000, &T).ok());
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(1.5, -2.0, 0.25)));
  EXPECT_TRUE(T.linear().isApprox(q.toRotationMatrix(), 1e-12));
}

TEST(PoseDecoder, DecodesPoseStampedAndNormalisesOrientation) {
  const PoseDecoder decoder = MakeDecoder();
  PoseBuffer buffer;
  Plan(&buffer, 8);
  geometry_msgs::msg::PoseStamped msg;
  SetStamp(&msg.header().stamp(), 7, 5);
  msg.pose().position().z(3.0);
  msg.pose().orientation().w(2.0);  // not unit: normalised on insert
  ASSERT_TRUE(decoder.Decode(msg, &buffer).ok());
  EXPECT_EQ(buffer.At(0).t_ns, 7'000'000'005);
  EXPECT_TRUE(buffer.At(0).orientation.coeffs().isApprox(Eigen::Quaterniond::Identity().coeffs()));
  EXPECT_EQ(buffer.At(0).position.z(), 3.0);
}

TEST(PoseDecoder, RejectsInvalidStampsAndBadPoses) {
  const PoseDecoder decoder = MakeDecoder();
  PoseBuffer buffer;
  Plan(&buffer, 8);
  geometry_msgs::msg::PoseStamped msg;
  msg.pose().orientation().w(1.0);
  SetStamp(&msg.header().stamp(), 1, 1'000'000'000u);
  Status s = decoder.Decode(msg, &buffer);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("pose_stamped"), std::string::npos) << s.message();
  EXPECT_EQ(buffer.counters().rejected_invalid_stamp.load(), 1u);

  nav_msgs::msg::Odometry odom;
  odom.pose().pose().orientation().w(0.0);  // an all-zero quaternion
  SetStamp(&odom.header().stamp(), 1, 0);
  s = decoder.Decode(odom, &buffer);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("odometry"), std::string::npos) << s.message();
  EXPECT_EQ(buffer.counters().rejected_zero_quaternion.load(), 1u);
  EXPECT_TRUE(buffer.empty());
}

TEST(PoseDecoder, TfUsesOnlyTheConfiguredParentAndChild) {
  const PoseDecoder decoder = MakeDecoder();
  PoseBuffer buffer;
  Plan(&buffer, 8);
  tf2_msgs::msg::TFMessage msg;
  msg.transforms().push_back(MakeTf("odom", "lidar", 1, 10.0));      // other child
  msg.transforms().push_back(MakeTf("map", "base_link", 1, 20.0));   // other parent
  msg.transforms().push_back(MakeTf("odom", "base_link", 1, 1.0));   // match
  msg.transforms().push_back(MakeTf("base_link", "odom", 1, 30.0));  // inverted
  msg.transforms().push_back(MakeTf("odom", "base_link", 2, 2.0));   // match
  std::size_t inserted = 99;
  const Status s = decoder.Decode(msg, &buffer, &inserted);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(inserted, 2u);
  ASSERT_EQ(buffer.size(), 2u);
  EXPECT_EQ(buffer.At(0).t_ns, 1'000'000'000);
  EXPECT_EQ(buffer.At(0).position.x(), 1.0);
  EXPECT_EQ(buffer.At(1).position.x(), 2.0);

  tf2_msgs::msg::TFMessage none;
  none.transforms().push_back(MakeTf("map", "odom", 3, 0.0));
  EXPECT_TRUE(decoder.Decode(none, &buffer, &inserted).ok());
  EXPECT_EQ(inserted, 0u);
  EXPECT_EQ(buffer.size(), 2u);
}

TEST(PoseDecoder, TfReportsFirstFailureAndKeepsGoing) {
  const PoseDecoder decoder = MakeDecoder();
  PoseBuffer buffer;
  Plan(&buffer, 8);
  tf2_msgs::msg::TFMessage msg;
  msg.transforms().push_back(MakeTf("odom", "base_link", 5, 1.0));
  msg.transforms().push_back(MakeTf("odom", "base_link", 4, 1.0));  // out of order
  msg.transforms().push_back(MakeTf("odom", "base_link", 6, 3.0));
  std::size_t inserted = 0;
  const Status s = decoder.Decode(msg, &buffer, &inserted);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("tf: "), std::string::npos) << s.message();
  EXPECT_NE(std::string(s.message()).find("out of order"), std::string::npos) << s.message();
  EXPECT_EQ(inserted, 2u);
  EXPECT_EQ(buffer.newest_ns(), 6'000'000'000);
  EXPECT_EQ(buffer.counters().rejected_out_of_order.load(), 1u);
}

TEST(PoseDecoder, DecodeDoesNotAllocate) {
  const PoseDecoder decoder = MakeDecoder();
  PoseBuffer buffer;
  Plan(&buffer, 16);
  nav_msgs::msg::Odometry odom;
  odom.pose().pose().orientation().w(1.0);
  tf2_msgs::msg::TFMessage tf;
  for (int i = 0; i < 4; ++i) tf.transforms().push_back(MakeTf("odom", "base_link", 10 + i, i));
  tf.transforms().push_back(MakeTf("odom", "camera", 20, 0));
  geometry_msgs::msg::PoseStamped bad;
  SetStamp(&bad.header().stamp(), 0, 2'000'000'000u);

  std::uint64_t allocations = 0;
  bool ok = true;
  {
    test::AllocScope scope;
    for (int i = 0; i < 5; ++i) {
      SetStamp(&odom.header().stamp(), i, 0);
      ok &= decoder.Decode(odom, &buffer).ok();
    }
    std::size_t n = 0;
    ok &= decoder.Decode(tf, &buffer, &n).ok() && n == 4;
    ok &= !decoder.Decode(bad, &buffer).ok();
    allocations = scope.allocations();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(buffer.size(), 9u);
}

}  // namespace
}  // namespace voxtrav::input

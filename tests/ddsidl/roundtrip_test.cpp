// Round trips through the generated PubSubTypes for all 20 types: serialize, deserialize into a
// fresh and into a stale (already filled) sample, compare every field, re-serialize to identical
// bytes. Edge cases: empty and long strings, empty and large sequences, extreme doubles.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "msg_testing.hpp"

namespace voxtrav::test {
namespace {

using builtin_interfaces::msg::Time;
using diagnostic_msgs::msg::DiagnosticArray;
using diagnostic_msgs::msg::DiagnosticStatus;
using diagnostic_msgs::msg::KeyValue;
using geometry_msgs::msg::Point;
using geometry_msgs::msg::Pose;
using geometry_msgs::msg::PoseStamped;
using geometry_msgs::msg::PoseWithCovariance;
using geometry_msgs::msg::Quaternion;
using geometry_msgs::msg::Transform;
using geometry_msgs::msg::TransformStamped;
using geometry_msgs::msg::Twist;
using geometry_msgs::msg::TwistWithCovariance;
using geometry_msgs::msg::Vector3;
using nav_msgs::msg::Odometry;
using nav_msgs::msg::Path;
using sensor_msgs::msg::JointState;
using sensor_msgs::msg::PointCloud2;
using sensor_msgs::msg::PointField;
using std_msgs::msg::Header;
using tf2_msgs::msg::TFMessage;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMax = std::numeric_limits<double>::max();
constexpr double kDenorm = std::numeric_limits<double>::denorm_min();

// Longer than the 255 characters fastddsgen assumes for unbounded strings in
// getMaxCdrSerializedSize(), and not a multiple of 4.
const std::string kLong = std::string(997, 'q') + "\xc3\xa9nd";

// Serializes `msg`, deserializes it into `into` (pass a differently filled sample to prove that
// stale content is fully replaced), compares every field and re-serializes to identical bytes.
template <class PS>
void ExpectRoundTrip(const typename PS::type& msg, typename PS::type into = {}) {
  const std::vector<std::uint8_t> bytes = Serialize<PS>(msg);
  ASSERT_EQ(Deserialize<PS>(bytes, into), Decode::kOk);
  ExpectSame(into, msg);
  EXPECT_TRUE(into == msg) << "generated operator== disagrees";
  EXPECT_TRUE(Serialize<PS>(into) == bytes) << "re-serialization differs";
}

Time MakeTime(std::int32_t sec, std::uint32_t nanosec) {
  Time t;
  t.sec(sec);
  t.nanosec(nanosec);
  return t;
}
Header MakeHeader(std::int32_t seed, const std::string& frame) {
  Header h;
  h.stamp(MakeTime(seed, static_cast<std::uint32_t>(seed) * 7919u % 1000000000u));
  h.frame_id(frame);
  return h;
}
Vector3 MakeVector3(double x, double y, double z) {
  Vector3 v;
  v.x(x);
  v.y(y);
  v.z(z);
  return v;
}
Point MakePoint(double x, double y, double z) {
  Point p;
  p.x(x);
  p.y(y);
  p.z(z);
  return p;
}
Quaternion MakeQuaternion(double x, double y, double z, double w) {
  Quaternion q;
  q.x(x);
  q.y(y);
  q.z(z);
  q.w(w);
  return q;
}
Pose MakePose(double seed) {
  Pose p;
  p.position(MakePoint(seed, -seed * 2.0, seed / 3.0));
  p.orientation(MakeQuaternion(0.1 * seed, -0.0, 0.5, 0.75));
  return p;
}
PoseStamped MakePoseStamped(std::int32_t seed) {
  PoseStamped p;
  p.header(MakeHeader(seed, "map"));
  p.pose(MakePose(seed * 0.5));
  return p;
}
std::array<double, 36> MakeCovariance(double seed) {
  std::array<double, 36> c{};
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i] = seed * static_cast<double>(i) - 1.0 / static_cast<double>(i + 1);
  }
  c[7] = kInf;
  c[14] = kDenorm;
  return c;
}
Transform MakeTransform(double seed) {
  Transform t;
  t.translation(MakeVector3(seed, seed + 1.0, seed + 2.0));
  t.rotation(MakeQuaternion(0.0, 0.0, std::sin(seed), std::cos(seed)));
  return t;
}
TransformStamped MakeTransformStamped(std::int32_t seed, const std::string& parent,
                                      const std::string& child) {
  TransformStamped t;
  t.header(MakeHeader(seed, parent));
  t.child_frame_id(child);
  t.transform(MakeTransform(seed * 0.25));
  return t;
}
PointField MakeField(const std::string& name, std::uint32_t offset, std::uint8_t type,
                     std::uint32_t count) {
  PointField f;
  f.name(name);
  f.offset(offset);
  f.datatype(type);
  f.count(count);
  return f;
}
KeyValue MakeKeyValue(const std::string& key, const std::string& value) {
  KeyValue kv;
  kv.key(key);
  kv.value(value);
  return kv;
}
DiagnosticStatus MakeStatus(std::uint8_t level, const std::string& name, std::size_t n_values) {
  DiagnosticStatus s;
  s.level(level);
  s.name(name);
  s.message(name + ": " + std::to_string(n_values) + " values");
  s.hardware_id("hw-" + name);
  for (std::size_t i = 0; i < n_values; ++i) {
    s.values().push_back(MakeKeyValue("k" + std::to_string(i), std::string(i * 3, 'v')));
  }
  return s;
}

// A cloud with x, y, z, intensity FLOAT32 and `points` points of deterministic data.
PointCloud2 MakeCloud(std::uint32_t points, const std::string& frame) {
  PointCloud2 c;
  c.header(MakeHeader(42, frame));
  c.height(1);
  c.width(points);
  c.fields({MakeField("x", 0, 7, 1), MakeField("y", 4, 7, 1), MakeField("z", 8, 7, 1),
            MakeField("intensity", 12, 7, 1)});
  c.is_bigendian(false);
  c.point_step(16);
  c.row_step(16 * points);
  c.data().resize(static_cast<std::size_t>(points) * 16);
  for (std::size_t i = 0; i < c.data().size(); ++i) {
    c.data()[i] = static_cast<std::uint8_t>(i * 131 + (i >> 9));
  }
  c.is_dense(points % 2 == 0);
  return c;
}

TEST(DdsIdlRoundTrip, Time) {
  ExpectRoundTrip<builtin_interfaces::msg::TimePubSubType>(MakeTime(0, 0));
  ExpectRoundTrip<builtin_interfaces::msg::TimePubSubType>(MakeTime(
      std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::uint32_t>::max()));
  ExpectRoundTrip<builtin_interfaces::msg::TimePubSubType>(MakeTime(-1, 999999999u),
                                                           MakeTime(5, 6));
}

TEST(DdsIdlRoundTrip, Header) {
  ExpectRoundTrip<std_msgs::msg::HeaderPubSubType>(MakeHeader(0, ""), MakeHeader(9, "stale_frame"));
  ExpectRoundTrip<std_msgs::msg::HeaderPubSubType>(MakeHeader(1, "a"));
  ExpectRoundTrip<std_msgs::msg::HeaderPubSubType>(MakeHeader(2, kLong), MakeHeader(3, "x"));
}

TEST(DdsIdlRoundTrip, PointField) {
  ExpectRoundTrip<sensor_msgs::msg::PointFieldPubSubType>(MakeField("", 0, 0, 0));
  ExpectRoundTrip<sensor_msgs::msg::PointFieldPubSubType>(MakeField("intensity", 12, 7, 1),
                                                          MakeField("stale", 1, 2, 3));
  ExpectRoundTrip<sensor_msgs::msg::PointFieldPubSubType>(
      MakeField(kLong, 0xffffffffu, 0xff, 0xffffffffu));
}

TEST(DdsIdlRoundTrip, PointCloud2EmptyAndSmall) {
  PointCloud2 empty;
  ExpectRoundTrip<sensor_msgs::msg::PointCloud2PubSubType>(empty, MakeCloud(10, "stale"));
  ExpectRoundTrip<sensor_msgs::msg::PointCloud2PubSubType>(MakeCloud(1, "lidar"));
  ExpectRoundTrip<sensor_msgs::msg::PointCloud2PubSubType>(MakeCloud(3, kLong), MakeCloud(1, ""));
}

// More fields than the 100 elements fastddsgen assumes for unbounded sequences in its max size.
TEST(DdsIdlRoundTrip, PointCloud2WithManyFields) {
  PointCloud2 c = MakeCloud(2, "lidar");
  c.fields().clear();
  for (std::uint32_t i = 0; i < 150; ++i) {
    c.fields().push_back(
        MakeField("f" + std::to_string(i), i, static_cast<std::uint8_t>(1 + i % 8), 1));
  }
  ExpectRoundTrip<sensor_msgs::msg::PointCloud2PubSubType>(c);
}

// 112500 points x 16 bytes = 1.8 MB of data, the size of the clouds the pipeline receives.
TEST(DdsIdlRoundTrip, PointCloud2Large) {
  const PointCloud2 big = MakeCloud(112500, "lidar");
  ASSERT_EQ(big.data().size(), 1800000u);
  sensor_msgs::msg::PointCloud2PubSubType type;
  PointCloud2 copy = big;
  EXPECT_GT(type.getSerializedSizeProvider(&copy)(), 1800000u);
  EXPECT_LT(type.m_typeSize, 1800000u) << "m_typeSize is not an upper bound for unbounded types";
  ExpectRoundTrip<sensor_msgs::msg::PointCloud2PubSubType>(big, MakeCloud(7, "stale"));
}

TEST(DdsIdlRoundTrip, GeometryFixedSize) {
  ExpectRoundTrip<geometry_msgs::msg::Vector3PubSubType>(MakeVector3(0.0, -0.0, kDenorm));
  ExpectRoundTrip<geometry_msgs::msg::Vector3PubSubType>(MakeVector3(kMax, -kInf, 1e-300));
  ExpectRoundTrip<geometry_msgs::msg::PointPubSubType>(MakePoint(1.0, -kMax, kInf));
  ExpectRoundTrip<geometry_msgs::msg::QuaternionPubSubType>(MakeQuaternion(0.0, 0.0, 0.0, 1.0));
  ExpectRoundTrip<geometry_msgs::msg::QuaternionPubSubType>(MakeQuaternion(-0.5, 0.5, -0.5, 0.5));
  ExpectRoundTrip<geometry_msgs::msg::PosePubSubType>(MakePose(3.0));
  Twist twist;
  twist.linear(MakeVector3(1.0, 2.0, 3.0));
  twist.angular(MakeVector3(-0.1, -0.2, -kDenorm));
  ExpectRoundTrip<geometry_msgs::msg::TwistPubSubType>(twist);
  ExpectRoundTrip<geometry_msgs::msg::TransformPubSubType>(MakeTransform(0.7));
}

TEST(DdsIdlRoundTrip, WithCovariance) {
  PoseWithCovariance pose;
  pose.pose(MakePose(-1.25));
  pose.covariance(MakeCovariance(0.5));
  ExpectRoundTrip<geometry_msgs::msg::PoseWithCovariancePubSubType>(pose);
  TwistWithCovariance twist;
  twist.twist().linear(MakeVector3(0.3, 0.0, 0.0));
  twist.covariance(MakeCovariance(-2.0));
  ExpectRoundTrip<geometry_msgs::msg::TwistWithCovariancePubSubType>(twist);
}

TEST(DdsIdlRoundTrip, PoseStampedAndTransformStamped) {
  ExpectRoundTrip<geometry_msgs::msg::PoseStampedPubSubType>(MakePoseStamped(11));
  PoseStamped empty_frame = MakePoseStamped(12);
  empty_frame.header().frame_id("");
  ExpectRoundTrip<geometry_msgs::msg::PoseStampedPubSubType>(empty_frame, MakePoseStamped(13));
  ExpectRoundTrip<geometry_msgs::msg::TransformStampedPubSubType>(
      MakeTransformStamped(1, "odom", "base_link"));
  ExpectRoundTrip<geometry_msgs::msg::TransformStampedPubSubType>(
      MakeTransformStamped(2, "", kLong), MakeTransformStamped(3, "a", "b"));
}

TEST(DdsIdlRoundTrip, Odometry) {
  Odometry o;
  o.header(MakeHeader(100, "odom"));
  o.child_frame_id("base_link");
  o.pose().pose(MakePose(2.5));
  o.pose().covariance(MakeCovariance(1e-3));
  o.twist().twist().linear(MakeVector3(0.5, 0.0, -0.0));
  o.twist().twist().angular(MakeVector3(0.0, 0.0, 0.2));
  o.twist().covariance(MakeCovariance(7.0));
  ExpectRoundTrip<nav_msgs::msg::OdometryPubSubType>(o);
  Odometry odd = o;
  odd.header().frame_id("od");  // different padding before child_frame_id and the doubles
  odd.child_frame_id("");
  ExpectRoundTrip<nav_msgs::msg::OdometryPubSubType>(odd, o);
  ExpectRoundTrip<nav_msgs::msg::OdometryPubSubType>(Odometry{});
}

TEST(DdsIdlRoundTrip, Path) {
  Path empty;
  empty.header(MakeHeader(1, "map"));
  Path path;
  path.header(MakeHeader(2, "map"));
  for (std::int32_t i = 0; i < 150; ++i) {
    path.poses().push_back(MakePoseStamped(i));
    path.poses().back().header().frame_id(std::string(static_cast<std::size_t>(i % 5), 'm'));
  }
  ExpectRoundTrip<nav_msgs::msg::PathPubSubType>(empty, path);
  ExpectRoundTrip<nav_msgs::msg::PathPubSubType>(path, empty);
}

TEST(DdsIdlRoundTrip, TFMessage) {
  TFMessage empty;
  TFMessage tf;
  tf.transforms(
      {MakeTransformStamped(1, "map", "odom"), MakeTransformStamped(2, "odom", "base_link"),
       MakeTransformStamped(3, "base_link", "lidar"), MakeTransformStamped(4, "base_link", ""),
       MakeTransformStamped(5, "base_link", kLong)});
  ExpectRoundTrip<tf2_msgs::msg::TFMessagePubSubType>(empty, tf);
  ExpectRoundTrip<tf2_msgs::msg::TFMessagePubSubType>(tf);
}

TEST(DdsIdlRoundTrip, JointState) {
  JointState empty;
  JointState js;
  js.header(MakeHeader(7, ""));
  js.name({"LF_HAA", "LF_HFE", "", kLong});
  js.position({0.25, -1.5, 0.0, std::numeric_limits<double>::infinity()});
  js.velocity({1.0, 2.0});  // ROS allows velocity and effort to be empty or shorter
  ExpectRoundTrip<sensor_msgs::msg::JointStatePubSubType>(empty, js);
  ExpectRoundTrip<sensor_msgs::msg::JointStatePubSubType>(js, empty);
}

TEST(DdsIdlRoundTrip, KeyValueAndDiagnosticStatus) {
  ExpectRoundTrip<diagnostic_msgs::msg::KeyValuePubSubType>(MakeKeyValue("", ""));
  ExpectRoundTrip<diagnostic_msgs::msg::KeyValuePubSubType>(MakeKeyValue("rate_hz", kLong),
                                                            MakeKeyValue("stale", "stale"));
  ExpectRoundTrip<diagnostic_msgs::msg::DiagnosticStatusPubSubType>(MakeStatus(0, "", 0));
  ExpectRoundTrip<diagnostic_msgs::msg::DiagnosticStatusPubSubType>(MakeStatus(3, "lidar", 6),
                                                                    MakeStatus(1, "stale", 9));
}

TEST(DdsIdlRoundTrip, DiagnosticArray) {
  DiagnosticArray empty;
  DiagnosticArray arr;
  arr.header(MakeHeader(77, "base_link"));
  arr.status({MakeStatus(diagnostic_msgs::msg::DiagnosticStatus_Constants::OK, "voxel_map", 3),
              MakeStatus(diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN, "risk", 0),
              MakeStatus(diagnostic_msgs::msg::DiagnosticStatus_Constants::ERROR, "policy", 12),
              MakeStatus(diagnostic_msgs::msg::DiagnosticStatus_Constants::STALE, kLong, 1)});
  ExpectRoundTrip<diagnostic_msgs::msg::DiagnosticArrayPubSubType>(empty, arr);
  ExpectRoundTrip<diagnostic_msgs::msg::DiagnosticArrayPubSubType>(arr, empty);
}

}  // namespace
}  // namespace voxtrav::test

// Wire compatibility of the fastddsgen-generated types with ROS 2 (rmw_fastrtps, plain CDR LE):
// registered type names, golden bytes written by hand from the CDR rules, serialized-size
// bookkeeping, and how deserialize reacts to truncated or corrupted payloads.
#include <fastcdr/exceptions/BadParamException.h>
#include <fastdds/rtps/common/InstanceHandle.h>
#include <gtest/gtest.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "hand_cdr.hpp"
#include "msg_testing.hpp"

namespace voxtrav::test {
namespace {

using builtin_interfaces::msg::Time;
using geometry_msgs::msg::PoseWithCovariance;
using geometry_msgs::msg::TwistWithCovariance;
using nav_msgs::msg::Odometry;
using sensor_msgs::msg::PointCloud2;
using sensor_msgs::msg::PointField;

// ---------------------------------------------------------------------------------------------
// 1. Registered type names, keys, boundedness.

// `bounded` = fixed-size type: Fast DDS then preallocates m_typeSize bytes per sample instead of
// asking getSerializedSizeProvider(), so it must be false for every type with a string/sequence.
template <class PS>
void ExpectRosType(const char* ros_name, bool bounded) {
  SCOPED_TRACE(ros_name);
  PS ps;
  EXPECT_STREQ(ps.getName(), ros_name);
  EXPECT_FALSE(ps.m_isGetKeyDefined);
  EXPECT_FALSE(PS::type::isKeyDefined());
  void* sample = ps.createData();
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  EXPECT_FALSE(ps.getKey(sample, &handle));
  ps.deleteData(sample);
  EXPECT_EQ(ps.is_bounded(), bounded);
  EXPECT_EQ(ps.is_plain(), bounded);
}

TEST(DdsIdlTypeNames, AllTwentyTypesRegisterUnderRos2NamesWithoutKeys) {
  ExpectRosType<builtin_interfaces::msg::TimePubSubType>("builtin_interfaces::msg::dds_::Time_",
                                                         true);
  ExpectRosType<std_msgs::msg::HeaderPubSubType>("std_msgs::msg::dds_::Header_", false);
  ExpectRosType<sensor_msgs::msg::PointFieldPubSubType>("sensor_msgs::msg::dds_::PointField_",
                                                        false);
  ExpectRosType<sensor_msgs::msg::PointCloud2PubSubType>("sensor_msgs::msg::dds_::PointCloud2_",
                                                         false);
  ExpectRosType<geometry_msgs::msg::Vector3PubSubType>("geometry_msgs::msg::dds_::Vector3_", true);
  ExpectRosType<geometry_msgs::msg::PointPubSubType>("geometry_msgs::msg::dds_::Point_", true);
  ExpectRosType<geometry_msgs::msg::QuaternionPubSubType>("geometry_msgs::msg::dds_::Quaternion_",
                                                          true);
  ExpectRosType<geometry_msgs::msg::PosePubSubType>("geometry_msgs::msg::dds_::Pose_", true);
  ExpectRosType<geometry_msgs::msg::PoseStampedPubSubType>("geometry_msgs::msg::dds_::PoseStamped_",
                                                           false);
  ExpectRosType<geometry_msgs::msg::PoseWithCovariancePubSubType>(
      "geometry_msgs::msg::dds_::PoseWithCovariance_", true);
  ExpectRosType<geometry_msgs::msg::TwistPubSubType>("geometry_msgs::msg::dds_::Twist_", true);
  ExpectRosType<geometry_msgs::msg::TwistWithCovariancePubSubType>(
      "geometry_msgs::msg::dds_::TwistWithCovariance_", true);
  ExpectRosType<geometry_msgs::msg::TransformPubSubType>("geometry_msgs::msg::dds_::Transform_",
                                                         true);
  ExpectRosType<geometry_msgs::msg::TransformStampedPubSubType>(
      "geometry_msgs::msg::dds_::TransformStamped_", false);
  ExpectRosType<nav_msgs::msg::OdometryPubSubType>("nav_msgs::msg::dds_::Odometry_", false);
  ExpectRosType<nav_msgs::msg::PathPubSubType>("nav_msgs::msg::dds_::Path_", false);
  ExpectRosType<tf2_msgs::msg::TFMessagePubSubType>("tf2_msgs::msg::dds_::TFMessage_", false);
  ExpectRosType<sensor_msgs::msg::JointStatePubSubType>("sensor_msgs::msg::dds_::JointState_",
                                                        false);
  ExpectRosType<diagnostic_msgs::msg::KeyValuePubSubType>("diagnostic_msgs::msg::dds_::KeyValue_",
                                                          false);
  ExpectRosType<diagnostic_msgs::msg::DiagnosticStatusPubSubType>(
      "diagnostic_msgs::msg::dds_::DiagnosticStatus_", false);
  ExpectRosType<diagnostic_msgs::msg::DiagnosticArrayPubSubType>(
      "diagnostic_msgs::msg::dds_::DiagnosticArray_", false);
}

TEST(DdsIdlTypeNames, Ros2ConstantsMatchCommonInterfaces) {
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::INT8, 1);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::UINT8, 2);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::INT16, 3);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::UINT16, 4);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::INT32, 5);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::UINT32, 6);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::FLOAT32, 7);
  EXPECT_EQ(sensor_msgs::msg::PointField_Constants::FLOAT64, 8);
  EXPECT_EQ(diagnostic_msgs::msg::DiagnosticStatus_Constants::OK, 0);
  EXPECT_EQ(diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN, 1);
  EXPECT_EQ(diagnostic_msgs::msg::DiagnosticStatus_Constants::ERROR, 2);
  EXPECT_EQ(diagnostic_msgs::msg::DiagnosticStatus_Constants::STALE, 3);
}

// ---------------------------------------------------------------------------------------------
// 2. Golden bytes.

// Two points (1, 2, 3) and (-1.5, 0.25, 100) as x, y, z FLOAT32 little endian.
std::vector<std::uint8_t> GoldenCloudData() {
  std::vector<std::uint8_t> d;
  for (float v : {1.0F, 2.0F, 3.0F, -1.5F, 0.25F, 100.0F}) {
    AppendF32Le(d, v);
  }
  return d;
}

PointField Field(const std::string& name, std::uint32_t offset) {
  PointField f;
  f.name(name);
  f.offset(offset);
  f.datatype(sensor_msgs::msg::PointField_Constants::FLOAT32);
  f.count(1);
  return f;
}

PointCloud2 GoldenCloud() {
  PointCloud2 c;
  c.header().stamp().sec(1);
  c.header().stamp().nanosec(2);
  c.header().frame_id("lidar");
  c.height(1);
  c.width(2);
  c.fields({Field("x", 0), Field("y", 4), Field("z", 8)});
  c.is_bigendian(false);
  c.point_step(12);
  c.row_step(24);
  c.data(GoldenCloudData());
  c.is_dense(true);
  return c;
}

// The same cloud encoded with the hand encoder, field by field in ROS 2 order.
std::vector<std::uint8_t> HandEncodeCloud() {
  HandCdr w;
  w.I32(1);        // header.stamp.sec
  w.U32(2);        // header.stamp.nanosec
  w.Str("lidar");  // header.frame_id
  w.U32(1);        // height
  w.U32(2);        // width
  w.U32(3);        // fields: count
  for (const auto& [name, offset] :
       {std::pair<const char*, std::uint32_t>{"x", 0}, {"y", 4}, {"z", 8}}) {
    w.Str(name);    // fields[i].name
    w.U32(offset);  // fields[i].offset
    w.U8(7);        // fields[i].datatype = FLOAT32
    w.U32(1);       // fields[i].count
  }
  w.Bool(false);  // is_bigendian
  w.U32(12);      // point_step
  w.U32(24);      // row_step
  w.U32(24);      // data: count
  w.Octets(GoldenCloudData());
  w.Bool(true);  // is_dense
  return w.bytes();
}

// The same again as literal bytes. [n] = offset from the first byte after the encapsulation header.
// clang-format off
const std::vector<std::uint8_t> kGoldenCloudBytes = {
    0x00, 0x01, 0x00, 0x00,              // encapsulation CDR_LE, options 0
    0x01, 0x00, 0x00, 0x00,              // [0]   header.stamp.sec = 1
    0x02, 0x00, 0x00, 0x00,              // [4]   header.stamp.nanosec = 2
    0x06, 0x00, 0x00, 0x00,              // [8]   header.frame_id length 6 (5 chars + NUL)
    0x6c, 0x69, 0x64, 0x61, 0x72, 0x00,  // [12]  "lidar\0"
    0x00, 0x00,                          // [18]  pad to 4
    0x01, 0x00, 0x00, 0x00,              // [20]  height = 1
    0x02, 0x00, 0x00, 0x00,              // [24]  width = 2
    0x03, 0x00, 0x00, 0x00,              // [28]  fields: count 3
    0x02, 0x00, 0x00, 0x00, 0x78, 0x00,  // [32]  fields[0].name "x" (length 2)
    0x00, 0x00,                          // [38]  pad to 4
    0x00, 0x00, 0x00, 0x00,              // [40]  fields[0].offset = 0
    0x07,                                // [44]  fields[0].datatype = FLOAT32
    0x00, 0x00, 0x00,                    // [45]  pad to 4
    0x01, 0x00, 0x00, 0x00,              // [48]  fields[0].count = 1
    0x02, 0x00, 0x00, 0x00, 0x79, 0x00,  // [52]  fields[1].name "y"
    0x00, 0x00,                          // [58]  pad
    0x04, 0x00, 0x00, 0x00,              // [60]  fields[1].offset = 4
    0x07, 0x00, 0x00, 0x00,              // [64]  fields[1].datatype = FLOAT32, pad
    0x01, 0x00, 0x00, 0x00,              // [68]  fields[1].count = 1
    0x02, 0x00, 0x00, 0x00, 0x7a, 0x00,  // [72]  fields[2].name "z"
    0x00, 0x00,                          // [78]  pad
    0x08, 0x00, 0x00, 0x00,              // [80]  fields[2].offset = 8
    0x07, 0x00, 0x00, 0x00,              // [84]  fields[2].datatype = FLOAT32, pad
    0x01, 0x00, 0x00, 0x00,              // [88]  fields[2].count = 1
    0x00,                                // [92]  is_bigendian = false
    0x00, 0x00, 0x00,                    // [93]  pad to 4
    0x0c, 0x00, 0x00, 0x00,              // [96]  point_step = 12
    0x18, 0x00, 0x00, 0x00,              // [100] row_step = 24
    0x18, 0x00, 0x00, 0x00,              // [104] data: count 24
    0x00, 0x00, 0x80, 0x3f,              // [108] 1.0f
    0x00, 0x00, 0x00, 0x40,              // [112] 2.0f
    0x00, 0x00, 0x40, 0x40,              // [116] 3.0f
    0x00, 0x00, 0xc0, 0xbf,              // [120] -1.5f
    0x00, 0x00, 0x80, 0x3e,              // [124] 0.25f
    0x00, 0x00, 0xc8, 0x42,              // [128] 100.0f
    0x01,                                // [132] is_dense = true
};
// clang-format on

std::array<double, 36> Covariance(double scale) {
  std::array<double, 36> c{};
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i] = scale * static_cast<double>(i + 1) * (i % 2 == 0 ? 1.0 : -1.0);
  }
  return c;
}

Odometry GoldenOdometry() {
  Odometry o;
  o.header().stamp().sec(1700000000);
  o.header().stamp().nanosec(123456789);
  o.header().frame_id("odom");
  o.child_frame_id("base_link");
  PoseWithCovariance& p = o.pose();
  p.pose().position().x(1.5);
  p.pose().position().y(-2.25);
  p.pose().position().z(0.125);
  p.pose().orientation().x(0.0);
  p.pose().orientation().y(-0.0);
  p.pose().orientation().z(0.38268343236508978);
  p.pose().orientation().w(0.92387953251128674);
  p.covariance(Covariance(1e-3));
  TwistWithCovariance& t = o.twist();
  t.twist().linear().x(0.5);
  t.twist().linear().y(1e-300);
  t.twist().linear().z(-3.0);
  t.twist().angular().x(0.01);
  t.twist().angular().y(0.02);
  t.twist().angular().z(-0.1);
  t.covariance(Covariance(0.25));
  return o;
}

std::vector<std::uint8_t> HandEncodeOdometry() {
  HandCdr w;
  w.I32(1700000000);   // [0]  header.stamp.sec
  w.U32(123456789);    // [4]  header.stamp.nanosec
  w.Str("odom");       // [8]  header.frame_id: length 5, "odom\0" -> ends at [17]
  w.Str("base_link");  // [20] child_frame_id after 3 pad bytes: length 10 -> ends at [34]
  w.F64(1.5);          // [40] pose.pose.position.x after 6 pad bytes (8-alignment from data start)
  w.F64(-2.25);        // [48] pose.pose.position.y
  w.F64(0.125);        // [56] pose.pose.position.z
  w.F64(0.0);          // [64] pose.pose.orientation.x
  w.F64(-0.0);         // [72] pose.pose.orientation.y
  w.F64(0.38268343236508978);  // [80] pose.pose.orientation.z
  w.F64(0.92387953251128674);  // [88] pose.pose.orientation.w
  for (double c : Covariance(1e-3)) {
    w.F64(c);  // [96 .. 384) pose.covariance[36], no count (fixed array)
  }
  w.F64(0.5);     // [384] twist.twist.linear.x
  w.F64(1e-300);  // [392] twist.twist.linear.y
  w.F64(-3.0);    // [400] twist.twist.linear.z
  w.F64(0.01);    // [408] twist.twist.angular.x
  w.F64(0.02);    // [416] twist.twist.angular.y
  w.F64(-0.1);    // [424] twist.twist.angular.z
  for (double c : Covariance(0.25)) {
    w.F64(c);  // [432 .. 720) twist.covariance[36]
  }
  return w.bytes();
}

std::string Hex(const std::vector<std::uint8_t>& v) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i % 16 == 0) ? "\n" : " ";
    s += digits[v[i] >> 4];
    s += digits[v[i] & 0xf];
  }
  return s;
}

TEST(DdsIdlGolden, HandEncoderMatchesLiteralPointCloud2Bytes) {
  ASSERT_EQ(kGoldenCloudBytes.size(), 137u);
  EXPECT_EQ(HandEncodeCloud(), kGoldenCloudBytes) << Hex(HandEncodeCloud());
}

TEST(DdsIdlGolden, PointCloud2SerializesToHandBuiltBytes) {
  const std::vector<std::uint8_t> wire =
      Serialize<sensor_msgs::msg::PointCloud2PubSubType>(GoldenCloud());
  EXPECT_EQ(wire, kGoldenCloudBytes) << "got" << Hex(wire) << "\nwant" << Hex(kGoldenCloudBytes);
}

TEST(DdsIdlGolden, OdometrySerializesToHandBuiltBytes) {
  const std::vector<std::uint8_t> want = HandEncodeOdometry();
  ASSERT_EQ(want.size(), 4u + 720u);
  // Spot checks of the hand encoder itself: 6 pad bytes before the first double, which sits at
  // data offset 40 (payload offset 44), 8-aligned relative to the data start, not the payload.
  for (std::size_t i = 4 + 34; i < 4 + 40; ++i) {
    EXPECT_EQ(want[i], 0x00) << i;
  }
  EXPECT_EQ(want[4 + 40 + 7], 0x3f);  // 1.5 = 0x3ff8000000000000, most significant byte last
  EXPECT_EQ(want[4 + 40 + 6], 0xf8);
  EXPECT_EQ(want[4 + 72 + 7], 0x80);  // -0.0 keeps its sign bit
  const std::vector<std::uint8_t> wire =
      Serialize<nav_msgs::msg::OdometryPubSubType>(GoldenOdometry());
  EXPECT_EQ(wire, want) << "got" << Hex(wire) << "\nwant" << Hex(want);
}

TEST(DdsIdlGolden, HandBuiltBytesDeserializeToTheMessages) {
  PointCloud2 cloud;
  ASSERT_EQ(Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(kGoldenCloudBytes, cloud),
            Decode::kOk);
  ExpectSame(cloud, GoldenCloud());
  Odometry odom;
  ASSERT_EQ(Deserialize<nav_msgs::msg::OdometryPubSubType>(HandEncodeOdometry(), odom),
            Decode::kOk);
  ExpectSame(odom, GoldenOdometry());
}

// getSerializedSizeProvider() is what a DataWriter allocates for unbounded types: it must cover
// the real size (for these types fastddsgen computes it exactly).
TEST(DdsIdlGolden, SerializedSizeProviderCoversActualSize) {
  sensor_msgs::msg::PointCloud2PubSubType cloud_type;
  PointCloud2 cloud = GoldenCloud();
  EXPECT_GE(cloud_type.getSerializedSizeProvider(&cloud)(), kGoldenCloudBytes.size());
  EXPECT_EQ(cloud_type.getSerializedSizeProvider(&cloud)(), kGoldenCloudBytes.size());
  nav_msgs::msg::OdometryPubSubType odom_type;
  Odometry odom = GoldenOdometry();
  EXPECT_GE(odom_type.getSerializedSizeProvider(&odom)(), 724u);
  EXPECT_EQ(odom_type.getSerializedSizeProvider(&odom)(), 724u);
}

// A payload buffer one byte short makes serialize() return false (not throw, not overrun).
TEST(DdsIdlGolden, SerializeIntoTooSmallPayloadReturnsFalse) {
  sensor_msgs::msg::PointCloud2PubSubType type;
  PointCloud2 cloud = GoldenCloud();
  Payload small(static_cast<std::uint32_t>(kGoldenCloudBytes.size() - 1));
  EXPECT_FALSE(type.serialize(&cloud, &small));
  Payload exact(static_cast<std::uint32_t>(kGoldenCloudBytes.size()));
  EXPECT_TRUE(type.serialize(&cloud, &exact));
  EXPECT_EQ(exact.length, kGoldenCloudBytes.size());
}

// fastcdr skips alignment padding without writing it: serializing into a reused (dirty) buffer
// leaves the old bytes in the pad positions. Every other byte still matches the golden bytes and
// readers ignore padding, so this is harmless on the wire, but byte-exact comparisons (like the
// golden tests above) need a zeroed payload.
TEST(DdsIdlGolden, PaddingBytesAreLeftUnwritten) {
  const std::vector<std::size_t> pads = {18, 19, 38, 39, 45, 46, 47, 58, 59, 65,
                                         66, 67, 78, 79, 85, 86, 87, 93, 94, 95};
  std::vector<std::uint8_t> want = kGoldenCloudBytes;
  for (std::size_t pad : pads) {
    ASSERT_EQ(want[HandCdr::kHeader + pad], 0x00) << pad;
    want[HandCdr::kHeader + pad] = 0xaa;
  }
  sensor_msgs::msg::PointCloud2PubSubType type;
  PointCloud2 cloud = GoldenCloud();
  Payload dirty(static_cast<std::uint32_t>(kGoldenCloudBytes.size()));
  std::memset(dirty.data, 0xaa, dirty.max_size);
  ASSERT_TRUE(type.serialize(&cloud, &dirty));
  const std::vector<std::uint8_t> wire(dirty.data, dirty.data + dirty.length);
  EXPECT_EQ(wire, want) << Hex(wire);
  PointCloud2 back;
  ASSERT_EQ(Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(wire, back), Decode::kOk);
  ExpectSame(back, cloud);
}

// ---------------------------------------------------------------------------------------------
// 3. Input from other writers.

// A big-endian writer (encapsulation 00 00) is byte-swapped on read.
TEST(DdsIdlForeignInput, BigEndianEncapsulationIsSwapped) {
  const std::vector<std::uint8_t> be = {0x00, 0x00, 0x00, 0x00,   // CDR_BE
                                        0x65, 0x53, 0xf1, 0x00,   // sec = 1700000000
                                        0x07, 0x5b, 0xcd, 0x15};  // nanosec = 123456789
  Time t;
  ASSERT_EQ(Deserialize<builtin_interfaces::msg::TimePubSubType>(be, t), Decode::kOk);
  EXPECT_EQ(t.sec(), 1700000000);
  EXPECT_EQ(t.nanosec(), 123456789u);
}

// Newer Fast DDS / Cyclone writers pad the payload to a multiple of 4 and record the pad count
// in the option bytes; trailing pad bytes and non-zero options must be accepted.
TEST(DdsIdlForeignInput, TrailingPaddingAndOptionBytesAreAccepted) {
  std::vector<std::uint8_t> padded = kGoldenCloudBytes;
  padded[3] = 0x03;
  padded.insert(padded.end(), {0x00, 0x00, 0x00});
  ASSERT_EQ(padded.size() % 4, 0u);
  PointCloud2 cloud;
  ASSERT_EQ(Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(padded, cloud), Decode::kOk);
  ExpectSame(cloud, GoldenCloud());
}

// ---------------------------------------------------------------------------------------------
// 4. Truncated and corrupted payloads.

// Every strict prefix of a valid payload (including the empty one and those cutting the
// encapsulation header) makes deserialize() return false: fastcdr throws
// NotEnoughMemoryException and the generated PubSubType catches it. Nothing escapes, nothing
// reads past the buffer (each prefix has its own exactly-sized allocation, checked under ASan).
template <class PS>
void ExpectEveryPrefixRejected(const std::vector<std::uint8_t>& full) {
  for (std::size_t len = 0; len < full.size(); ++len) {
    const std::vector<std::uint8_t> prefix(full.begin(),
                                           full.begin() + static_cast<std::ptrdiff_t>(len));
    typename PS::type out;
    EXPECT_EQ(Deserialize<PS>(prefix, out), Decode::kFalse) << "prefix length " << len;
  }
  typename PS::type out;
  EXPECT_EQ(Deserialize<PS>(full, out), Decode::kOk);
}

TEST(DdsIdlTruncated, EveryPointCloud2PrefixIsRejected) {
  ExpectEveryPrefixRejected<sensor_msgs::msg::PointCloud2PubSubType>(kGoldenCloudBytes);
}

TEST(DdsIdlTruncated, EveryOdometryPrefixIsRejected) {
  ExpectEveryPrefixRejected<nav_msgs::msg::OdometryPubSubType>(HandEncodeOdometry());
}

void PutU32(std::vector<std::uint8_t>& bytes, std::size_t data_offset, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) {
    bytes[HandCdr::kHeader + data_offset + static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(v >> (8 * i));
  }
}

// Absurd lengths and counts are rejected before anything is allocated for them.
TEST(DdsIdlCorrupt, HugeLengthsAndCountsReturnFalse) {
  for (std::size_t offset : {std::size_t{8}, std::size_t{28}, std::size_t{32}, std::size_t{104}}) {
    for (std::uint32_t v : {0xffffffffU, 0x7fffffffU, 134U}) {
      std::vector<std::uint8_t> bad = kGoldenCloudBytes;
      PutU32(bad, offset,
             v);  // [8] frame_id length, [28] fields count, [32] name length, [104] data count
      PointCloud2 out;
      EXPECT_EQ(Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(bad, out), Decode::kFalse)
          << "offset " << offset << " value " << v;
    }
  }
}

// A boolean byte other than 0/1 makes fastcdr throw BadParamException, which the generated
// deserialize() does NOT catch (it only catches NotEnoughMemoryException): callers feeding
// untrusted bytes to deserialize() must catch eprosima::fastcdr::exception::Exception.
TEST(DdsIdlCorrupt, InvalidBooleanThrowsBadParamOutOfDeserialize) {
  std::vector<std::uint8_t> bad = kGoldenCloudBytes;
  bad[HandCdr::kHeader + 132] = 0x02;  // is_dense
  sensor_msgs::msg::PointCloud2PubSubType type;
  Payload payload(static_cast<std::uint32_t>(bad.size()));
  std::memcpy(payload.data, bad.data(), bad.size());
  payload.length = static_cast<std::uint32_t>(bad.size());
  PointCloud2 out;
  EXPECT_THROW(type.deserialize(&payload, &out), eprosima::fastcdr::exception::BadParamException);
}

// A non-zero first encapsulation byte is likewise a BadParamException that escapes.
TEST(DdsIdlCorrupt, BadEncapsulationThrowsBadParamOutOfDeserialize) {
  std::vector<std::uint8_t> bad = kGoldenCloudBytes;
  bad[0] = 0x01;
  PointCloud2 out;
  EXPECT_EQ(Deserialize<sensor_msgs::msg::PointCloud2PubSubType>(bad, out),
            Decode::kFastCdrException);
}

}  // namespace
}  // namespace voxtrav::test

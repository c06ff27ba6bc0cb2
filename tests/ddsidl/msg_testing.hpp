// Shared helpers for the ddsidl wire tests: serialize / deserialize through the generated
// PubSubTypes, and field-by-field comparison of every generated message type (independent of the
// generated operator==, which the round-trip tests check separately).
#pragma once

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "builtin_interfaces/msg/TimePubSubTypes.h"
#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "diagnostic_msgs/msg/DiagnosticStatusPubSubTypes.h"
#include "diagnostic_msgs/msg/KeyValuePubSubTypes.h"
#include "geometry_msgs/msg/PointPubSubTypes.h"
#include "geometry_msgs/msg/PosePubSubTypes.h"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "geometry_msgs/msg/PoseWithCovariancePubSubTypes.h"
#include "geometry_msgs/msg/QuaternionPubSubTypes.h"
#include "geometry_msgs/msg/TransformPubSubTypes.h"
#include "geometry_msgs/msg/TransformStampedPubSubTypes.h"
#include "geometry_msgs/msg/TwistPubSubTypes.h"
#include "geometry_msgs/msg/TwistWithCovariancePubSubTypes.h"
#include "geometry_msgs/msg/Vector3PubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "nav_msgs/msg/PathPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "sensor_msgs/msg/PointFieldPubSubTypes.h"
#include "std_msgs/msg/HeaderPubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"

namespace voxtrav::test {

using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;

// Serializes `msg` with PubSubType `PS` into a zero-initialised payload sized by the type's own
// getSerializedSizeProvider() (what a Fast DDS DataWriter does for unbounded types), checking
// that the provider's size suffices and that the encapsulation is little-endian CDR.
template <class PS>
std::vector<std::uint8_t> Serialize(const typename PS::type& msg) {
  PS ps;
  auto* src = const_cast<typename PS::type*>(&msg);
  const std::uint32_t provided = ps.getSerializedSizeProvider(src)();
  Payload payload(provided);
  EXPECT_TRUE(ps.serialize(src, &payload)) << ps.getName();
  EXPECT_GE(provided, payload.length) << ps.getName();
  EXPECT_EQ(payload.encapsulation, CDR_LE) << ps.getName();
  if (ps.is_bounded()) {
    EXPECT_GE(ps.m_typeSize, payload.length) << ps.getName();
  }
  return {payload.data, payload.data + payload.length};
}

// Result of feeding raw bytes to PS::deserialize.
enum class Decode { kOk, kFalse, kFastCdrException, kOtherException };

// Copies `bytes` into a payload whose buffer is exactly that long (so AddressSanitizer catches any
// read past it) and deserializes into `out`. Exceptions escaping the PubSubType are reported, not
// propagated, so callers can assert which outcome happens.
template <class PS>
Decode Deserialize(const std::vector<std::uint8_t>& bytes, typename PS::type& out) {
  PS ps;
  Payload payload(static_cast<std::uint32_t>(bytes.empty() ? 1 : bytes.size()));
  if (!bytes.empty()) {
    std::memcpy(payload.data, bytes.data(), bytes.size());
  }
  payload.length = static_cast<std::uint32_t>(bytes.size());
  try {
    return ps.deserialize(&payload, &out) ? Decode::kOk : Decode::kFalse;
  } catch (const eprosima::fastcdr::exception::Exception&) {
    return Decode::kFastCdrException;
  } catch (...) {
    return Decode::kOtherException;
  }
}

// Exact comparison of doubles by bit pattern (distinguishes -0.0 from 0.0).
inline std::uint64_t Bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

inline void ExpectSame(const builtin_interfaces::msg::Time& a,
                       const builtin_interfaces::msg::Time& b) {
  EXPECT_EQ(a.sec(), b.sec());
  EXPECT_EQ(a.nanosec(), b.nanosec());
}
inline void ExpectSame(const std_msgs::msg::Header& a, const std_msgs::msg::Header& b) {
  ExpectSame(a.stamp(), b.stamp());
  EXPECT_EQ(a.frame_id(), b.frame_id());
}
inline void ExpectSame(const sensor_msgs::msg::PointField& a,
                       const sensor_msgs::msg::PointField& b) {
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.offset(), b.offset());
  EXPECT_EQ(a.datatype(), b.datatype());
  EXPECT_EQ(a.count(), b.count());
}
inline void ExpectSame(const sensor_msgs::msg::PointCloud2& a,
                       const sensor_msgs::msg::PointCloud2& b) {
  ExpectSame(a.header(), b.header());
  EXPECT_EQ(a.height(), b.height());
  EXPECT_EQ(a.width(), b.width());
  ASSERT_EQ(a.fields().size(), b.fields().size());
  for (std::size_t i = 0; i < a.fields().size(); ++i) {
    ExpectSame(a.fields()[i], b.fields()[i]);
  }
  EXPECT_EQ(a.is_bigendian(), b.is_bigendian());
  EXPECT_EQ(a.point_step(), b.point_step());
  EXPECT_EQ(a.row_step(), b.row_step());
  EXPECT_TRUE(a.data() == b.data())
      << "data differs (" << a.data().size() << " vs " << b.data().size() << " bytes)";
  EXPECT_EQ(a.is_dense(), b.is_dense());
}
inline void ExpectSame(const sensor_msgs::msg::JointState& a,
                       const sensor_msgs::msg::JointState& b) {
  ExpectSame(a.header(), b.header());
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.position(), b.position());  // bit-exact doubles (no NaN in the tests' values)
  EXPECT_EQ(a.velocity(), b.velocity());
  EXPECT_EQ(a.effort(), b.effort());
}
inline void ExpectSame(const geometry_msgs::msg::Vector3& a, const geometry_msgs::msg::Vector3& b) {
  EXPECT_EQ(Bits(a.x()), Bits(b.x()));
  EXPECT_EQ(Bits(a.y()), Bits(b.y()));
  EXPECT_EQ(Bits(a.z()), Bits(b.z()));
}
inline void ExpectSame(const geometry_msgs::msg::Point& a, const geometry_msgs::msg::Point& b) {
  EXPECT_EQ(Bits(a.x()), Bits(b.x()));
  EXPECT_EQ(Bits(a.y()), Bits(b.y()));
  EXPECT_EQ(Bits(a.z()), Bits(b.z()));
}
inline void ExpectSame(const geometry_msgs::msg::Quaternion& a,
                       const geometry_msgs::msg::Quaternion& b) {
  EXPECT_EQ(Bits(a.x()), Bits(b.x()));
  EXPECT_EQ(Bits(a.y()), Bits(b.y()));
  EXPECT_EQ(Bits(a.z()), Bits(b.z()));
  EXPECT_EQ(Bits(a.w()), Bits(b.w()));
}
inline void ExpectSame(const geometry_msgs::msg::Pose& a, const geometry_msgs::msg::Pose& b) {
  ExpectSame(a.position(), b.position());
  ExpectSame(a.orientation(), b.orientation());
}
inline void ExpectSame(const geometry_msgs::msg::PoseStamped& a,
                       const geometry_msgs::msg::PoseStamped& b) {
  ExpectSame(a.header(), b.header());
  ExpectSame(a.pose(), b.pose());
}
inline void ExpectSameCovariance(const std::array<double, 36>& a, const std::array<double, 36>& b) {
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(Bits(a[i]), Bits(b[i])) << "covariance[" << i << "]";
  }
}
inline void ExpectSame(const geometry_msgs::msg::PoseWithCovariance& a,
                       const geometry_msgs::msg::PoseWithCovariance& b) {
  ExpectSame(a.pose(), b.pose());
  ExpectSameCovariance(a.covariance(), b.covariance());
}
inline void ExpectSame(const geometry_msgs::msg::Twist& a, const geometry_msgs::msg::Twist& b) {
  ExpectSame(a.linear(), b.linear());
  ExpectSame(a.angular(), b.angular());
}
inline void ExpectSame(const geometry_msgs::msg::TwistWithCovariance& a,
                       const geometry_msgs::msg::TwistWithCovariance& b) {
  ExpectSame(a.twist(), b.twist());
  ExpectSameCovariance(a.covariance(), b.covariance());
}
inline void ExpectSame(const geometry_msgs::msg::Transform& a,
                       const geometry_msgs::msg::Transform& b) {
  ExpectSame(a.translation(), b.translation());
  ExpectSame(a.rotation(), b.rotation());
}
inline void ExpectSame(const geometry_msgs::msg::TransformStamped& a,
                       const geometry_msgs::msg::TransformStamped& b) {
  ExpectSame(a.header(), b.header());
  EXPECT_EQ(a.child_frame_id(), b.child_frame_id());
  ExpectSame(a.transform(), b.transform());
}
inline void ExpectSame(const nav_msgs::msg::Odometry& a, const nav_msgs::msg::Odometry& b) {
  ExpectSame(a.header(), b.header());
  EXPECT_EQ(a.child_frame_id(), b.child_frame_id());
  ExpectSame(a.pose(), b.pose());
  ExpectSame(a.twist(), b.twist());
}
inline void ExpectSame(const nav_msgs::msg::Path& a, const nav_msgs::msg::Path& b) {
  ExpectSame(a.header(), b.header());
  ASSERT_EQ(a.poses().size(), b.poses().size());
  for (std::size_t i = 0; i < a.poses().size(); ++i) {
    ExpectSame(a.poses()[i], b.poses()[i]);
  }
}
inline void ExpectSame(const tf2_msgs::msg::TFMessage& a, const tf2_msgs::msg::TFMessage& b) {
  ASSERT_EQ(a.transforms().size(), b.transforms().size());
  for (std::size_t i = 0; i < a.transforms().size(); ++i) {
    ExpectSame(a.transforms()[i], b.transforms()[i]);
  }
}
inline void ExpectSame(const diagnostic_msgs::msg::KeyValue& a,
                       const diagnostic_msgs::msg::KeyValue& b) {
  EXPECT_EQ(a.key(), b.key());
  EXPECT_EQ(a.value(), b.value());
}
inline void ExpectSame(const diagnostic_msgs::msg::DiagnosticStatus& a,
                       const diagnostic_msgs::msg::DiagnosticStatus& b) {
  EXPECT_EQ(a.level(), b.level());
  EXPECT_EQ(a.name(), b.name());
  EXPECT_EQ(a.message(), b.message());
  EXPECT_EQ(a.hardware_id(), b.hardware_id());
  ASSERT_EQ(a.values().size(), b.values().size());
  for (std::size_t i = 0; i < a.values().size(); ++i) {
    ExpectSame(a.values()[i], b.values()[i]);
  }
}
inline void ExpectSame(const diagnostic_msgs::msg::DiagnosticArray& a,
                       const diagnostic_msgs::msg::DiagnosticArray& b) {
  ExpectSame(a.header(), b.header());
  ASSERT_EQ(a.status().size(), b.status().size());
  for (std::size_t i = 0; i < a.status().size(); ++i) {
    ExpectSame(a.status()[i], b.status()[i]);
  }
}

}  // namespace voxtrav::test

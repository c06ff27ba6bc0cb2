// The DirectDecoders (safe_type.hpp) against the generated deserialize of the same type, for every
// type the daemon subscribes to that has one: PointCloud2, JointState, Odometry, PoseStamped,
// TFMessage.
//   - Same decoded message (compared by re-serializing both: NaN-safe) for random well-formed
//     messages of both byte orders, decoded one after another into one reused slot that grows and
//     shrinks, as a ring slot does;
//   - same acceptance for every truncation of a message combined with every single-byte
//     corruption to 0xff (lengths, counts, bools), and the same message where both accept;
//   - the point of decoding strings in place: a second decode of a message with long strings
//     (frame ids, joint names over libstdc++'s 15-byte small-string buffer) into the same slot
//     allocates nothing, while the generated code allocates for each long string every time
//     (the control that shows the count can fail).
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "alloc_counter.hpp"
#include "geometry_msgs/msg/PoseStampedPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/JointStatePubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/dds/safe_type.hpp"

namespace voxtrav::dds {
namespace {

using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;
using Rng = std::mt19937;

template <typename PS>
Payload SerializeMsg(const typename PS::type& m, bool big_endian) {
  PS gen;
  Payload p(gen.getSerializedSizeProvider(const_cast<typename PS::type*>(&m))() + 8);
  eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(p.data), p.max_size);
  eprosima::fastcdr::Cdr ser(fb,
                             big_endian ? eprosima::fastcdr::Cdr::BIG_ENDIANNESS
                                        : eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  ser.serialize_encapsulation();
  m.serialize(ser);
  p.length = static_cast<std::uint32_t>(ser.getSerializedDataLength());
  return p;
}

// The message as little-endian CDR bytes: equal bytes <=> equal fields, NaN payloads included.
template <typename PS>
std::vector<std::uint8_t> Bytes(const typename PS::type& m) {
  const Payload p = SerializeMsg<PS>(m, false);
  return {p.data, p.data + p.length};
}

// The generated code's verdict, with its escaping exceptions counted as refusals.
template <typename PS>
bool GeneratedDecode(Payload* p, typename PS::type* out) {
  PS gen;
  try {
    return gen.deserialize(p, out);
  } catch (...) {
    return false;
  }
}

std::string RandomName(Rng* rng, std::size_t max_len) {
  std::string s((*rng)() % (max_len + 1), 'a');
  for (char& c : s) c = static_cast<char>('a' + (*rng)() % 26);
  return s;
}

double RandomDouble(Rng* rng) { return std::uniform_real_distribution<double>(-100, 100)(*rng); }

void RandomHeader(Rng* rng, std_msgs::msg::Header* h) {
  h->stamp().sec(static_cast<std::int32_t>((*rng)()));
  h->stamp().nanosec((*rng)() % 1000000000u);
  h->frame_id(RandomName(rng, 40));
}

void RandomPose(Rng* rng, geometry_msgs::msg::Pose* p) {
  p->position().x(RandomDouble(rng));
  p->position().y(RandomDouble(rng));
  p->position().z(RandomDouble(rng));
  p->orientation().w(RandomDouble(rng));
  p->orientation().z(RandomDouble(rng));
}

// `size` scales the message: bytes of a cloud, joints, transforms.
sensor_msgs::msg::PointCloud2 RandomCloud(Rng* rng, std::size_t bytes) {
  sensor_msgs::msg::PointCloud2 m;
  RandomHeader(rng, &m.header());
  m.height(1);
  m.width(static_cast<std::uint32_t>(bytes / 16));
  const std::size_t nfields = (*rng)() % 6;
  for (std::size_t i = 0; i < nfields; ++i) {
    sensor_msgs::msg::PointField f;
    f.name(RandomName(rng, 24));
    f.offset(static_cast<std::uint32_t>(4 * i));
    f.datatype(static_cast<std::uint8_t>(1 + (*rng)() % 8));
    f.count(1);
    m.fields().push_back(f);
  }
  m.is_bigendian(((*rng)() & 1u) != 0);
  m.point_step(16);
  m.row_step(static_cast<std::uint32_t>(bytes));
  m.data().resize(bytes);
  for (auto& b : m.data()) b = static_cast<std::uint8_t>((*rng)());
  m.is_dense(((*rng)() & 1u) != 0);
  return m;
}

sensor_msgs::msg::JointState RandomJoints(Rng* rng, std::size_t joints) {
  sensor_msgs::msg::JointState m;
  RandomHeader(rng, &m.header());
  for (std::size_t i = 0; i < joints; ++i) m.name().push_back(RandomName(rng, 32));
  // ROS allows position, velocity and effort to be empty or as long as name.
  for (auto* v : {&m.position(), &m.velocity(), &m.effort()}) {
    if ((*rng)() % 3 != 0) {
      for (std::size_t i = 0; i < joints; ++i) v->push_back(RandomDouble(rng));
    }
  }
  return m;
}

nav_msgs::msg::Odometry RandomOdometry(Rng* rng, std::size_t) {
  nav_msgs::msg::Odometry m;
  RandomHeader(rng, &m.header());
  m.child_frame_id(RandomName(rng, 40));
  RandomPose(rng, &m.pose().pose());
  for (double& c : m.pose().covariance()) c = RandomDouble(rng);
  m.twist().twist().linear().x(RandomDouble(rng));
  m.twist().twist().angular().z(RandomDouble(rng));
  for (double& c : m.twist().covariance()) c = RandomDouble(rng);
  return m;
}

geometry_msgs::msg::PoseStamped RandomPoseStamped(Rng* rng, std::size_t) {
  geometry_msgs::msg::PoseStamped m;
  RandomHeader(rng, &m.header());
  RandomPose(rng, &m.pose());
  return m;
}

tf2_msgs::msg::TFMessage RandomTf(Rng* rng, std::size_t transforms) {
  tf2_msgs::msg::TFMessage m;
  for (std::size_t i = 0; i < transforms; ++i) {
    geometry_msgs::msg::TransformStamped t;
    RandomHeader(rng, &t.header());
    t.child_frame_id(RandomName(rng, 40));
    t.transform().translation().x(RandomDouble(rng));
    t.transform().rotation().w(RandomDouble(rng));
    m.transforms().push_back(t);
  }
  return m;
}

template <typename PS>
struct Case;
template <>
struct Case<sensor_msgs::msg::PointCloud2PubSubType> {
  static constexpr auto Random = RandomCloud;
  static constexpr std::size_t kSizes[] = {0, 1, 3, 4, 7, 64, 1000, 65536, 200000, 5, 65536, 0, 17};
  static constexpr std::size_t kSmall = 40;
};
template <>
struct Case<sensor_msgs::msg::JointStatePubSubType> {
  static constexpr auto Random = RandomJoints;
  static constexpr std::size_t kSizes[] = {0, 1, 12, 3, 64, 12, 0, 7};
  static constexpr std::size_t kSmall = 3;
};
template <>
struct Case<nav_msgs::msg::OdometryPubSubType> {
  static constexpr auto Random = RandomOdometry;
  static constexpr std::size_t kSizes[] = {0, 0, 0, 0, 0, 0};
  static constexpr std::size_t kSmall = 0;
};
template <>
struct Case<geometry_msgs::msg::PoseStampedPubSubType> {
  static constexpr auto Random = RandomPoseStamped;
  static constexpr std::size_t kSizes[] = {0, 0, 0, 0, 0, 0};
  static constexpr std::size_t kSmall = 0;
};
template <>
struct Case<tf2_msgs::msg::TFMessagePubSubType> {
  static constexpr auto Random = RandomTf;
  static constexpr std::size_t kSizes[] = {0, 1, 5, 2, 64, 1, 0, 3};
  static constexpr std::size_t kSmall = 2;
};

template <typename PS>
class DirectDecode : public ::testing::Test {};
using DecodedTypes =
    ::testing::Types<sensor_msgs::msg::PointCloud2PubSubType, sensor_msgs::msg::JointStatePubSubType,
                     nav_msgs::msg::OdometryPubSubType, geometry_msgs::msg::PoseStampedPubSubType,
                     tf2_msgs::msg::TFMessagePubSubType>;
TYPED_TEST_SUITE(DirectDecode, DecodedTypes);

TYPED_TEST(DirectDecode, MatchesGeneratedCode) {
  using PS = TypeParam;
  SafePubSubType<PS> safe;
  static_assert(DirectDecoder<PS>::kDefined);
  Rng rng(7);
  typename PS::type slot;  // reused, like a ring slot
  for (const bool big_endian : {false, true}) {
    for (const std::size_t size : Case<PS>::kSizes) {
      const typename PS::type m = Case<PS>::Random(&rng, size);
      Payload a = SerializeMsg<PS>(m, big_endian);
      Payload b = SerializeMsg<PS>(m, big_endian);
      typename PS::type expected;
      ASSERT_TRUE(GeneratedDecode<PS>(&a, &expected)) << size;
      ASSERT_EQ(Bytes<PS>(expected), Bytes<PS>(m)) << size;
      ASSERT_TRUE(safe.deserialize(&b, &slot)) << size << (big_endian ? " BE" : " LE");
      EXPECT_EQ(Bytes<PS>(slot), Bytes<PS>(expected)) << size << (big_endian ? " BE" : " LE");
      EXPECT_EQ(b.encapsulation, a.encapsulation);
    }
  }
  EXPECT_EQ(safe.undecodable(), 0u);
}

TYPED_TEST(DirectDecode, RefusesWhatGeneratedCodeRefuses) {
  using PS = TypeParam;
  SafePubSubType<PS> safe;
  Rng rng(11);
  typename PS::type slot;
  for (const bool big_endian : {false, true}) {
    const typename PS::type m = Case<PS>::Random(&rng, Case<PS>::kSmall);
    const Payload whole = SerializeMsg<PS>(m, big_endian);
    std::uint64_t refused = 0;
    // Every truncation, and every single-byte corruption to 0xff (lengths, bools, counts).
    for (std::uint32_t cut = 0; cut <= whole.length; ++cut) {
      for (std::int64_t flip = -1; flip < static_cast<std::int64_t>(cut); ++flip) {
        Payload a(whole.length + 1);
        Payload b(whole.length + 1);
        std::memcpy(a.data, whole.data, cut);
        if (flip >= 0) a.data[flip] = 0xff;
        std::memcpy(b.data, a.data, cut);
        a.length = b.length = cut;
        typename PS::type expected;
        const bool want = GeneratedDecode<PS>(&a, &expected);
        const bool got = safe.deserialize(&b, &slot);
        ASSERT_EQ(got, want) << "cut " << cut << " flip " << flip;
        if (want) {
          ASSERT_EQ(Bytes<PS>(slot), Bytes<PS>(expected)) << "cut " << cut << " flip " << flip;
        }
        if (!got) ++refused;
      }
    }
    EXPECT_GT(refused, 0u);
  }
}

// A message whose every string is 40 bytes (over libstdc++'s 15-byte small-string buffer).
template <typename PS>
typename PS::type LongStrings() {
  Rng rng(3);
  typename PS::type m = Case<PS>::Random(&rng, 4);
  const std::string name(40, 'n');
  if constexpr (std::is_same_v<PS, tf2_msgs::msg::TFMessagePubSubType>) {
    for (auto& t : m.transforms()) {
      t.header().frame_id(name);
      t.child_frame_id(name);
    }
  } else {
    m.header().frame_id(name);
    if constexpr (std::is_same_v<PS, sensor_msgs::msg::JointStatePubSubType>) {
      for (auto& n : m.name()) n = name;
    }
    if constexpr (std::is_same_v<PS, nav_msgs::msg::OdometryPubSubType>) m.child_frame_id(name);
    if constexpr (std::is_same_v<PS, sensor_msgs::msg::PointCloud2PubSubType>) {
      for (auto& f : m.fields()) f.name(name);
    }
  }
  return m;
}

TYPED_TEST(DirectDecode, RepeatedDecodeOfLongStringsAllocatesNothing) {
  using PS = TypeParam;
  const typename PS::type m = LongStrings<PS>();
  const Payload whole = SerializeMsg<PS>(m, false);
  SafePubSubType<PS> safe;
  typename PS::type slot;
  typename PS::type generated_slot;
  for (int pass = 0; pass < 3; ++pass) {
    Payload a(whole.length);
    Payload b(whole.length);
    std::memcpy(a.data, whole.data, whole.length);
    std::memcpy(b.data, whole.data, whole.length);
    a.length = b.length = whole.length;
    std::uint64_t direct = 0;
    std::uint64_t generated = 0;
    {
      test::AllocScope scope;
      ASSERT_TRUE(safe.deserialize(&a, &slot));
      direct = scope.allocations();
    }
    {
      test::AllocScope scope;
      ASSERT_TRUE(GeneratedDecode<PS>(&b, &generated_slot));
      generated = scope.allocations();
    }
    EXPECT_EQ(Bytes<PS>(slot), Bytes<PS>(m));
    if (pass == 0) {
      EXPECT_GT(direct, 0u);  // the first decode into an empty slot builds its strings
    } else {
      EXPECT_EQ(direct, 0u) << "pass " << pass;
      EXPECT_GT(generated, 0u) << "pass " << pass << ": the generated code's fresh strings";
    }
  }
}

}  // namespace
}  // namespace voxtrav::dds

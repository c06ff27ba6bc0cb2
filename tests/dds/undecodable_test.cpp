// Undecodable samples at the DDS boundary: bytes no generated type can decode (bad encapsulation,
// truncated, oversize lengths, a bool byte that is not 0/1, another type's bytes), published by
// any participant under the right ROS 2 type name, must be dropped and counted per topic, never
// end the process, and never cost the samples after them.
//
//   SafeType*      SafePubSubType<T>::deserialize on payloads, no DDS: every bad payload is
//                  refused (false, nothing thrown, counted once); valid ones decode exactly as the
//                  generated code decodes them.
//   FastDdsTake*   what Fast DDS 2.9 does when deserialize() returns false inside
//                  take_next_sample(): a raw DataReader with bad and good changes in its history.
//   Undecodable*   a voxtrav Subscriber fed by a raw-bytes writer over UDP: survives, counts each
//                  bad sample exactly once, delivers the valid sample after them, stays idle.
#include <dirent.h>
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "../ddsidl/hand_cdr.hpp"
#include "../ddsidl/msg_testing.hpp"
#include "alloc_counter.hpp"
#include "raw_bytes_type.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/safe_type.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;
using test::Decode;
using test::HandCdr;
using test::RawBytes;
using test::RawBytesType;
using Bytes = std::vector<std::uint8_t>;
using CloudType = sensor_msgs::msg::PointCloud2PubSubType;
using OdomType = nav_msgs::msg::OdometryPubSubType;
using PoseType = geometry_msgs::msg::PoseStampedPubSubType;
using RiskMapType = voxtrav_msgs::msg::RiskMapPubSubType;

// ---------------------------------------------------------------------------------------------
// Payloads.

struct CloudLayout {
  std::uint32_t frame_len = 0;     // 0: the real length
  std::uint32_t field_count = 0;   // 0: the real count
  std::uint32_t data_len = 0;      // 0: the real length
  std::uint8_t is_bigendian = 0;   // 2: not a bool
};

// A valid 4-point x/y/z float cloud, hand-encoded (CDR LE), with optional corruptions.
Bytes CloudBytes(const CloudLayout& l = {}) {
  HandCdr c;
  c.I32(7);
  c.U32(8);
  const std::string frame = "lidar_front";
  c.U32(l.frame_len ? l.frame_len : static_cast<std::uint32_t>(frame.size() + 1));
  c.Octets(Bytes(frame.begin(), frame.end()));
  c.U8(0);
  c.U32(1);  // height
  c.U32(4);  // width
  c.U32(l.field_count ? l.field_count : 3);
  const char* names[] = {"x", "y", "z"};
  for (std::uint32_t f = 0; f < 3; ++f) {
    c.Str(names[f]);
    c.U32(4 * f);
    c.U8(7);  // FLOAT32
    c.U32(1);
  }
  c.U8(l.is_bigendian);
  c.U32(12);  // point_step
  c.U32(48);  // row_step
  Bytes data;
  for (int i = 0; i < 12; ++i) test::AppendF32Le(data, 0.5f * static_cast<float>(i));
  c.U32(l.data_len ? l.data_len : static_cast<std::uint32_t>(data.size()));
  c.Octets(data);
  c.Bool(true);  // is_dense
  return c.bytes();
}

nav_msgs::msg::Odometry ValidOdom(double x) {
  nav_msgs::msg::Odometry m;
  m.header().frame_id("odom");
  m.header().stamp().sec(3);
  m.child_frame_id("base");
  m.pose().pose().position().x(x);
  m.pose().pose().orientation().w(1.0);
  return m;
}

geometry_msgs::msg::PoseStamped ValidPose() {
  geometry_msgs::msg::PoseStamped m;
  m.header().frame_id("map");
  m.pose().position().x(1.0);
  m.pose().position().y(0.1);
  m.pose().orientation().w(1.0);
  return m;
}

Bytes WithByte(Bytes b, std::size_t i, std::uint8_t v) {
  if (i < b.size()) b.data()[i] = v;
  return b;
}
Bytes Prefix(const Bytes& b, std::size_t n) { return Bytes(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n)); }

// Little-endian uint32 at payload offset `at` (header included).
Bytes WithU32(Bytes b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  return b;
}

struct BadCase {
  std::string name;
  Bytes bytes;
  bool over_dds = true;  // false: Fast DDS never hands it to deserialize() (an empty payload)
};

std::vector<BadCase> BadClouds() {
  const Bytes good = CloudBytes();
  return {
      {"bad_initial_byte", WithByte(good, 0, 0x01)},  // the user's crash
      {"bad_cdr_kind", WithByte(good, 1, 0x07)},
      {"shorter_than_header", Bytes{0x00, 0x01}},
      {"header_only", Prefix(good, 4)},
      {"truncated", Prefix(good, good.size() / 2)},
      {"huge_frame_id", CloudBytes({0xfffffff0u, 0, 0, 0})},
      {"huge_field_count", CloudBytes({0, 0xfffffff0u, 0, 0})},
      {"huge_data_length", CloudBytes({0, 0, 0x7fffffffu, 0})},
      {"bool_byte_2", CloudBytes({0, 0, 0, 2})},  // BadParamException from the body
      {"pose_stamped_bytes", test::Serialize<PoseType>(ValidPose())},
  };
}

std::vector<BadCase> BadOdoms() {
  const Bytes good = test::Serialize<OdomType>(ValidOdom(1.0));
  // Odometry: header {stamp(8), frame_id "odom" (4 + 5 -> child_frame_id length at 4 + 20)}.
  return {
      {"bad_initial_byte", WithByte(good, 0, 0x01)},
      {"bad_cdr_kind", WithByte(good, 1, 0x10)},
      {"empty", Bytes{}, false},
      {"truncated", Prefix(good, good.size() / 2)},
      {"huge_frame_id", WithU32(good, 4 + 8, 0xffffff00u)},
      {"huge_child_frame_id", WithU32(good, 4 + 20, 0x7fffffffu)},
      {"pose_stamped_bytes", test::Serialize<PoseType>(ValidPose())},
  };
}

test::Payload MakePayload(const Bytes& b) {
  test::Payload p(static_cast<std::uint32_t>(b.empty() ? 1 : b.size()));
  if (!b.empty()) std::memcpy(p.data, b.data(), b.size());
  p.length = static_cast<std::uint32_t>(b.size());
  return p;
}

// ---------------------------------------------------------------------------------------------
// SafePubSubType on payloads.

template <class PS>
void ExpectAllRefused(const std::vector<BadCase>& cases) {
  SafePubSubType<PS> safe;
  std::atomic<std::uint64_t> sink{0};
  const ScopedUndecodableSink scope(&sink);
  std::uint64_t n = 0;
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.name);
    typename PS::type out;
    EXPECT_EQ(test::Deserialize<SafePubSubType<PS>>(c.bytes, out), Decode::kFalse);
    test::Payload p = MakePayload(c.bytes);
    EXPECT_FALSE(safe.deserialize(&p, &out));
    ++n;
    EXPECT_EQ(safe.undecodable(), n);
    EXPECT_EQ(sink.load(), 2 * n);  // both refusals ran on this thread
  }
}

TEST(SafeType, RefusesEveryBadCloud) { ExpectAllRefused<CloudType>(BadClouds()); }
TEST(SafeType, RefusesEveryBadOdometry) { ExpectAllRefused<OdomType>(BadOdoms()); }

// Without the wrapper, the generated code lets these escape: what killed the daemon.
TEST(SafeType, GeneratedCodeThrowsWhereTheWrapperRefuses) {
  sensor_msgs::msg::PointCloud2 out;
  EXPECT_EQ(test::Deserialize<CloudType>(WithByte(CloudBytes(), 0, 0x01), out), Decode::kFastCdrException);
  EXPECT_EQ(test::Deserialize<CloudType>(CloudBytes({0, 0, 0, 2}), out), Decode::kFastCdrException);
}

// Valid samples decode exactly as the generated type decodes them.
TEST(SafeType, ValidSamplesDecodeAsBefore) {
  sensor_msgs::msg::PointCloud2 a, b;
  ASSERT_EQ(test::Deserialize<CloudType>(CloudBytes(), a), Decode::kOk);
  ASSERT_EQ(test::Deserialize<SafePubSubType<CloudType>>(CloudBytes(), b), Decode::kOk);
  EXPECT_EQ(a, b);
  EXPECT_EQ(b.width(), 4u);
  EXPECT_EQ(b.fields().size(), 3u);

  nav_msgs::msg::Odometry oa, ob;
  const Bytes odom = test::Serialize<OdomType>(ValidOdom(42.0));
  ASSERT_EQ(test::Deserialize<OdomType>(odom, oa), Decode::kOk);
  ASSERT_EQ(test::Deserialize<SafePubSubType<OdomType>>(odom, ob), Decode::kOk);
  EXPECT_EQ(oa, ob);
  EXPECT_EQ(ob.pose().pose().position().x(), 42.0);

  // Big-endian CDR (kind byte 0) is as acceptable as little-endian.
  sensor_msgs::msg::PointCloud2PubSubType gen;
  auto* src = &a;
  test::Payload be(gen.getSerializedSizeProvider(src)());
  {
    eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(be.data), be.max_size);
    eprosima::fastcdr::Cdr ser(fb, eprosima::fastcdr::Cdr::BIG_ENDIANNESS, eprosima::fastcdr::Cdr::DDS_CDR);
    ser.serialize_encapsulation();
    a.serialize(ser);
    be.length = static_cast<std::uint32_t>(ser.getSerializedDataLength());
  }
  ASSERT_EQ(be.data[1], 0x00);
  SafePubSubType<CloudType> safe;
  sensor_msgs::msg::PointCloud2 c;
  EXPECT_TRUE(safe.deserialize(&be, &c));
  EXPECT_EQ(a, c);
  EXPECT_EQ(safe.undecodable(), 0u);
}

// The same name, size and data-sharing traits as the generated type: nothing changes on the wire.
TEST(SafeType, KeepsTheGeneratedTypeIdentity) {
  RiskMapType gen;
  SafePubSubType<RiskMapType> safe;
  EXPECT_STREQ(safe.getName(), gen.getName());
  EXPECT_STREQ(safe.getName(), "voxtrav_msgs::msg::dds_::RiskMap_");
  EXPECT_EQ(safe.m_typeSize, gen.m_typeSize);
  EXPECT_EQ(safe.is_bounded(), gen.is_bounded());
  EXPECT_EQ(safe.is_plain(), gen.is_plain());
  EXPECT_STREQ(SafePubSubType<CloudType>().getName(), "sensor_msgs::msg::dds_::PointCloud2_");
}

voxtrav_msgs::msg::RiskMap ValidRiskMap() {
  voxtrav_msgs::msg::RiskMap m;
  m.frame_id("odom");
  m.channel_count(3);
  for (const char* n : {"risk", "slip", "step"}) m.channel_names().emplace_back(n);
  m.voxels().resize(2);
  m.voxels()[1].x(5);
  m.risk() = {1, 2, 3, 4, 5, 6};
  return m;
}

// RiskMap's generated code resize()s channel_names to the wire count before reading any element:
// a count the payload cannot hold is refused before anything is allocated for it.
TEST(SafeType, RiskMapHugeChannelCountIsRefusedWithoutAllocating) {
  const voxtrav_msgs::msg::RiskMap valid = ValidRiskMap();
  const Bytes good = test::Serialize<RiskMapType>(valid);
  voxtrav_msgs::msg::RiskMap out;
  ASSERT_EQ(test::Deserialize<SafePubSubType<RiskMapType>>(good, out), Decode::kOk);
  EXPECT_EQ(out, valid);
  // stamp 8, frame_id "odom" 4 + 5 (+3 pad), 9 x 4, channel_count 1 (+3 pad): count at 4 + 60.
  const std::size_t at = 4 + 60;
  ASSERT_EQ(good[at], 3);
  SafePubSubType<RiskMapType> safe;
  for (std::uint32_t count : {0x10000000u, 0xffffffffu, static_cast<std::uint32_t>(good.size())}) {
    SCOPED_TRACE(count);
    test::Payload p = MakePayload(WithU32(good, at, count));
    test::AllocScope scope;
    EXPECT_FALSE(safe.deserialize(&p, &out));
    EXPECT_EQ(scope.allocations(), 0u);
  }
  // The largest count the payload could hold passes the pre-check and fails in the generated code.
  test::Payload p = MakePayload(WithU32(good, at, static_cast<std::uint32_t>((good.size() - at - 4) / 4)));
  EXPECT_FALSE(safe.deserialize(&p, &out));
  EXPECT_EQ(safe.undecodable(), 4u);
}

// A refused encapsulation header costs no allocation and no exception.
TEST(SafeType, HeaderRefusalDoesNotAllocate) {
  SafePubSubType<CloudType> safe;
  sensor_msgs::msg::PointCloud2 out;
  test::Payload p = MakePayload(WithByte(CloudBytes(), 0, 0x01));
  test::AllocScope scope;
  EXPECT_FALSE(safe.deserialize(&p, &out));
  EXPECT_EQ(scope.allocations(), 0u);
}

// Counts land in the sink of the thread that deserialized, and only there.
TEST(SafeType, SinkIsPerThreadAndNests) {
  SafePubSubType<OdomType> safe;
  std::atomic<std::uint64_t> outer{0}, inner{0}, other{0};
  nav_msgs::msg::Odometry out;
  test::Payload bad = MakePayload(Bytes{0x01, 0x01, 0x00, 0x00});
  {
    const ScopedUndecodableSink a(&outer);
    EXPECT_FALSE(safe.deserialize(&bad, &out));
    {
      const ScopedUndecodableSink b(&inner);
      EXPECT_FALSE(safe.deserialize(&bad, &out));
    }
    EXPECT_FALSE(safe.deserialize(&bad, &out));
    std::thread([&] {
      const ScopedUndecodableSink c(&other);
      test::Payload b2 = MakePayload(Bytes{0x01});
      nav_msgs::msg::Odometry o2;
      EXPECT_FALSE(safe.deserialize(&b2, &o2));
    }).join();
  }
  EXPECT_FALSE(safe.deserialize(&bad, &out));  // no sink: the type's total only
  EXPECT_EQ(outer.load(), 2u);
  EXPECT_EQ(inner.load(), 1u);
  EXPECT_EQ(other.load(), 1u);
  EXPECT_EQ(safe.undecodable(), 5u);
}

// ---------------------------------------------------------------------------------------------
// Over DDS.

// Clear of the other DDS tests' domains (42, 72, 76-78, 93, 100-229, 231); topics carry the pid.
int TestDomain() { return 80 + static_cast<int>(getpid() % 12); }
std::string TopicName(const char* base) { return std::string("/test/undecodable/") + base + "_" + std::to_string(getpid()); }

std::unique_ptr<Participant> MakeParticipant(const char* name) {
  static const bool once = [] {
    Participant::SetIntraprocessDelivery(false);  // every sample crosses the UDP loopback
    return true;
  }();
  (void)once;
  ParticipantOptions options;
  options.domain_id = TestDomain();
  options.name = name;
  options.transport = Transport::kUdpLoopback;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// A raw-bytes writer on its own participant: any participant in the domain.
class RawWriter : public test::RawWriter {
 public:
  RawWriter(const std::string& topic, const char* type_name, int depth)
      : test::RawWriter(MakeParticipant("raw_writer"), topic, type_name, depth) {}
};

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

// CPU time (user + system, seconds) of this process's thread named `name`; < 0 if none.
double ThreadCpuSeconds(const std::string& name) {
  DIR* dir = opendir("/proc/self/task");
  if (dir == nullptr) return -1;
  double result = -1;
  while (dirent* e = readdir(dir)) {
    if (e->d_name[0] == '.') continue;
    const std::string base = std::string("/proc/self/task/") + e->d_name;
    std::ifstream comm(base + "/comm");
    std::string n;
    std::getline(comm, n);
    if (n != name) continue;
    std::ifstream stat(base + "/stat");
    std::string line;
    std::getline(stat, line);
    std::istringstream rest(line.substr(line.rfind(')') + 2));
    std::string field;
    unsigned long long utime = 0, stime = 0;
    for (int i = 3; i <= 15; ++i) {
      rest >> field;
      if (i == 14) utime = std::stoull(field);
      if (i == 15) stime = std::stoull(field);
    }
    result = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  }
  closedir(dir);
  return result;
}

// What Fast DDS 2.9 does when TopicDataType::deserialize returns false inside take_next_sample:
// with [bad, bad, good, bad] in a reader's history, the first take skips (and removes) both bad
// changes and returns the good sample; the second removes the trailing bad change and returns
// NO_DATA; nothing is left to retry: each bad change is deserialized exactly once.
TEST(FastDdsTake, FalseFromDeserializeConsumesTheChangeAndMovesOn) {
  const std::string topic = TopicName("take_semantics");
  RawWriter raw(topic, "nav_msgs::msg::dds_::Odometry_", 8);
  auto sub_p = MakeParticipant("take_reader");
  fdds::Topic* t = nullptr;
  ASSERT_TRUE(sub_p->GetTopic(topic, fdds::TypeSupport(new SafePubSubType<OdomType>()), &t).ok());
  fdds::DataReaderQos qos = sub_p->ReaderQos(QosKind::kReliable);
  qos.history().depth = 8;
  fdds::DataReader* reader = sub_p->subscriber()->create_datareader(t, qos);
  ASSERT_NE(reader, nullptr);
  ASSERT_TRUE(raw.WaitForMatched(10s));
  ASSERT_TRUE(WaitFor(
      [&] {
        fdds::SubscriptionMatchedStatus st;
        reader->get_subscription_matched_status(st);
        return st.current_count >= 1;
      },
      10s));

  const Bytes good = test::Serialize<OdomType>(ValidOdom(42.0));
  const Bytes bad = WithByte(good, 0, 0x01);
  for (const Bytes* b : {&bad, &bad, &good, &bad}) ASSERT_TRUE(raw.Write(*b));
  ASSERT_TRUE(WaitFor([&] { return reader->get_unread_count() >= 4; }, 10s))
      << "unread " << reader->get_unread_count();

  std::atomic<std::uint64_t> undecodable{0};
  const ScopedUndecodableSink sink(&undecodable);
  nav_msgs::msg::Odometry msg;
  fdds::SampleInfo info;
  EXPECT_EQ(reader->take_next_sample(&msg, &info), eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  EXPECT_TRUE(info.valid_data);
  EXPECT_EQ(msg.pose().pose().position().x(), 42.0);
  EXPECT_EQ(undecodable.load(), 2u);
  EXPECT_EQ(reader->take_next_sample(&msg, &info), eprosima::fastrtps::types::ReturnCode_t::RETCODE_NO_DATA);
  EXPECT_EQ(undecodable.load(), 3u);
  EXPECT_EQ(reader->take_next_sample(&msg, &info), eprosima::fastrtps::types::ReturnCode_t::RETCODE_NO_DATA);
  EXPECT_EQ(undecodable.load(), 3u);
  EXPECT_EQ(reader->get_unread_count(), 0u);
  sub_p->subscriber()->delete_datareader(reader);
}

// A voxtrav Subscriber fed every bad payload, one at a time (reliable, lock-step: each is
// deserialized, none is replaced in the keep-last history untaken), then a valid sample.
template <class PS>
void ExpectSubscriberSurvives(const char* topic_base, const char* type_name, const std::vector<BadCase>& cases,
                              const Bytes& valid, const std::function<void(const typename PS::type&)>& check) {
  const std::string topic = TopicName(topic_base);
  RawWriter raw(topic, type_name, 1);
  auto sub_p = MakeParticipant("undecodable_sub");
  std::unique_ptr<Subscriber<PS>> sub;
  SubscriberOptions so;
  so.thread_name = std::string("ut-") + topic_base;
  ASSERT_TRUE(Subscriber<PS>::Create(*sub_p, topic, QosKind::kReliable, so, {}, &sub).ok());
  ASSERT_TRUE(raw.WaitForMatched(10s));
  ASSERT_TRUE(WaitFor([&] { return sub->matched() >= 1; }, 10s));

  std::uint64_t n = 0;
  for (const BadCase& c : cases) {
    if (!c.over_dds) continue;
    SCOPED_TRACE(c.name);
    ASSERT_TRUE(raw.Write(c.bytes));
    ++n;
    EXPECT_TRUE(WaitFor([&] { return sub->undecodable() >= n; }, 5s)) << "not counted";
    EXPECT_EQ(sub->received(), 0u);
  }
  ASSERT_TRUE(raw.Write(valid));
  ASSERT_TRUE(WaitFor([&] { return sub->received() >= 1; }, 5s)) << "the valid sample did not arrive";
  auto* s = sub->Acquire();
  ASSERT_NE(s, nullptr);
  check(s->msg);
  EXPECT_EQ(s->sequence, 1u);
  sub->Release();

  // Consumed once, never retried: the count stays exact and the take thread idles.
  const double cpu0 = ThreadCpuSeconds(so.thread_name);
  std::this_thread::sleep_for(1s);
  const double cpu1 = ThreadCpuSeconds(so.thread_name);
  EXPECT_EQ(sub->undecodable(), n);
  EXPECT_GE(n, cases.size() - 1);
  EXPECT_EQ(sub->received(), 1u);
  EXPECT_EQ(sub->take_errors(), 0u);
  EXPECT_EQ(sub->dropped(), 0u);
  ASSERT_GE(cpu0, 0.0) << "take thread '" << so.thread_name << "' not found";
  EXPECT_LT(cpu1 - cpu0, 0.2) << "the take thread is busy after undecodable samples";
}

TEST(Undecodable, PointCloud2SubscriberSurvivesCountsAndDelivers) {
  ExpectSubscriberSurvives<CloudType>("cloud", "sensor_msgs::msg::dds_::PointCloud2_", BadClouds(), CloudBytes(),
                                      [](const sensor_msgs::msg::PointCloud2& m) {
                                        EXPECT_EQ(m.header().frame_id(), "lidar_front");
                                        EXPECT_EQ(m.width(), 4u);
                                        EXPECT_EQ(m.data().size(), 48u);
                                      });
}

TEST(Undecodable, OdometrySubscriberSurvivesCountsAndDelivers) {
  ExpectSubscriberSurvives<OdomType>("odom", "nav_msgs::msg::dds_::Odometry_", BadOdoms(),
                                     test::Serialize<OdomType>(ValidOdom(42.0)),
                                     [](const nav_msgs::msg::Odometry& m) {
                                       EXPECT_EQ(m.pose().pose().position().x(), 42.0);
                                       EXPECT_EQ(m.child_frame_id(), "base");
                                     });
}

// Two subscribers of one type in one participant share the registered type; each counts only
// what arrived on its own topic.
TEST(Undecodable, CountsArePerTopic) {
  const std::string front = TopicName("front"), back = TopicName("back");
  RawWriter raw_front(front, "sensor_msgs::msg::dds_::PointCloud2_", 1);
  RawWriter raw_back(back, "sensor_msgs::msg::dds_::PointCloud2_", 1);
  auto sub_p = MakeParticipant("per_topic_sub");
  std::unique_ptr<Subscriber<CloudType>> sf, sb;
  ASSERT_TRUE(Subscriber<CloudType>::Create(*sub_p, front, QosKind::kReliable, {}, {}, &sf).ok());
  ASSERT_TRUE(Subscriber<CloudType>::Create(*sub_p, back, QosKind::kReliable, {}, {}, &sb).ok());
  ASSERT_TRUE(raw_front.WaitForMatched(10s) && raw_back.WaitForMatched(10s));
  ASSERT_TRUE(WaitFor([&] { return sf->matched() >= 1 && sb->matched() >= 1; }, 10s));
  const Bytes bad = WithByte(CloudBytes(), 0, 0x01);
  for (std::uint64_t i = 1; i <= 3; ++i) {
    ASSERT_TRUE(raw_front.Write(bad));
    ASSERT_TRUE(WaitFor([&] { return sf->undecodable() >= i; }, 5s));
  }
  ASSERT_TRUE(raw_back.Write(CloudBytes()));
  ASSERT_TRUE(WaitFor([&] { return sb->received() >= 1; }, 5s));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(sf->undecodable(), 3u);
  EXPECT_EQ(sb->undecodable(), 0u);
  EXPECT_EQ(sf->received(), 0u);
}

}  // namespace
}  // namespace voxtrav::dds

// In-process publish/subscribe over each transport (intraprocess delivery off, so every sample
// really crosses shared memory or the UDP loopback), with ROS 2 QoS semantics.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <thread>
#include <vector>

#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"

namespace voxtrav::dds {
namespace {

using CloudType = sensor_msgs::msg::PointCloud2PubSubType;
using OdomType = nav_msgs::msg::OdometryPubSubType;
using namespace std::chrono_literals;

// 100..149: clear of the client subscriber test (150..229).
int TestDomain() { return 100 + static_cast<int>(getpid() % 50); }

std::unique_ptr<Participant> MakeParticipant(Transport transport, const char* name) {
  static const bool once = [] {
    Participant::SetIntraprocessDelivery(false);
    return true;
  }();
  (void)once;
  ParticipantOptions options;
  options.domain_id = TestDomain();
  options.name = name;
  options.transport = transport;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// A 57,600-point, 32-byte-per-point cloud whose bytes encode `seq`.
void FillCloud(sensor_msgs::msg::PointCloud2* m, std::uint32_t seq) {
  m->header().frame_id("lidar_front");
  m->header().stamp().sec(static_cast<std::int32_t>(seq));
  m->header().stamp().nanosec(seq * 1000u);
  m->height(32);
  m->width(1800);
  m->point_step(32);
  m->row_step(32 * 1800);
  m->data().resize(static_cast<std::size_t>(32) * 1800 * 32);
  for (std::size_t i = 0; i < m->data().size(); ++i) {
    m->data()[i] = static_cast<std::uint8_t>((i * 31u + seq) & 0xffu);
  }
}

bool CloudMatches(const sensor_msgs::msg::PointCloud2& m) {
  const std::uint32_t seq = static_cast<std::uint32_t>(m.header().stamp().sec());
  if (m.header().stamp().nanosec() != seq * 1000u || m.header().frame_id() != "lidar_front") return false;
  if (m.data().size() != static_cast<std::size_t>(32) * 1800 * 32) return false;
  for (std::size_t i = 0; i < m.data().size(); i += 997) {
    if (m.data()[i] != static_cast<std::uint8_t>((i * 31u + seq) & 0xffu)) return false;
  }
  return true;
}

struct Case {
  Transport transport;
  QosKind qos;
  const char* name;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class CloudTransport : public ::testing::TestWithParam<Case> {};

TEST_P(CloudTransport, LargeCloudsArriveIntactAndInOrder) {
  const Case c = GetParam();
  auto pub_p = MakeParticipant(c.transport, "test_pub");
  auto sub_p = MakeParticipant(c.transport, "test_sub");
  ASSERT_TRUE(pub_p && sub_p);
  const std::string topic = std::string("/test/cloud_") + c.name;
  std::unique_ptr<Publisher<CloudType>> pub;
  ASSERT_TRUE(Publisher<CloudType>::Create(*pub_p, topic, c.qos, &pub).ok());
  std::unique_ptr<Subscriber<CloudType>> sub;
  SubscriberOptions so;
  so.ring_capacity = 8;
  ASSERT_TRUE(Subscriber<CloudType>::Create(*sub_p, topic, c.qos, so,
                                            [](sensor_msgs::msg::PointCloud2& m) {
                                              m.data().reserve(2u << 20);
                                            },
                                            &sub)
                  .ok());
  ASSERT_TRUE(pub->WaitForMatched(1, 10s)) << "no match over " << c.name;
  // Discovery is asymmetric: a reader drops data from a writer it has not matched yet.
  const auto match_deadline = std::chrono::steady_clock::now() + 10s;
  while (sub->matched() < 1 && std::chrono::steady_clock::now() < match_deadline) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GE(sub->matched(), 1) << "reader did not match over " << c.name;

  constexpr std::uint32_t kCount = 20;
  sensor_msgs::msg::PointCloud2 msg;
  std::uint32_t received = 0;
  std::uint32_t last_seq = 0;
  bool intact = true;
  // Lock-step: each cloud must arrive (within 2 s) before the next is written. Keep-last-1
  // reliable readers legitimately replace an untaken sample, so a free-running writer on a loaded
  // machine could lose clouds by design; rate and loss at 10 Hz are the dds_latency benchmark's job.
  for (std::uint32_t seq = 1; seq <= kCount; ++seq) {
    FillCloud(&msg, seq);
    ASSERT_TRUE(pub->Write(msg));
    const auto deadline = std::chrono::steady_clock::now() + 2s;
    while (received < seq && std::chrono::steady_clock::now() < deadline) {
      sub->WaitForData(50ms);
      while (auto* s = sub->Acquire()) {
        intact = intact && CloudMatches(s->msg);
        EXPECT_GT(static_cast<std::uint32_t>(s->msg.header().stamp().sec()), last_seq);
        last_seq = static_cast<std::uint32_t>(s->msg.header().stamp().sec());
        EXPECT_GT(s->receive_time_ns, 0);
        ++received;
      }
    }
    ASSERT_EQ(received, seq) << "cloud " << seq << " did not arrive over " << c.name;
  }
  EXPECT_TRUE(intact);
  EXPECT_EQ(received, kCount) << "lost clouds over " << c.name;
  EXPECT_EQ(sub->dropped(), 0u);
}

INSTANTIATE_TEST_SUITE_P(
    Transports, CloudTransport,
    ::testing::Values(Case{Transport::kSharedMemory, QosKind::kSensorData, "shm_best_effort"},
                      Case{Transport::kSharedMemory, QosKind::kReliable, "shm_reliable"},
                      Case{Transport::kUdpLoopback, QosKind::kSensorData, "udp_best_effort"},
                      Case{Transport::kUdpLoopback, QosKind::kReliable, "udp_reliable"}),
    [](const ::testing::TestParamInfo<Case>& param_info) { return std::string(param_info.param.name); });

// ROS 2 semantics: a best-effort writer never matches a reliable reader; a reliable writer
// matches a best-effort reader.
TEST(PubSub, BestEffortWriterDoesNotMatchReliableReader) {
  auto p = MakeParticipant(Transport::kSharedMemory, "test_qos");
  std::unique_ptr<Publisher<OdomType>> be_pub;
  std::unique_ptr<Subscriber<OdomType>> rel_sub;
  ASSERT_TRUE(Publisher<OdomType>::Create(*p, "/test/qos_a", QosKind::kSensorData, &be_pub).ok());
  ASSERT_TRUE(Subscriber<OdomType>::Create(*p, "/test/qos_a", QosKind::kReliable, {}, {}, &rel_sub).ok());
  std::unique_ptr<Publisher<OdomType>> rel_pub;
  std::unique_ptr<Subscriber<OdomType>> be_sub;
  ASSERT_TRUE(Publisher<OdomType>::Create(*p, "/test/qos_b", QosKind::kReliable, &rel_pub).ok());
  ASSERT_TRUE(Subscriber<OdomType>::Create(*p, "/test/qos_b", QosKind::kSensorData, {}, {}, &be_sub).ok());
  EXPECT_TRUE(rel_pub->WaitForMatched(1, 5s));
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(be_pub->matched(), 0);
  EXPECT_EQ(rel_sub->matched(), 0);
}

// A consumer that does not keep up loses the oldest samples, never the newest, and the loss is
// counted; the DDS side never blocks.
TEST(PubSub, SlowConsumerDropsOldestAndCounts) {
  auto pub_p = MakeParticipant(Transport::kSharedMemory, "test_pub_slow");
  auto sub_p = MakeParticipant(Transport::kSharedMemory, "test_sub_slow");
  std::unique_ptr<Publisher<OdomType>> pub;
  std::unique_ptr<Subscriber<OdomType>> sub;
  SubscriberOptions so;
  so.ring_capacity = 2;
  ASSERT_TRUE(Publisher<OdomType>::Create(*pub_p, "/test/odom_slow", QosKind::kReliable, &pub).ok());
  ASSERT_TRUE(Subscriber<OdomType>::Create(*sub_p, "/test/odom_slow", QosKind::kReliable, so, {}, &sub).ok());
  ASSERT_TRUE(pub->WaitForMatched(1, 10s));
  const auto match_deadline = std::chrono::steady_clock::now() + 10s;
  while (sub->matched() < 1 && std::chrono::steady_clock::now() < match_deadline) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_GE(sub->matched(), 1);
  nav_msgs::msg::Odometry odom;
  constexpr int kCount = 10;
  // The take thread receives every sample (written in lock-step with it); the application thread
  // acquires nothing until the end, so the ring (capacity 2) must drop the 8 oldest.
  for (int i = 1; i <= kCount; ++i) {
    odom.pose().pose().position().x(i);
    ASSERT_TRUE(pub->Write(odom));
    const auto deadline = std::chrono::steady_clock::now() + 3s;
    while (sub->received() < static_cast<std::uint64_t>(i) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(1ms);
    }
    ASSERT_EQ(sub->received(), static_cast<std::uint64_t>(i));
  }
  EXPECT_EQ(sub->dropped(), static_cast<std::uint64_t>(kCount - 2));
  auto* a = sub->Acquire();
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->msg.pose().pose().position().x(), kCount - 1);
  auto* b = sub->Acquire();
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->msg.pose().pose().position().x(), kCount);
  EXPECT_EQ(sub->Acquire(), nullptr);
}

// The shipped profile's values: qos_test.cpp.
TEST(PubSub, ParticipantUsesShippedProfileByDefault) {
  auto p = MakeParticipant(Transport::kProfile, "test_profile");
  ASSERT_TRUE(p);
  EXPECT_NE(p->profile_source().find("dds_profile.xml"), std::string::npos) << p->profile_source();
}

TEST(PubSub, ExplicitMissingProfileIsAnError) {
  ParticipantOptions options;
  options.domain_id = TestDomain();
  options.profile_file = "/nonexistent/profile.xml";
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("/nonexistent/profile.xml"), std::string::npos);
}

// Subscriber slots' byte payloads are faulted in at set-up: the reservation is resident
// (capacity kept, size unchanged), so the first cloud into a slot takes no page faults.
TEST(CloudDecode, BytePayloadDetection) {
  static_assert(detail::HasBytePayload<sensor_msgs::msg::PointCloud2>::value);
  static_assert(!detail::HasBytePayload<nav_msgs::msg::Odometry>::value);
  std::vector<std::uint8_t> v;
  v.reserve(1u << 20);
  v.push_back(3);
  const auto* before = v.data();
  detail::FaultInCapacity(v);
  EXPECT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0], 3);
  EXPECT_GE(v.capacity(), 1u << 20);
  EXPECT_EQ(v.data(), before);
}

}  // namespace
}  // namespace voxtrav::dds

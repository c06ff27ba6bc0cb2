// The native risk map's reader (QosKind::kSharedLatest, what voxtrav-risk-listener, voxtrav-plan
// and client::RiskMapSubscriber use) with the daemon's writer (kSharedLatest: data sharing offered)
// and a second, non-data-sharing writer on its topic flooding it: once the second writer stops,
// the daemon's samples must still be delivered. In Fast DDS 2.9 a reader WITH data sharing stops
// delivering for good in that situation (its DataSharingListener spins at 100 % CPU, and the
// process then hangs on exit deleting the participant; found with garbage_e2e_test.sh, where the
// second writer is a garbage publisher): with the reader's data sharing on, this test failed in 4
// of 5 runs. kSharedLatest readers therefore have data sharing off (participant.hpp).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../ddsidl/msg_testing.hpp"
#include "raw_bytes_type.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::dds {
namespace {

using namespace std::chrono_literals;
using RiskMapType = voxtrav_msgs::msg::RiskMapPubSubType;
using Clock = std::chrono::steady_clock;

// Clear of the other DDS tests' domains (see undecodable_test.cpp); topics carry the pid.
int TestDomain() { return 73; }

std::unique_ptr<Participant> MakeParticipant(const char* name) {
  static const bool once = [] {
    Participant::SetIntraprocessDelivery(false);  // as between processes: data sharing or a transport
    return true;
  }();
  (void)once;
  ParticipantOptions options;
  options.domain_id = TestDomain();
  options.name = name;
  std::unique_ptr<Participant> p;
  const Status s = Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

voxtrav_msgs::msg::RiskMap Map(const char* frame) {
  voxtrav_msgs::msg::RiskMap m;
  m.frame_id(frame);
  m.channel_count(1);
  m.channel_names().emplace_back("risk");
  m.voxels().resize(4);
  m.risk() = {1, 2, 3, 4};
  return m;
}

TEST(SharedReader, ReaderHasNoDataSharing) {
  auto p = MakeParticipant("shared_qos");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->ReaderQos(QosKind::kSharedLatest).data_sharing().kind(),
            eprosima::fastdds::dds::OFF);
}

TEST(SharedReader, KeepsDeliveringAfterASecondWriterFloodedIt) {
  const std::string topic = "/test/shared_reader_" + std::to_string(getpid());
  auto pw = MakeParticipant("shared_writer");
  auto pr = MakeParticipant("shared_reader");
  ASSERT_TRUE(pw && pr);
  std::unique_ptr<Publisher<RiskMapType>> pub;
  ASSERT_TRUE(Publisher<RiskMapType>::Create(*pw, topic, QosKind::kSharedLatest, &pub).ok());
  using Sub = Subscriber<RiskMapType>;
  std::unique_ptr<Sub> sub;
  SubscriberOptions so;
  so.ring_capacity = 4;
  ASSERT_TRUE(Sub::Create(*pr, topic, QosKind::kSharedLatest, so,
                          [](voxtrav_msgs::msg::RiskMap& m) {
                            m.voxels().reserve(16);
                            m.risk().reserve(16);
                          },
                          &sub)
                  .ok());
  // The second writer: any participant, its samples valid RiskMaps (undecodable ones do the same).
  test::RawWriter flood(MakeParticipant("shared_flood"), topic, RiskMapType().getName(), 1);
  ASSERT_TRUE(pub->WaitForMatched(1, 10s));
  ASSERT_TRUE(flood.WaitForMatched(10s));
  std::this_thread::sleep_for(300ms);

  const voxtrav_msgs::msg::RiskMap real = Map("real");
  const std::vector<std::uint8_t> other = test::Serialize<RiskMapType>(Map("other"));
  int real_received = 0, other_received = 0;
  auto drain = [&] {
    while (auto* s = sub->Acquire()) {
      (s->msg.frame_id() == "real" ? real_received : other_received)++;
    }
  };
  // 4 s: the daemon's writer at 200 Hz, the second writer in bursts of 5 at 500 Hz.
  auto next_real = Clock::now();
  for (const auto end = Clock::now() + 4s; Clock::now() < end;) {
    if (Clock::now() >= next_real) {
      pub->Write(real);
      next_real += 5ms;
    }
    for (int k = 0; k < 5; ++k) EXPECT_TRUE(flood.Write(other));
    drain();
    std::this_thread::sleep_for(2ms);
  }
  EXPECT_GT(other_received, 0);
  // The second writer is silent now: the daemon's samples must keep arriving.
  const int before = real_received;
  for (int i = 0; i < 40; ++i) {  // 2 s at 20 Hz
    pub->Write(real);
    std::this_thread::sleep_for(50ms);
    drain();
  }
  EXPECT_GE(real_received - before, 30) << "the reader stopped delivering the first writer's samples "
                                           "after the second writer flooded it";
}

}  // namespace
}  // namespace voxtrav::dds

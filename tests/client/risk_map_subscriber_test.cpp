// client::RiskMapSubscriber in-process: a reliable writer publishes risk maps (native and
// PointCloud2), the subscriber hands the newest decoded map to this thread, counts malformed
// samples, and its reader matches the daemon's reliable keep-last-1 writers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "risk_test_util.hpp"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/client/risk_map_subscriber.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace voxtrav::client {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<dds::Participant> MakeParticipant() {
  dds::ParticipantOptions options;
  options.domain_id = 150 + static_cast<int>(getpid() % 80);
  options.name = "client_subscriber_test";
  std::unique_ptr<dds::Participant> p;
  const Status s = dds::Participant::Create(options, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// Publishes `msg` until the subscriber decodes a map (or fails), at most ~5 s.
template <typename Pub, typename Msg>
Status PublishUntilTaken(Pub& pub, Msg& msg, RiskMapSubscriber& sub, RiskMap* map, bool* got) {
  Status s;
  *got = false;
  for (int i = 0; i < 100 && !*got; ++i) {
    pub.Write(msg);
    sub.WaitForData(50ms);
    s = sub.TakeNewest(map, nullptr, got);
  }
  return s;
}

TEST(RiskMapSubscriber, DeliversTheNewestNativeMapDecoded) {
  auto participant = MakeParticipant();
  ASSERT_NE(participant, nullptr);
  const std::string topic = "/test/risk_map_" + std::to_string(getpid());
  std::unique_ptr<dds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>> pub;
  ASSERT_TRUE(dds::Publisher<voxtrav_msgs::msg::RiskMapPubSubType>::Create(
                  *participant, topic, dds::QosKind::kReliable, &pub)
                  .ok());
  RiskMapSubscriberOptions options;
  options.topic = topic;
  options.max_voxels = 1024;
  std::unique_ptr<RiskMapSubscriber> sub;
  ASSERT_TRUE(RiskMapSubscriber::Create(*participant, options, &sub).ok());
  ASSERT_TRUE(pub->WaitForMatched(1, 5000ms));
  EXPECT_EQ(sub->matched(), 1);
  EXPECT_EQ(sub->topic_name(), "rt" + topic);

  RiskMap map;
  ASSERT_TRUE(sub->PlanMap(&map).ok());
  EXPECT_EQ(map.max_voxels(), 1024u);
  voxtrav_msgs::msg::RiskMap msg = test::MakeNativeMap({{1, 2, 3, {51}}, {2, 2, 3, {204}}}, 1);
  bool got = false;
  Status s = PublishUntilTaken(*pub, msg, *sub, &map, &got);
  ASSERT_TRUE(got);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(map.size(), 2u);
  EXPECT_EQ(map.Find({-39, -38, -17}), 0);
  EXPECT_FLOAT_EQ(map.MinRisk(1), 0.8f);
  EXPECT_EQ(map.sequence(), 7u);

  // A malformed sample is counted and reported; the map is emptied.
  msg.risk().pop_back();
  s = PublishUntilTaken(*pub, msg, *sub, &map, &got);
  ASSERT_TRUE(got);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(map.size(), 0u);
  EXPECT_GE(sub->decode_errors(), 1u);
  EXPECT_GE(sub->decoded(), 1u);
}

TEST(RiskMapSubscriber, DecodesTheRiskPointCloud2) {
  auto participant = MakeParticipant();
  ASSERT_NE(participant, nullptr);
  const std::string topic = "/test/risk_cloud_" + std::to_string(getpid());
  std::unique_ptr<dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>> pub;
  ASSERT_TRUE(dds::Publisher<sensor_msgs::msg::PointCloud2PubSubType>::Create(
                  *participant, topic, dds::QosKind::kReliable, &pub)
                  .ok());
  RiskMapSubscriberOptions options;
  options.type = RiskTopicType::kCloud;
  options.topic = topic;
  options.max_voxels = 256;
  options.max_channels = 2;
  std::unique_ptr<RiskMapSubscriber> sub;
  ASSERT_TRUE(RiskMapSubscriber::Create(*participant, options, &sub).ok());
  ASSERT_TRUE(pub->WaitForMatched(1, 5000ms));
  RiskMap map;
  ASSERT_TRUE(sub->PlanMap(&map).ok());
  sensor_msgs::msg::PointCloud2 cloud =
      test::MakeRiskCloud({{4, 5, 6, {0.25f, 0.75f}}}, 2).Message();
  bool got = false;
  const Status s = PublishUntilTaken(*pub, cloud, *sub, &map, &got);
  ASSERT_TRUE(got);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(map.size(), 1u);
  EXPECT_EQ(map.source(), RiskSource::kPointCloud2);
  EXPECT_EQ(map.Find({4, 5, 6}), 0);
  EXPECT_EQ(map.risk(0, 1), 0.75f);
}

TEST(RiskMapSubscriber, RejectsBadBudgets) {
  auto participant = MakeParticipant();
  ASSERT_NE(participant, nullptr);
  RiskMapSubscriberOptions options;
  options.max_channels = kMaxChannels + 1;
  std::unique_ptr<RiskMapSubscriber> sub;
  EXPECT_EQ(RiskMapSubscriber::Create(*participant, options, &sub).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(sub, nullptr);
}

}  // namespace
}  // namespace voxtrav::client

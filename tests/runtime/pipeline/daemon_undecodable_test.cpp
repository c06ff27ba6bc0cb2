// The daemon (voxtrav::pipeline::Pipeline, every stage on its own thread) fed undecodable samples
// on the front LiDAR topic and the odometry topic by a raw-bytes writer: it survives, and its
// /diagnostics report `undecodable_<sensor>` / `undecodable_poses` with a WARN message naming
// the input. The malformed-encapsulation PointCloud2 is the sample that used to abort it.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "raw_bytes_type.hpp"
#include "temp_path.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace {

using voxtrav::Status;
namespace vd = voxtrav::dds;
namespace vp = voxtrav::pipeline;
using DiagSub = vd::Subscriber<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;
using namespace std::chrono_literals;

constexpr int kDomain = 92;  // unique among the tests (ctest runs them in parallel)

std::unique_ptr<vd::Participant> MakeParticipant(const char* name) {
  vd::ParticipantOptions po;
  po.domain_id = kDomain;
  po.name = name;
  std::unique_ptr<vd::Participant> p;
  const Status s = vd::Participant::Create(po, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

TEST(DaemonUndecodable, SurvivesAndReportsPerInput) {
  const std::string model_path = voxtrav::test::TempPath("voxtrav_undecodable_model.vxw");
  voxtrav::weights::ModelWriter writer;
  ASSERT_TRUE(voxtrav::weights::GenerateRandomModel(voxtrav::weights::Architecture{}, 5, &writer).ok());
  ASSERT_TRUE(writer.WriteFile(model_path).ok());
  vp::PipelineConfig cfg = vp::PipelineConfig::Defaults();
  cfg.model_path = model_path;
  cfg.keep_encoder_sets = true;
  cfg.dds_domain = kDomain;
  cfg.diagnostics_period_s = 0.25;
  std::unique_ptr<vp::Pipeline> pipeline;
  Status s = vp::Pipeline::Create(cfg, &pipeline);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE((s = pipeline->Start()).ok()) << s.message();

  auto io = MakeParticipant("undecodable-io");
  std::unique_ptr<DiagSub> diag;
  vd::SubscriberOptions so;
  so.ring_capacity = 16;
  ASSERT_TRUE(DiagSub::Create(*io, cfg.diagnostics_topic, vd::QosKind::kReliable, so,
                              [](diagnostic_msgs::msg::DiagnosticArray&) {}, &diag)
                  .ok());
  voxtrav::test::RawWriter cloud(MakeParticipant("raw-cloud"), cfg.sensors[0].topic,
                                 "sensor_msgs::msg::dds_::PointCloud2_", 8);
  voxtrav::test::RawWriter odom(MakeParticipant("raw-odom"), cfg.pose_topic,
                                "nav_msgs::msg::dds_::Odometry_", 8);
  ASSERT_TRUE(cloud.WaitForMatched(10s));
  ASSERT_TRUE(odom.WaitForMatched(10s));
  std::this_thread::sleep_for(300ms);  // discovery is asymmetric: let the readers match too

  // Clouds: the user's sample (a non-zero first encapsulation byte), a truncated header, an
  // unknown CDR kind; odometry: a non-zero first byte, a body cut after one byte.
  const std::vector<std::vector<std::uint8_t>> bad_clouds = {
      {0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}, {0x00, 0x01}, {0x00, 0x09, 0x00, 0x00}};
  const std::vector<std::vector<std::uint8_t>> bad_odoms = {{0x07, 0x01, 0x00, 0x00},
                                                            {0x00, 0x01, 0x00, 0x00, 0x01}};
  for (const auto& b : bad_clouds) {
    ASSERT_TRUE(cloud.Write(b));
    std::this_thread::sleep_for(30ms);
  }
  for (const auto& b : bad_odoms) {
    ASSERT_TRUE(odom.Write(b));
    std::this_thread::sleep_for(30ms);
  }

  std::map<std::string, std::string> last;
  std::vector<std::string> warnings;
  auto value = [&last](const std::string& key) -> long long {
    const auto it = last.find(key);
    return it == last.end() ? -1 : std::stoll(it->second);
  };
  const auto deadline = std::chrono::steady_clock::now() + 15s;
  while (std::chrono::steady_clock::now() < deadline &&
         !(value("undecodable_front") == 3 && value("undecodable_poses") == 2)) {
    diag->WaitForData(100ms);
    while (auto* d = diag->Acquire()) {
      if (d->msg.status().empty()) continue;
      const auto& st = d->msg.status()[0];
      if (st.level() != 0) warnings.push_back(st.message());
      last.clear();
      for (const auto& kv : st.values()) last[kv.key()] = kv.value();
    }
    diag->Release();
  }
  EXPECT_EQ(value("undecodable_front"), 3);
  EXPECT_EQ(value("undecodable_back"), 0);
  EXPECT_EQ(value("undecodable_poses"), 2);
  auto warned = [&warnings](const std::string& part) {
    for (const auto& w : warnings) {
      if (w.find(part) != std::string::npos) return true;
    }
    return false;
  };
  EXPECT_TRUE(warned("undecodable samples from sensor 'front'")) << "no WARN naming the sensor";
  EXPECT_TRUE(warned("undecodable pose samples on " + cfg.pose_topic)) << "no WARN naming the pose topic";
  EXPECT_EQ(pipeline->counters().pose_received.load(), 0u);  // nothing bad got through as a pose
  pipeline->Stop();
  std::remove(model_path.c_str());
}

}  // namespace

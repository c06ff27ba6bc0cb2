// The golden comparison from a recorded bag: golden_scene.hpp's input (the bytes
// tests/runtime/pipeline/golden_test.cpp feeds the stages in process) written as a ROS 2 bag
// (MCAP, zstd, rosbag2's layout: both clouds on the daemon's default sensor topics, logged at the
// end of their sweep, nav_msgs/Odometry every 10 ms), replayed by BagReplay, the code behind
// voxtrav-replay, with the default configuration and the shipped model into an output MCAP, read
// back by the bag reader. Checks:
//   - the native risk maps the replay wrote, folded like golden_test's "published" digest, equal
//     that digest: the bag path (CDR decoding, message-time sweep timing, the driver) gives the
//     in-process pipeline's risk, bit for bit;
//   - the CDR bytes of every risk message (both topics) equal a recorded digest, per kernel
//     variant (one ctest registration each, VOXTRAV_KERNELS) and under qemu on aarch64.
// When a change is meant to alter results, record the digests the test prints (and golden_test's).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "golden_scene.hpp"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "odometry_msg.hpp"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "synthetic_sweep.hpp"
#include "temp_path.hpp"
#include "voxtrav/bag/bag_reader.hpp"
#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/bag/mcap_writer.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/replay/bag_replay.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;
using voxtrav::test::kMs;
using voxtrav::test::kT0;
namespace golden = voxtrav::test::golden;

// The CDR bytes of the replay's risk messages (PointCloud2 and RiskMap, in file order).
constexpr std::uint64_t kRecordedRiskCdr = 0x63cc7162d56cb158ULL;

// The golden input as a bag at `path`: in log-time order, odometry at its stamp, each sweep's two
// clouds at the end of the sweep (after the odometry of that instant), as a driver publishes them.
Status WriteGoldenBag(const voxtrav::pipeline::PipelineConfig& cfg, const std::string& path) {
  std::unique_ptr<voxtrav::bag::McapWriter> writer;
  VOXTRAV_RETURN_IF_ERROR(voxtrav::bag::McapWriter::Create(path, {}, &writer));
  voxtrav::bag::Ros2Channel<nav_msgs::msg::OdometryPubSubType> odom;
  VOXTRAV_RETURN_IF_ERROR(odom.Create(*writer, cfg.pose_topic, ""));
  std::vector<std::unique_ptr<voxtrav::bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType>>>
      clouds;
  for (const auto& s : cfg.sensors) {
    clouds.push_back(
        std::make_unique<voxtrav::bag::Ros2Channel<sensor_msgs::msg::PointCloud2PubSubType>>());
    VOXTRAV_RETURN_IF_ERROR(clouds.back()->Create(*writer, s.topic, ""));
  }
  for (const std::int64_t t : golden::PoseTimes()) {
    VOXTRAV_RETURN_IF_ERROR(odom.Write(*writer, voxtrav::test::MakeOdometry(t, golden::OdomBase), t));
    const std::int64_t k = (t - kT0) / golden::kPeriod - 1;  // the sweep that ends at t
    if (t <= kT0 || (t - kT0) % golden::kPeriod != 0 || k >= golden::kSweeps) continue;
    const std::int64_t stamp = kT0 + k * golden::kPeriod;
    for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
      const auto msg = voxtrav::test::MakeCloud(
          cfg.sensors[i].frame_id, stamp, cfg.sensors[i].T_base_sensor(),
          golden::ScenePoints(stamp, static_cast<std::uint32_t>(2 * k + static_cast<int>(i))),
          golden::OdomBase);
      VOXTRAV_RETURN_IF_ERROR(clouds[i]->Write(*writer, msg, t));
    }
  }
  return writer->Close();
}

TEST(ReplayGolden, RecordedBagGivesTheInProcessRiskOnEveryVariant) {
  const char* forced = std::getenv("VOXTRAV_KERNELS");
  const voxtrav::kernels::DispatchChoice& choice = voxtrav::kernels::ActiveDispatch();
  if (forced != nullptr && forced[0] != '\0') {
    if (choice.forced_ignored) GTEST_SKIP() << "variant '" << forced << "' cannot run here";
    ASSERT_STREQ(voxtrav::kernels::VariantName(choice.variant), forced);
  }
  voxtrav::pipeline::PipelineConfig cfg = voxtrav::pipeline::PipelineConfig::Defaults();
  cfg.model_path = VOXTRAV_SHIPPED_MODEL;
  for (auto& s : cfg.sensors) s.max_points = golden::kPointsPerCloud;
  const std::string bag = voxtrav::test::TempPath("golden.mcap");
  const std::string out = voxtrav::test::TempPath("risk.mcap");
  Status s = WriteGoldenBag(cfg, bag);
  ASSERT_TRUE(s.ok()) << s.message();

  std::unique_ptr<voxtrav::pipeline::ReplayDriver> driver;
  s = voxtrav::pipeline::ReplayDriver::Create(cfg, 0, &driver);
  ASSERT_TRUE(s.ok()) << s.message();
  voxtrav::replay::ReplayOptions options;
  options.bag_path = bag;
  options.out_path = out;
  std::unique_ptr<voxtrav::replay::BagReplay> replay;
  s = voxtrav::replay::BagReplay::Open(options, std::move(driver), &replay);
  ASSERT_TRUE(s.ok()) << s.message();
  for (const std::string& missing : replay->missing_inputs()) {  // /tf_static: not needed here
    EXPECT_NE(missing, cfg.pose_topic);
    for (const auto& sensor : cfg.sensors) EXPECT_NE(missing, sensor.topic);
  }
  voxtrav::replay::ReplayResult result;
  s = replay->Run(nullptr, &result);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(result.sweeps, static_cast<std::uint64_t>(golden::kSweeps));
  ASSERT_EQ(result.risk_maps, static_cast<std::uint64_t>(golden::kSweeps));

  std::unique_ptr<voxtrav::bag::BagReader> reader;
  s = voxtrav::bag::BagReader::Open(out, {}, &reader);
  ASSERT_TRUE(s.ok()) << s.message();
  golden::Digest published, cdr;
  int maps = 0;
  voxtrav_msgs::msg::RiskMapPubSubType type;
  voxtrav::bag::MessageView m;
  for (bool more = true;;) {
    s = reader->Next(&m, &more);
    ASSERT_TRUE(s.ok()) << s.message();
    if (!more) break;
    const std::string& topic = reader->topics()[m.topic].name;
    if (topic != cfg.risk_topic && topic != cfg.native_risk_topic) continue;
    cdr.Bytes(m.data, m.size);
    if (topic != cfg.native_risk_topic) continue;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.size));
    std::copy(m.data, m.data + m.size, payload.data);
    payload.length = static_cast<std::uint32_t>(m.size);
    voxtrav_msgs::msg::RiskMap map;
    ASSERT_TRUE(type.deserialize(&payload, &map));
    ++maps;
    golden::FoldRiskMap(map, &published);
  }
  EXPECT_EQ(maps, golden::kSweeps);
  std::printf("variant %s: risk maps digest %s, risk CDR digest %s\n",
              voxtrav::kernels::VariantName(choice.variant), golden::Hex(published.value()).c_str(),
              golden::Hex(cdr.value()).c_str());
  EXPECT_EQ(golden::Hex(published.value()), golden::Hex(golden::kPublishedDigest))
      << "the replayed bag's risk maps differ from the in-process pipeline's";
  EXPECT_EQ(golden::Hex(cdr.value()), golden::Hex(kRecordedRiskCdr))
      << "the risk messages' bytes differ from the recorded ones";
}

}  // namespace

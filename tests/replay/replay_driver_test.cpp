// ReplayDriver (runtime/include/voxtrav/runtime/pipeline/replay_driver.hpp) on synthetic inputs:
// the robot of tests/runtime/pipeline/synthetic_sweep.hpp driving over a flat floor with a box,
// seen by the daemon's two default sensors, odometry at the end of each 100 ms sweep (as
// voxtrav-lidar-sim publishes it), every message serialized to CDR as a bag holds it, and the
// shipped model. Checks that timeouts run on message time (not on the wall clock), that nothing
// is dropped when a queue is full, that undecodable bytes are counted, that the steady state does
// not allocate, and that the output does not depend on the map's thread count.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "diagnostic_msgs/msg/DiagnosticArray.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "odometry_msg.hpp"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "synthetic_sweep.hpp"
#include "tf2_msgs/msg/TFMessagePubSubTypes.h"
#include "voxtrav/bag/dds_record.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/replay_driver.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"

namespace {

using voxtrav::Status;
using voxtrav::pipeline::InputKind;
using voxtrav::pipeline::InputRoute;
using voxtrav::pipeline::ReplayDriver;
using voxtrav::test::kMs;
using voxtrav::test::kT0;

constexpr std::int64_t kSweep = 100 * kMs;

template <typename PubSubType>
std::vector<std::uint8_t> Cdr(const typename PubSubType::type& msg) {
  PubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  EXPECT_TRUE(voxtrav::bag::SerializeCdr(type, msg, &payload).ok());
  return std::vector<std::uint8_t>(payload.data, payload.data + payload.length);
}

std::vector<std::uint8_t> OdomCdr(std::int64_t t_ns) {
  return Cdr<nav_msgs::msg::OdometryPubSubType>(
      voxtrav::test::MakeOdometry(t_ns, voxtrav::test::TrueOdomBase));
}

// Sweep k of sensor s: a floor (z = 0) and a box's top (z = 0.4) around the robot, points timed
// over [stamp, stamp + 100 ms), stamp = kT0 + k * 100 ms.
std::vector<std::uint8_t> CloudCdr(const voxtrav::pipeline::SensorConfig& sensor, int k) {
  const std::int64_t stamp = kT0 + k * kSweep;
  const Eigen::Vector3d c = voxtrav::test::TrueOdomBase(stamp).translation();
  std::vector<voxtrav::test::WorldPoint> pts;
  int i = 0;
  for (double x = -3.0; x <= 3.0; x += 0.1) {
    for (double y = -3.0; y <= 3.0; y += 0.1, ++i) {
      const bool box = x > 1.0 && x < 1.6 && y > -0.3 && y < 0.3;
      voxtrav::test::WorldPoint p;
      p.p_odom = Eigen::Vector3d(c.x() + x, c.y() + y, box ? 0.4 : 0.0);
      p.t_ns = stamp + (i % 97) * kMs;
      pts.push_back(p);
    }
  }
  return Cdr<sensor_msgs::msg::PointCloud2PubSubType>(
      voxtrav::test::MakeCloud(sensor.frame_id, stamp, sensor.T_base_sensor(), pts));
}

// Records every output, serialized, in order (test code: allocates unless `quiet`).
class RecordingSink final : public voxtrav::pipeline::ReplaySink {
 public:
  Status OnRisk(std::int64_t time_ns, const sensor_msgs::msg::PointCloud2& cloud,
                const voxtrav_msgs::msg::RiskMap* native) override {
    ++risk;
    EXPECT_NE(native, nullptr);
    if (quiet) return Status::Ok();
    log.push_back({time_ns, Cdr<sensor_msgs::msg::PointCloud2PubSubType>(cloud)});
    log.push_back({time_ns, Cdr<voxtrav_msgs::msg::RiskMapPubSubType>(*native)});
    return Status::Ok();
  }
  Status OnDiagnostics(std::int64_t time_ns,
                       const diagnostic_msgs::msg::DiagnosticArray& d) override {
    ++diagnostics;
    if (!quiet) {
      last_diag.clear();
      for (const auto& kv : d.status()[0].values()) last_diag += kv.key() + "=" + kv.value() + "\n";
      log.push_back({time_ns, std::vector<std::uint8_t>(last_diag.begin(), last_diag.end())});
      level = d.status()[0].level();
      message = d.status()[0].message();
    }
    return Status::Ok();
  }
  bool quiet = false;
  std::uint64_t risk = 0, diagnostics = 0;
  std::vector<std::pair<std::int64_t, std::vector<std::uint8_t>>> log;
  std::string last_diag, message;
  std::uint8_t level = 0;
};

class ReplayDriverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = voxtrav::pipeline::PipelineConfig::Defaults();
    config_.model_path = VOXTRAV_SHIPPED_MODEL;
  }
  std::unique_ptr<ReplayDriver> Make(int threads = 0) {
    std::unique_ptr<ReplayDriver> d;
    const Status s = ReplayDriver::Create(config_, threads, &d);
    EXPECT_TRUE(s.ok()) << s.message();
    return d;
  }
  static InputRoute Cloud(std::size_t s) {
    InputRoute r;
    r.kind = InputKind::kCloud;
    r.sensor = s;
    return r;
  }
  static InputRoute Odom() {
    InputRoute r;
    r.kind = InputKind::kOdometry;
    return r;
  }
  // Sweep k as voxtrav-lidar-sim records it: both clouds logged at their stamp, the odometry at
  // the sweep's end.
  void OfferSweep(ReplayDriver* d, RecordingSink* sink, int k) {
    for (std::size_t s = 0; s < 2; ++s) {
      const auto b = CloudCdr(config_.sensors[s], k);
      ASSERT_TRUE(d->Offer(Cloud(s), kT0 + k * kSweep, b.data(), b.size(), sink).ok());
    }
    const auto o = OdomCdr(kT0 + (k + 1) * kSweep);
    ASSERT_TRUE(d->Offer(Odom(), kT0 + (k + 1) * kSweep, o.data(), o.size(), sink).ok());
  }
  voxtrav::pipeline::PipelineConfig config_;
};

TEST_F(ReplayDriverTest, RoutesTopicsByTheDaemonsConfiguration) {
  auto d = Make();
  bool in = false;
  InputRoute r;
  ASSERT_TRUE(d->Route("/lidar/back/points", "sensor_msgs/msg/PointCloud2", &in, &r).ok());
  EXPECT_TRUE(in);
  EXPECT_EQ(r.kind, InputKind::kCloud);
  EXPECT_EQ(r.sensor, 1u);
  ASSERT_TRUE(d->Route("/odom", "nav_msgs/msg/Odometry", &in, &r).ok());
  EXPECT_TRUE(in);
  EXPECT_EQ(r.kind, InputKind::kOdometry);
  ASSERT_TRUE(d->Route("/tf_static", "tf2_msgs/msg/TFMessage", &in, &r).ok());
  EXPECT_EQ(r.kind, InputKind::kTfStatic);
  ASSERT_TRUE(d->Route("/camera/image", "sensor_msgs/msg/Image", &in, &r).ok());
  EXPECT_FALSE(in);
  const Status s = d->Route("/odom", "geometry_msgs/msg/PoseStamped", &in, &r);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("pose.topic"), std::string::npos) << s.message();
  EXPECT_NE(std::string(s.message()).find("geometry_msgs/msg/PoseStamped"), std::string::npos);
}

// The back sensor is silent: the front-only sweep waits sensor_timeout_ms (150 ms) of message
// time after its cloud, however much wall time passes, and is emitted at the first message past
// that.
TEST_F(ReplayDriverTest, SensorTimeoutRunsOnMessageTimeNotTheWallClock) {
  auto d = Make();
  RecordingSink sink;
  std::vector<std::uint8_t> o = OdomCdr(kT0);
  ASSERT_TRUE(d->Offer(Odom(), kT0, o.data(), o.size(), &sink).ok());
  const auto front = CloudCdr(config_.sensors[0], 0);
  ASSERT_TRUE(d->Offer(Cloud(0), kT0 + 100 * kMs, front.data(), front.size(), &sink).ok());
  o = OdomCdr(kT0 + 100 * kMs);
  ASSERT_TRUE(d->Offer(Odom(), kT0 + 100 * kMs, o.data(), o.size(), &sink).ok());
  o = OdomCdr(kT0 + 200 * kMs);
  ASSERT_TRUE(d->Offer(Odom(), kT0 + 200 * kMs, o.data(), o.size(), &sink).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // wall time: no effect
  EXPECT_EQ(sink.risk, 0u);
  EXPECT_EQ(d->assembler().counters().incomplete_sweeps.load(), 0u);
  o = OdomCdr(kT0 + 249 * kMs);  // 149 ms after the cloud
  ASSERT_TRUE(d->Offer(Odom(), kT0 + 249 * kMs, o.data(), o.size(), &sink).ok());
  EXPECT_EQ(sink.risk, 0u);
  o = OdomCdr(kT0 + 251 * kMs);
  ASSERT_TRUE(d->Offer(Odom(), kT0 + 251 * kMs, o.data(), o.size(), &sink).ok());
  EXPECT_EQ(d->assembler().counters().incomplete_sweeps.load(), 1u);
  EXPECT_EQ(sink.risk, 1u);
  // Emitted before the message at 251 ms was taken: its window is at the newest pose then.
  ASSERT_TRUE(d->Finish(&sink).ok());
  EXPECT_NE(sink.last_diag.find("incomplete_sweeps=1\n"), std::string::npos) << sink.last_diag;
  EXPECT_NE(sink.last_diag.find("clouds_back=0\n"), std::string::npos);
}

// rings.cloud = 2 and a burst of 6 front clouds in one instant (the back sensor silent): the
// daemon would drop the oldest; the replay assembles early instead and keeps all of them.
TEST_F(ReplayDriverTest, AFullQueueAssemblesEarlyInsteadOfDropping) {
  config_.cloud_ring = 2;
  auto d = Make();
  RecordingSink sink;
  for (int k = 0; k <= 7; ++k) {
    const auto o = OdomCdr(kT0 + k * kSweep);
    ASSERT_TRUE(d->Offer(Odom(), kT0 + k * kSweep, o.data(), o.size(), &sink).ok());
  }
  const std::int64_t t = kT0 + 700 * kMs;
  for (int k = 0; k < 6; ++k) {
    const auto b = CloudCdr(config_.sensors[0], k);
    ASSERT_TRUE(d->Offer(Cloud(0), t, b.data(), b.size(), &sink).ok());
  }
  ASSERT_TRUE(d->Finish(&sink).ok());
  EXPECT_EQ(d->assembler().counters().clouds[0].load(), 6u);
  EXPECT_EQ(d->assembler().counters().sweeps.load(), 6u);
  EXPECT_EQ(sink.risk, 6u);
  EXPECT_EQ(d->counters().forced_sweeps, 3u);  // clouds 4, 5, 6 each found the queue full
  EXPECT_NE(sink.message.find("forced_sweeps"), std::string::npos) << sink.message;
  EXPECT_EQ(sink.level, 1);  // WARN
}

TEST_F(ReplayDriverTest, UndecodableBytesAreCountedAndTheReplayGoesOn) {
  auto d = Make();
  RecordingSink sink;
  const std::vector<std::uint8_t> garbage = {0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f, 1, 2, 3};
  ASSERT_TRUE(d->Offer(Cloud(1), kT0, garbage.data(), garbage.size(), &sink).ok());
  ASSERT_TRUE(d->Offer(Odom(), kT0, garbage.data(), 3, &sink).ok());
  InputRoute tf;
  tf.kind = InputKind::kTf;
  ASSERT_TRUE(d->Offer(tf, kT0, garbage.data(), garbage.size(), &sink).ok());
  const auto o = OdomCdr(kT0);
  ASSERT_TRUE(d->Offer(Odom(), kT0, o.data(), o.size(), &sink).ok());
  for (int k = 0; k < 3; ++k) OfferSweep(d.get(), &sink, k);
  ASSERT_TRUE(d->Finish(&sink).ok());
  EXPECT_EQ(d->counters().undecodable_clouds[1], 1u);
  EXPECT_EQ(d->counters().undecodable_poses, 1u);
  EXPECT_EQ(d->counters().undecodable_tf, 1u);
  EXPECT_EQ(sink.risk, 3u);
  EXPECT_NE(sink.last_diag.find("undecodable_back=1\n"), std::string::npos) << sink.last_diag;
}

TEST_F(ReplayDriverTest, SteadyStateDoesNotAllocate) {
  auto d = Make();
  RecordingSink sink;
  sink.quiet = true;
  const auto o = OdomCdr(kT0);
  ASSERT_TRUE(d->Offer(Odom(), kT0, o.data(), o.size(), &sink).ok());
  for (int k = 0; k < 12; ++k) OfferSweep(d.get(), &sink, k);  // warm-up: 1.2 s (diagnostics too)
  struct Input {
    InputRoute route;
    std::int64_t t;
    std::vector<std::uint8_t> bytes;
  };
  std::vector<Input> inputs;
  for (int k = 12; k < 36; ++k) {
    for (std::size_t s = 0; s < 2; ++s)
      inputs.push_back({Cloud(s), kT0 + k * kSweep, CloudCdr(config_.sensors[s], k)});
    inputs.push_back({Odom(), kT0 + (k + 1) * kSweep, OdomCdr(kT0 + (k + 1) * kSweep)});
  }
  const std::uint64_t before = sink.risk, diags = sink.diagnostics;
  {
    voxtrav::test::AllocScope scope;
    for (const Input& in : inputs) {
      ASSERT_TRUE(d->Offer(in.route, in.t, in.bytes.data(), in.bytes.size(), &sink).ok());
    }
    ASSERT_TRUE(d->Finish(&sink).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(sink.risk - before, 24u);
  EXPECT_GE(sink.diagnostics - diags, 2u);
}

// The same messages give the same outputs (risk clouds, risk maps, diagnostics, their times)
// with 1 and 2 map threads, and again in a second run.
TEST_F(ReplayDriverTest, OutputIsTheSameForAnyThreadCountAndRun) {
  std::vector<std::vector<std::pair<std::int64_t, std::vector<std::uint8_t>>>> logs;
  for (int threads : {1, 2, 1}) {
    auto d = Make(threads);
    RecordingSink sink;
    const auto o = OdomCdr(kT0);
    ASSERT_TRUE(d->Offer(Odom(), kT0, o.data(), o.size(), &sink).ok());
    for (int k = 0; k < 15; ++k) OfferSweep(d.get(), &sink, k);
    ASSERT_TRUE(d->Finish(&sink).ok());
    EXPECT_EQ(sink.risk, 15u);
    logs.push_back(sink.log);
  }
  ASSERT_EQ(logs[0].size(), logs[1].size());
  for (std::size_t i = 0; i < logs[0].size(); ++i) {
    EXPECT_EQ(logs[0][i].first, logs[1][i].first) << "output " << i;
    EXPECT_TRUE(logs[0][i].second == logs[1][i].second)
        << "output " << i << " differs (1 vs 2 threads)";
  }
  EXPECT_TRUE(logs[0] == logs[2]) << "two runs with 1 thread differ";
}

}  // namespace

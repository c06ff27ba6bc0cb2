// The voxtrav Pipeline (every stage on its own thread) over DDS in one process, fed by a scripted
// publisher that breaks its inputs the way robots do, phase by phase:
//   normal      two sensors at 10 Hz over a flat floor, odometry at 50 Hz
//   silent      the back sensor stops for 2 s
//   pose gap    odometry stops for 0.6 s while the clouds go on
//   clock jump  every stamp jumps 100 s back (a restarted simulator, a looped log)
//   malformed   the front sensor sends clouds whose row_step contradicts their size
// and, in a second test, the daemon's own wall clock steps 10 s forward and back (through the
// voxtrav::SetWallClockOffsetNs seam) while the sensors' stamps go on undisturbed.
// After each phase the daemon must still publish risk maps (PointCloud2 and the native RiskMap),
// and /diagnostics must name what happened: a WARN status whose message names the silent sensor,
// the clock jump or the rejected clouds, and the counters for each.
// Random model (the decoder keeps the encoder's sets), so the run is about the plumbing.
// Under ThreadSanitizer (scripts/test-tsan) the stages run ~10x slower: the rate bounds become
// "at least one map per phase", every functional check stays.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs/msg/DiagnosticArrayPubSubTypes.h"
#include "nav_msgs/msg/OdometryPubSubTypes.h"
#include "sensor_msgs/msg/PointCloud2PubSubTypes.h"
#include "voxtrav/common/clock.hpp"
#include "voxtrav/dds/participant.hpp"
#include "voxtrav/dds/publisher.hpp"
#include "voxtrav/dds/subscriber.hpp"
#include "voxtrav/runtime/pipeline/pipeline.hpp"
#include "voxtrav/weights_format/model_file.hpp"
#include "voxtrav_msgs/msg/RiskMapPubSubTypes.h"
#include "temp_path.hpp"

namespace {

using voxtrav::Status;
namespace vd = voxtrav::dds;
namespace vp = voxtrav::pipeline;
using CloudPub = vd::Publisher<sensor_msgs::msg::PointCloud2PubSubType>;
using OdomPub = vd::Publisher<nav_msgs::msg::OdometryPubSubType>;
using CloudSub = vd::Subscriber<sensor_msgs::msg::PointCloud2PubSubType>;
using RiskMapSub = vd::Subscriber<voxtrav_msgs::msg::RiskMapPubSubType>;
using DiagSub = vd::Subscriber<diagnostic_msgs::msg::DiagnosticArrayPubSubType>;

constexpr std::int64_t kMs = 1000000;

#if defined(__SANITIZE_THREAD__)
constexpr bool kSlow = true;
#else
constexpr bool kSlow = false;
#endif

// `n` maps per phase at full speed, one under a sanitizer.
std::uint64_t AtLeast(std::uint64_t n) { return kSlow ? 1 : n; }

void SetStamp(std::int64_t ns, builtin_interfaces::msg::Time* t) {
  t->sec(static_cast<std::int32_t>(ns / 1000000000));
  t->nanosec(static_cast<std::uint32_t>(ns % 1000000000));
}

// A cloud of the floor (z = 0 in odom; the base stands still at (0, 0, 0.5)) seen from `sensor`:
// a 6 x 6 m grid every 5 cm, as x, y, z float32 in the sensor frame, no per-point time.
sensor_msgs::msg::PointCloud2 FloorCloud(const vp::SensorConfig& sensor) {
  const Eigen::Isometry3d T_sensor_odom =
      (Eigen::Translation3d(0.0, 0.0, 0.5) * sensor.T_base_sensor()).inverse();
  std::vector<float> xyz;
  for (int i = -60; i < 60; ++i) {
    for (int j = -60; j < 60; ++j) {
      const Eigen::Vector3d p = T_sensor_odom * Eigen::Vector3d(0.05 * i + 0.01, 0.05 * j + 0.01, 0.0);
      xyz.insert(xyz.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                             static_cast<float>(p.z())});
    }
  }
  sensor_msgs::msg::PointCloud2 msg;
  msg.header().frame_id(sensor.frame_id);
  std::vector<sensor_msgs::msg::PointField> fields;
  for (std::uint32_t k = 0; k < 3; ++k) {
    sensor_msgs::msg::PointField f;
    f.name(std::string(1, static_cast<char>('x' + k)));
    f.offset(4 * k);
    f.datatype(sensor_msgs::msg::PointField_Constants::FLOAT32);
    f.count(1);
    fields.push_back(f);
  }
  msg.fields(fields);
  msg.height(1);
  msg.width(static_cast<std::uint32_t>(xyz.size() / 3));
  msg.point_step(12);
  msg.row_step(12 * msg.width());
  msg.is_bigendian(false);
  msg.is_dense(true);
  msg.data().resize(xyz.size() * 4);
  std::memcpy(msg.data().data(), xyz.data(), msg.data().size());
  return msg;
}

// What the test's subscriber participant saw.
struct Observer {
  std::atomic<std::uint64_t> clouds{0}, native{0}, native_mismatch{0}, diagnostics{0};
  std::map<std::string, std::string> last_diag;  // key -> value of the newest /diagnostics
  std::vector<std::string> warn_messages;        // every WARN message seen
  int last_level = 0;
};

class PipelineRobustness : public ::testing::Test {
 protected:
  void SetUp() override {
    domain_ = Domain();  // unique among the tests (ctest runs them in parallel)
    model_path_ = voxtrav::test::TempPath("voxtrav_robustness_model.vxw");
    voxtrav::weights::ModelWriter writer;
    ASSERT_TRUE(voxtrav::weights::GenerateRandomModel(voxtrav::weights::Architecture{}, 5, &writer).ok());
    ASSERT_TRUE(writer.WriteFile(model_path_).ok());
    cfg_ = vp::PipelineConfig::Defaults();
    cfg_.model_path = model_path_;
    cfg_.keep_encoder_sets = true;
    cfg_.dds_domain = domain_;
    cfg_.diagnostics_period_s = 0.25;
    Status s = vp::Pipeline::Create(cfg_, &pipeline_);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE((s = pipeline_->Start()).ok()) << s.message();

    vd::ParticipantOptions po;
    po.domain_id = domain_;
    po.name = "robustness-io";
    ASSERT_TRUE(vd::Participant::Create(po, &io_).ok());
    for (std::size_t i = 0; i < 2; ++i) {
      ASSERT_TRUE(CloudPub::Create(*io_, cfg_.sensors[i].topic, vd::QosKind::kSensorData, &cloud_pub_[i]).ok());
      clouds_[i] = FloorCloud(cfg_.sensors[i]);
    }
    ASSERT_TRUE(OdomPub::Create(*io_, cfg_.pose_topic, vd::QosKind::kSensorData, &odom_pub_).ok());
    vd::SubscriberOptions so;
    so.ring_capacity = 4;
    ASSERT_TRUE(CloudSub::Create(*io_, cfg_.risk_topic, vd::QosKind::kReliable, so,
                                 [](sensor_msgs::msg::PointCloud2&) {}, &risk_sub_).ok());
    ASSERT_TRUE(RiskMapSub::Create(*io_, cfg_.native_risk_topic, vd::QosKind::kSharedLatest, so,
                                   [](voxtrav_msgs::msg::RiskMap&) {}, &native_sub_).ok());
    so.ring_capacity = 16;
    ASSERT_TRUE(DiagSub::Create(*io_, cfg_.diagnostics_topic, vd::QosKind::kReliable, so,
                                [](diagnostic_msgs::msg::DiagnosticArray&) {}, &diag_sub_).ok());
    ASSERT_TRUE(cloud_pub_[0]->WaitForMatched(1, std::chrono::seconds(5)));
    ASSERT_TRUE(cloud_pub_[1]->WaitForMatched(1, std::chrono::seconds(5)));
    ASSERT_TRUE(odom_pub_->WaitForMatched(1, std::chrono::seconds(5)));
    odom_.header().frame_id(cfg_.odom_frame);
    odom_.child_frame_id(cfg_.base_frame);
    odom_.pose().pose().position().z(0.5);
    odom_.pose().pose().orientation().w(1.0);
  }

  // Each fixture has its own DDS domain: ctest runs this binary's tests side by side.
  virtual int Domain() const { return 93; }

  void TearDown() override {
    if (pipeline_) pipeline_->Stop();
    voxtrav::SetWallClockOffsetNs(0);
    std::remove(model_path_.c_str());
  }

  // Publishes for `seconds` at 50 Hz odometry / 10 Hz clouds with the phase's faults; stamps are
  // wall clock + offset_ns_. Drains the subscribers as it goes.
  void Run(double seconds, bool back_on, bool odom_on, bool front_malformed) {
    const auto start = std::chrono::steady_clock::now();
    const int ticks = static_cast<int>(seconds * 50.0);
    for (int k = 0; k < ticks; ++k) {
      std::this_thread::sleep_until(start + std::chrono::milliseconds(20 * (k + 1)));
      const std::int64_t now = voxtrav::WallClockNs() + offset_ns_;
      if (odom_on) {
        SetStamp(now, &odom_.header().stamp());
        odom_pub_->Write(odom_);
      }
      if (++tick_ % 5 == 0) {
        for (std::size_t i = 0; i < 2; ++i) {
          if ((i == 1 && !back_on) || (i == 0 && !front_on_)) continue;
          sensor_msgs::msg::PointCloud2& msg = clouds_[i];
          SetStamp(now - 40 * kMs, &msg.header().stamp());
          const std::uint32_t row_step = msg.row_step();
          if (i == 0 && front_malformed) msg.row_step(row_step + 12);
          cloud_pub_[i]->Write(msg);
          msg.row_step(row_step);
        }
      }
      Drain();
    }
    Drain();
  }

  void Drain() {
    while (auto* s = risk_sub_->Acquire()) {
      ++seen_.clouds;
      last_cloud_points_ = s->msg.width();
    }
    risk_sub_->Release();
    while (auto* s = native_sub_->Acquire()) {
      ++seen_.native;
      if (s->msg.risk().size() != s->msg.voxels().size() * s->msg.channel_count()) {
        ++seen_.native_mismatch;
      }
    }
    native_sub_->Release();
    while (auto* s = diag_sub_->Acquire()) {
      if (s->msg.status().empty()) continue;
      ++seen_.diagnostics;
      const auto& st = s->msg.status()[0];
      seen_.last_level = st.level();
      if (st.level() != 0) seen_.warn_messages.push_back(st.message());
      seen_.last_diag.clear();
      for (const auto& kv : st.values()) seen_.last_diag[kv.key()] = kv.value();
    }
    diag_sub_->Release();
  }

  std::uint64_t Diag(const std::string& key) const {
    const auto it = seen_.last_diag.find(key);
    return it == seen_.last_diag.end() ? 0 : std::stoull(it->second);
  }
  bool Warned(const std::string& part) const {
    for (const auto& m : seen_.warn_messages) {
      if (m.find(part) != std::string::npos) return true;
    }
    return false;
  }
  // Risk maps published during the next phase: the daemon kept going.
  void ExpectMapsDuring(double seconds, bool back_on, bool odom_on, bool malformed, std::uint64_t min,
                        const char* phase) {
    const std::uint64_t before = seen_.clouds.load(), native_before = seen_.native.load();
    Run(seconds, back_on, odom_on, malformed);
    EXPECT_GE(seen_.clouds.load() - before, AtLeast(min)) << phase;
    EXPECT_GE(seen_.native.load() - native_before, AtLeast(min)) << phase << " (native)";
  }

  int domain_ = 0;
  std::string model_path_;
  vp::PipelineConfig cfg_;
  std::unique_ptr<vp::Pipeline> pipeline_;
  std::unique_ptr<vd::Participant> io_;
  std::unique_ptr<CloudPub> cloud_pub_[2];
  std::unique_ptr<OdomPub> odom_pub_;
  std::unique_ptr<CloudSub> risk_sub_;
  std::unique_ptr<RiskMapSub> native_sub_;
  std::unique_ptr<DiagSub> diag_sub_;
  sensor_msgs::msg::PointCloud2 clouds_[2];
  nav_msgs::msg::Odometry odom_;
  std::int64_t offset_ns_ = 0;
  bool front_on_ = true;  // the front sensor publishes (Run's `back_on` is the back one's)
  std::uint64_t tick_ = 0;
  std::uint32_t last_cloud_points_ = 0;
  Observer seen_;
};

TEST_F(PipelineRobustness, FaultsAreReportedAndTheDaemonKeepsPublishing) {
  // normal
  ExpectMapsDuring(1.5, true, true, false, 8, "normal");
  EXPECT_GT(last_cloud_points_, 1000u);
  EXPECT_EQ(Diag("incomplete_sweeps"), 0u);
  EXPECT_EQ(seen_.native_mismatch.load(), 0u);

  // a sensor goes silent: incomplete sweeps go on, the sensor is named
  ExpectMapsDuring(2.0, false, true, false, 10, "back sensor silent");
  EXPECT_GE(Diag("incomplete_sweeps"), AtLeast(6));
  EXPECT_TRUE(Warned("sensor 'back' silent")) << "no WARN naming the silent sensor";
  ExpectMapsDuring(1.0, true, true, false, 5, "back sensor back");

  // pose gap: clouds inside it lose their points (counted); maps resume after it
  const std::uint64_t gap_before = Diag("points_dropped_pose_gap_queries") + Diag("points_dropped_no_pose");
  Run(0.6, true, false, false);
  ExpectMapsDuring(1.5, true, true, false, 8, "after a pose gap");
  EXPECT_GT(Diag("points_dropped_pose_gap_queries") + Diag("points_dropped_no_pose"), gap_before);

  // clock jump back by 100 s
  offset_ns_ = -100000 * kMs;
  ExpectMapsDuring(2.0, true, true, false, 8, "after a clock jump");
  EXPECT_EQ(Diag("pose_clock_jumps"), 1u);
  EXPECT_TRUE(Warned("clock jumped back")) << "no WARN for the clock jump";

  // malformed clouds from the front sensor: rejected with their reason, the back sensor carries on
  ExpectMapsDuring(1.5, true, true, true, 8, "front clouds malformed");
  std::uint64_t rejected = 0;
  for (const auto& kv : seen_.last_diag) {
    if (kv.first.rfind("rejected_front_", 0) == 0) rejected += std::stoull(kv.second);
  }
  EXPECT_GE(rejected, AtLeast(10));
  EXPECT_TRUE(Warned("clouds rejected"));
  EXPECT_EQ(Diag("map_errors"), 0u);
  EXPECT_EQ(Diag("inference_errors"), 0u);
  EXPECT_EQ(Diag("write_failures"), 0u);
  EXPECT_EQ(seen_.native_mismatch.load(), 0u);
  // Healthy again at the end.
  ExpectMapsDuring(1.5, true, true, false, 8, "recovered");
  if (!kSlow) {
    EXPECT_EQ(seen_.last_level, 0) << (seen_.warn_messages.empty() ? "" : seen_.warn_messages.back());
  }
}

// A step of the daemon's wall clock (NTP, `date -s`) must not stall or rush any stage: waits,
// sweep timeouts, rates and silence are on CLOCK_MONOTONIC. Measured on the wall clock, a step
// forward in a pause of the inputs reports them silent for 10 s, and a step back while a sweep
// waits for a silent sensor holds that sweep, and so every later one, for 10 s.
class PipelineWallClock : public PipelineRobustness {
 protected:
  int Domain() const override { return 94; }
};

TEST_F(PipelineWallClock, StepsKeepStagesAndDiagnosticsAtRate) {
  ExpectMapsDuring(1.5, true, true, false, 8, "before the steps");
  const std::uint64_t incomplete = Diag("incomplete_sweeps");
  const std::size_t warns = seen_.warn_messages.size();
  std::int64_t seam_ns = 0;
  auto step = [&](std::int64_t ns) {
    seam_ns += ns;
    voxtrav::SetWallClockOffsetNs(seam_ns);
    offset_ns_ = -seam_ns;  // the sensors' stamps do not step
  };
  // Forward, then back, each in the middle of a 0.3 s pause of every input.
  for (const std::int64_t ns : {10000 * kMs, -10000 * kMs}) {
    front_on_ = false;
    Run(0.15, false, false, false);
    step(ns);
    Run(0.15, false, false, false);
    front_on_ = true;
    const std::uint64_t diags = seen_.diagnostics.load();
    const std::string phase = "wall clock stepped by " + std::to_string(ns / kMs / 1000) + " s";
    ExpectMapsDuring(2.0, true, true, false, 16, phase.c_str());
    // 2 s at a 0.25 s period: 8 diagnostics messages. Under load DDS may deliver a late one from
    // the pause in this phase; waits that no longer wait would send thousands. (Under a sanitizer
    // the publisher's 2 s take several times as long.)
    EXPECT_GE(seen_.diagnostics.load() - diags, AtLeast(6)) << phase;
    if (!kSlow) {
      EXPECT_LE(seen_.diagnostics.load() - diags, 24u) << phase;
    }
  }
  EXPECT_EQ(Diag("pose_clock_jumps"), 0u);
  // Timing checks, not under a sanitizer (there a 0.3 s pause of the publisher lasts over 1 s).
  // (The pauses themselves may give "no risk map in the last period"; 0.3 s is no silence.)
  if (!kSlow) {
    EXPECT_EQ(Diag("incomplete_sweeps"), incomplete) << "sweeps timed out by a wall-clock step";
    for (std::size_t i = warns; i < seen_.warn_messages.size(); ++i) {
      EXPECT_EQ(seen_.warn_messages[i].find("silent"), std::string::npos) << seen_.warn_messages[i];
    }
  }
  // Back again while every sweep waits out the silent back sensor's timeout.
  ExpectMapsDuring(1.0, false, true, false, 5, "back sensor silent");
  step(-10000 * kMs);
  ExpectMapsDuring(2.0, false, true, false, 10, "wall clock stepped back, back sensor silent");
}

}  // namespace

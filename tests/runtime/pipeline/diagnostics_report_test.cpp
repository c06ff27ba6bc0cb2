// The diagnostics report (runtime/src/pipeline/diagnostics_report.hpp), from hand-built samples:
// which keys each runner reports, the problems that are changes between two samples (and their
// order), the OK messages, and that DiagnosticsLimits holds the largest report uncut.
#include "diagnostics_report.hpp"

#include <gtest/gtest.h>

#include <string>

#include "diagnostic_msgs/msg/DiagnosticStatus.h"

namespace voxtrav::pipeline {
namespace {

using diagnostic_msgs::msg::DiagnosticStatus_Constants::OK;
using diagnostic_msgs::msg::DiagnosticStatus_Constants::WARN;

class DiagnosticsReport : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = PipelineConfig::Defaults();
    ASSERT_GE(config_.sensors.size(), 1u);
    ASSERT_TRUE(assembler_.Plan(config_.Sweep()).ok());
    model_.path = "/opt/voxtrav/model.vxw";
    model_.mode = "int8";
    model_.output_meaning = "total";
    model_.output_channels = 1;
    model_.provenance = "commit=abc";
    src_.config = &config_;
    src_.model = &model_;
    src_.assembler = &assembler_;
    src_.joints = &joints_;
    src_.kernel_variant = "avx2";
    writer_.Plan(DiagnosticsLimits(config_, model_), "voxtrav: test", "voxtrav");
  }

  // A healthy period after `before`: one more risk map per 0.1 s, nothing silent.
  static DiagnosticsSample Healthy(DiagnosticsRunner runner, std::uint64_t maps) {
    DiagnosticsSample s;
    s.runner = runner;
    s.period_s = 1.0;
    s.risk_maps = maps;
    return s;
  }

  DiagnosticsVerdict Write(const DiagnosticsSample& now, const DiagnosticsSample& before) {
    const DiagnosticsVerdict v = WriteDiagnostics(src_, now, before, &writer_);
    status_ = &writer_.Finish(v.level(), 0).status()[0];
    return v;
  }

  bool Has(const std::string& key) const {
    for (const auto& kv : status_->values()) {
      if (kv.key() == key) return true;
    }
    return false;
  }
  std::string Value(const std::string& key) const {
    for (const auto& kv : status_->values()) {
      if (kv.key() == key) return kv.value();
    }
    ADD_FAILURE() << "no key " << key;
    return {};
  }
  const std::string& Message() const { return status_->message(); }

  PipelineConfig config_;
  input::SweepAssembler assembler_;
  input::JointStateCounters joints_;
  input::TransformBufferCounters tf_;
  ModelIdentity model_;
  DiagnosticsSources src_;
  output::DiagnosticsWriter writer_;
  const diagnostic_msgs::msg::DiagnosticStatus* status_ = nullptr;
};

TEST_F(DiagnosticsReport, TheDaemonReportsItsRingsLatenciesAndServicesTheReplayItsIntake) {
  const std::string sensor = config_.sensors[0].name;
  DiagnosticsSample d = Healthy(DiagnosticsRunner::kDaemon, 10);
  d.cloud_dropped[0] = 3;
  d.latency[static_cast<std::size_t>(Stage::kEndToEnd)].p99_ms = 12.5;
  d.services = true;
  d.maps_saved = 2;
  const DiagnosticsVerdict v = Write(d, Healthy(DiagnosticsRunner::kDaemon, 0));
  EXPECT_TRUE(v.ok) << Message();
  EXPECT_EQ(v.level(), OK);
  EXPECT_DOUBLE_EQ(v.rate_hz, 10.0);
  EXPECT_EQ(Value("risk_rate_hz"), "10.00");
  EXPECT_EQ(Value("end_to_end_ms_p99"), "12.500");
  EXPECT_EQ(Value("dropped_clouds_" + sensor), "3");
  EXPECT_EQ(Value("maps_saved"), "2");
  EXPECT_EQ(Value("kernel_variant"), "avx2");
  EXPECT_EQ(Value("model_provenance"), "commit=abc");
  EXPECT_FALSE(Has("messages"));
  EXPECT_FALSE(Has("forced_sweeps"));
  EXPECT_FALSE(Has("tf_frames"));  // tf off: no TF keys
  EXPECT_EQ(Message(), "10.0 Hz, end-to-end p99 12.5 ms");

  DiagnosticsSample r = Healthy(DiagnosticsRunner::kReplay, 5);
  r.messages = 40;
  ASSERT_TRUE(Write(r, Healthy(DiagnosticsRunner::kReplay, 0)).ok) << Message();
  EXPECT_EQ(Value("messages"), "40");
  EXPECT_EQ(Value("forced_sweeps"), "0");
  for (const char* daemon_only : {"end_to_end_ms_p99", "dropped_poses", "skipped_windows",
                                  "write_failures", "resets", "maps_saved"}) {
    EXPECT_FALSE(Has(daemon_only)) << daemon_only;
  }
  EXPECT_FALSE(Has("dropped_clouds_" + sensor));
  EXPECT_EQ(Message(), "5.0 Hz (message time)");
}

TEST_F(DiagnosticsReport, ProblemsAreTheChangesSinceTheLastPeriodWorstFirst) {
  const DiagnosticsSample before = Healthy(DiagnosticsRunner::kDaemon, 10);
  // Nothing changed but the risk maps: OK.
  EXPECT_TRUE(Write(Healthy(DiagnosticsRunner::kDaemon, 20), before).ok) << Message();

  DiagnosticsSample now = before;  // no new risk map
  now.pose_silent_s = kSilentAfterS + 1.5;
  now.pose_clock_jumps = 1;
  now.clouds_rejected = 4;
  now.cloud_undecodable[0] = 2;
  now.pose_undecodable = 7;
  now.service_undecodable = 1;
  const DiagnosticsVerdict v = Write(now, before);
  EXPECT_FALSE(v.ok);
  EXPECT_EQ(v.level(), WARN);
  const std::string& m = Message();
  const std::string sensor = config_.sensors[0].name;
  const std::string want[] = {
      "no risk map in the last period",
      "poses silent for 2.5 s",
      "pose clock jumped back: history cleared",
      "4 clouds rejected",
      "2 undecodable samples from sensor '" + sensor + "'",
      "7 undecodable pose samples on " + config_.pose_topic,
      "1 undecodable service requests",
  };
  std::size_t at = 0;
  for (const std::string& w : want) {
    const std::size_t found = m.find(w, at);
    ASSERT_NE(found, std::string::npos) << "'" << w << "' (in order) in: " << m;
    at = found + w.size();
  }
  // The same totals again: the changes are over, the states (no risk map, silent poses) remain.
  EXPECT_FALSE(Write(now, now).ok);
  EXPECT_EQ(Message(), "no risk map in the last period; poses silent for 2.5 s");
}

TEST_F(DiagnosticsReport, TfProblemsAndKeysWithTheTree) {
  src_.tf = &tf_;
  tf_.frames.store(5);
  tf_.rejected[0].store(3);
  DiagnosticsSample before = Healthy(DiagnosticsRunner::kDaemon, 0);
  DiagnosticsSample now = Healthy(DiagnosticsRunner::kDaemon, 10);
  now.tf_rejected = 3;
  now.tf_undecodable = 1;
  now.tf_dropped = 6;
  EXPECT_FALSE(Write(now, before).ok);
  EXPECT_EQ(Value("tf_frames"), "5");
  EXPECT_EQ(Value("tf_dropped"), "6");
  EXPECT_EQ(Value("tf_rejected"), "3");
  EXPECT_EQ(Value(std::string("tf_rejected_") + input::TfRejectName(static_cast<input::TfReject>(0))),
            "3");
  EXPECT_NE(Message().find("3 TF transforms rejected"), std::string::npos) << Message();
  EXPECT_NE(Message().find("1 undecodable samples on " + config_.tf.topic), std::string::npos)
      << Message();
}

// The largest report this configuration can produce (every rejection reason of every sensor, the
// TF tree with every reason, services) fits the writer DiagnosticsLimits sized: nothing is cut.
TEST_F(DiagnosticsReport, LimitsHoldTheLargestReportUncut) {
  src_.tf = &tf_;
  for (auto& r : tf_.rejected) r.store(1);
  DiagnosticsSample now = Healthy(DiagnosticsRunner::kDaemon, 1);
  now.services = true;
  for (std::size_t s = 0; s < config_.sensors.size(); ++s) {
    now.cloud_undecodable[s] = 1;
    now.sensor_silent_s[s] = 1e6;
  }
  now.pose_silent_s = 1e6;
  now.clouds_rejected = 1;
  now.tf_rejected = 1;
  now.tf_undecodable = 1;
  now.pose_undecodable = 1;
  now.pose_clock_jumps = 1;
  now.service_undecodable = 1;
  (void)Write(now, DiagnosticsSample{});
  EXPECT_EQ(writer_.truncated(), 0u) << Message();
  EXPECT_LT(status_->values().size(), DiagnosticsLimits(config_, model_).values);
}

}  // namespace
}  // namespace voxtrav::pipeline

// Tests of runtime/src/pipeline: the configuration defaults against the simulator's mounts, the
// risk cloud layout, and that the steady state of the stages (assembly -> map -> window -> network
// -> risk cloud) never allocates. Deskew and sweep assembly: tests/runtime/input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "synthetic_sweep.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav_msgs/msg/RiskMap.h"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/pipeline/latency.hpp"
#include "voxtrav/runtime/output/risk_encoder.hpp"
#include "voxtrav/runtime/postprocess/postprocessor.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/weights_format/model_file.hpp"
#include "temp_path.hpp"

namespace {

using voxtrav::test::InsertPose;
using voxtrav::test::kMs;
using voxtrav::test::kT0;
using voxtrav::test::MakeCloud;
using voxtrav::test::SweepPoints;
using voxtrav::test::TrueOdomBase;
using voxtrav::test::TestConfig;
using voxtrav::test::WorldPoint;

using voxtrav::input::PoseBuffer;
using voxtrav::pipeline::PipelineConfig;
using voxtrav::input::Scan;
using voxtrav::input::SweepAssembler;






TEST(PipelineConfigTest, DefaultsAreTheSimulatorsMountsAndValid) {
  const PipelineConfig c = PipelineConfig::Defaults();
  ASSERT_TRUE(c.Validate().ok()) << c.Validate().message();
  ASSERT_EQ(c.sensors.size(), 2u);
  const voxtrav::sim::LidarMount mounts[2] = {voxtrav::sim::FrontLidarMount(),
                                             voxtrav::sim::BackLidarMount()};
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(c.sensors[i].frame_id, mounts[i].frame_id);
    EXPECT_TRUE(c.sensors[i].T_base_sensor().isApprox(mounts[i].T_base_sensor, 1e-12))
        << c.sensors[i].name << "\n" << c.sensors[i].T_base_sensor().matrix() << "\nvs\n"
        << mounts[i].T_base_sensor.matrix();
  }
}

TEST(PipelineConfigTest, ValidateNamesTheBadSetting) {
  PipelineConfig c = PipelineConfig::Defaults();
  c.sensors[1].name = "front";
  EXPECT_NE(std::string(c.Validate().message()).find("sensors[1].name"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.sensors[0].rotation = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  EXPECT_NE(std::string(c.Validate().message()).find("unit quaternion"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.risk_topic = "bad//topic";
  EXPECT_NE(std::string(c.Validate().message()).find("outputs.risk_topic"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.dds_transport = "carrier-pigeon";
  EXPECT_FALSE(c.Validate().ok());
  c = PipelineConfig::Defaults();
  c.sensors[1].extrinsic_from_config = false;
  EXPECT_TRUE(c.Validate().ok()) << "from /tf_static: " << c.Validate().message();
  c.tf.enabled = false;
  EXPECT_NE(std::string(c.Validate().message()).find("sensors[1] ('back'): no translation"),
            std::string::npos);
  c.robot.urdf_path = "/robot.urdf";
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
  c = PipelineConfig::Defaults();
  c.pose_source = voxtrav::pipeline::PoseSource::kTf;
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
  c.tf.enabled = false;
  EXPECT_NE(std::string(c.Validate().message()).find("needs tf.enabled"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.base_aliases = {"odom"};
  EXPECT_NE(std::string(c.Validate().message()).find("frames.base_aliases"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.tf.static_topic = c.tf.topic;
  EXPECT_NE(std::string(c.Validate().message()).find("tf.static_topic"), std::string::npos);
  c = PipelineConfig::Defaults();
  c.base_frame = "base_link";  // the default aliases then name "base" only
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
  EXPECT_EQ(c.EffectiveBaseAliases(), std::vector<std::string>{"base"});
  c = PipelineConfig::Defaults();
  c.islands.traversable_risk = 0.0;
  EXPECT_NE(std::string(c.Validate().message()).find("postprocess.islands.traversable_risk"),
            std::string::npos);
  c = PipelineConfig::Defaults();
  c.fusion.capacity = 5000;
  EXPECT_NE(std::string(c.Validate().message()).find("postprocess.fusion.capacity"),
            std::string::npos);
  c = PipelineConfig::Defaults();
  c.fusion.max_weight = 0.5;
  EXPECT_NE(std::string(c.Validate().message()).find("postprocess.fusion.max_weight"),
            std::string::npos);
  c = PipelineConfig::Defaults();
  c.native_risk_topic = "bad//topic";
  EXPECT_NE(std::string(c.Validate().message()).find("outputs.native_risk_topic"),
            std::string::npos);
  c.native_risk_topic.clear();
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
  c = PipelineConfig::Defaults();
  c.tf.link_horizon_s = 0.0;
  EXPECT_NE(std::string(c.Validate().message()).find("tf.link_horizon_s"), std::string::npos);
}

// Finding: tf.buffer_samples x tf.max_dynamic_links was unbounded, so Create's Plan allocated
// without limit and std::bad_alloc escaped it. Validate (the first step of Create) refuses it with
// the budget named.
TEST(PipelineConfigTest, TfHistoriesBeyondTheBudgetAreRefused) {
  PipelineConfig c = PipelineConfig::Defaults();
  c.tf.max_frames = 4096;
  c.tf.max_dynamic_links = 4096;
  c.tf.buffer_samples = 65536;  // 16 GiB of histories
  const voxtrav::Status s = c.Validate();
  EXPECT_EQ(s.code(), voxtrav::StatusCode::kBudgetExceeded) << s.message();
  EXPECT_NE(std::string(s.message()).find("tf: max_dynamic_links 4096 x buffer_samples 65536"),
            std::string::npos)
      << s.message();
  c.tf.max_dynamic_links = 32;  // 2^21 samples: the budget
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().message();
}

TEST(LatencyHistogramTest, PercentilesWithinOneBucket) {
  voxtrav::pipeline::LatencyHistogram h;
  for (int i = 1; i <= 100; ++i) h.Record(static_cast<std::int64_t>(i) * kMs);
  const auto s = h.Take(true);
  EXPECT_EQ(s.count, 100u);
  EXPECT_GE(s.p50_ms, 50.0);
  EXPECT_LE(s.p50_ms, 50.0 * 1.1);
  EXPECT_GE(s.p99_ms, 99.0);
  EXPECT_LE(s.p99_ms, 100.0);
  EXPECT_DOUBLE_EQ(s.max_ms, 100.0);
  EXPECT_EQ(h.Take(true).count, 0u);
}

// The stages of a full sweep: a random model, map, window, network and risk cloud.
class StagesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_path_ = voxtrav::test::TempPath("voxtrav_pipeline_test_model.vxw");
    voxtrav::weights::ModelWriter writer;
    ASSERT_TRUE(voxtrav::weights::GenerateRandomModel(voxtrav::weights::Architecture{}, 3, &writer).ok());
    ASSERT_TRUE(writer.WriteFile(model_path_).ok());
    cfg_ = TestConfig();
    cfg_.model_path = model_path_;
    cfg_.keep_encoder_sets = true;
    ASSERT_TRUE(as_.Plan(cfg_.Sweep()).ok());
    ASSERT_TRUE(map_.Plan(cfg_).ok());
    const voxtrav::Status s = voxtrav::pipeline::InferenceStage::Load(cfg_, &infer_);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(infer_->PlanFrame(&frame_).ok());
    ASSERT_TRUE(encoder_.Plan(infer_->channel_names(), cfg_.odom_frame,
                              voxtrav::pipeline::InferenceStage::kMaxOutputVoxels).ok());
    ASSERT_TRUE(post_.Plan(cfg_.fusion, cfg_.islands,
                           static_cast<int>(infer_->channel_names().size()),
                           voxtrav::pipeline::InferenceStage::kMaxOutputVoxels).ok());
    encoder_.PlanCloud(&risk_);
    ASSERT_TRUE(encoder_.PlanRiskMap(&risk_map_).ok());
    ASSERT_TRUE(poses_.Plan(1024).ok());
    ASSERT_TRUE(scan_.Plan(as_.max_rays()).ok());
    ASSERT_TRUE(window_.Plan().ok());
  }
  void TearDown() override { std::remove(model_path_.c_str()); }

  std::string model_path_;
  PipelineConfig cfg_;
  voxtrav::input::SweepAssembler as_;
  voxtrav::pipeline::MapStage map_;
  std::unique_ptr<voxtrav::pipeline::InferenceStage> infer_;
  voxtrav::postprocess::RiskFrame frame_;
  voxtrav::postprocess::Postprocessor post_;
  voxtrav::output::RiskEncoder encoder_;
  sensor_msgs::msg::PointCloud2 risk_;
  voxtrav_msgs::msg::RiskMap risk_map_;
  PoseBuffer poses_;
  voxtrav::input::Scan scan_;
  voxtrav::pipeline::Window window_;
};

TEST_F(StagesTest, RiskCloudHasXyzAndRiskFieldsInTheOdomFrame) {
  InsertPose(&poses_, kT0);
  const std::int64_t stamp = kT0;
  for (std::size_t s = 0; s < 2; ++s) {
    const auto msg = MakeCloud(cfg_.sensors[s].frame_id, stamp, cfg_.sensors[s].T_base_sensor(),
                               SweepPoints(stamp, 3000, 33000, 0.1 * static_cast<double>(s)));
    ASSERT_TRUE(as_.Offer(s, msg, 0).ok());
  }
  InsertPose(&poses_, kT0 + 100 * kMs);
  ASSERT_TRUE(as_.TryAssemble(kMs, poses_, &scan_));
  ASSERT_TRUE(map_.Run(scan_, &window_).ok());
  ASSERT_GT(window_.count, 100u);
  const voxtrav::Status s = infer_->Run(window_, &frame_);
  ASSERT_TRUE(s.ok()) << s.message();
  post_.Apply(&frame_);
  ASSERT_TRUE(encoder_.WriteCloud(frame_, &risk_).ok());
  const std::int32_t voxels = frame_.count;
  ASSERT_EQ(risk_.fields().size(), 4u);
  const char* names[4] = {"x", "y", "z", "risk"};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(risk_.fields()[i].name(), names[i]);
    EXPECT_EQ(risk_.fields()[i].offset(), 4 * i);
    EXPECT_EQ(risk_.fields()[i].datatype(), 7);
  }
  EXPECT_EQ(risk_.header().frame_id(), "odom");
  EXPECT_EQ(risk_.point_step(), 16u);
  EXPECT_EQ(risk_.width(), static_cast<std::uint32_t>(voxels));
  EXPECT_EQ(risk_.data().size(), 16u * static_cast<std::size_t>(voxels));
  EXPECT_EQ(static_cast<std::size_t>(voxels), window_.count);  // keep_encoder_sets
  const std::int64_t stamp_ns = risk_.header().stamp().sec() * 1000000000LL + risk_.header().stamp().nanosec();
  EXPECT_EQ(stamp_ns, kT0 + 100 * kMs);
  // Every voxel centre is inside the 8 x 8 x 4 m window around the base, and the ground (z = 0.02,
  // voxel centre 0.05) holds a good part of them.
  const Eigen::Vector3d base = TrueOdomBase(kT0 + 100 * kMs).translation();
  int ground = 0;
  for (std::int32_t i = 0; i < voxels; ++i) {
    float v[4];
    std::memcpy(v, risk_.data().data() + 16 * i, 16);
    EXPECT_LE(std::fabs(v[0] - base.x()), 5.7);
    EXPECT_LE(std::fabs(v[1] - base.y()), 5.7);
    EXPECT_LE(std::fabs(v[2] - base.z()), 2.1);
    EXPECT_GE(v[3], 0.0f);
    EXPECT_LE(v[3], 1.0f);
    // A voxel centre is (n + 0.5) * 0.1.
    EXPECT_NEAR(std::fmod(std::fabs(v[0]) + 1e-4, 0.1), 0.05, 2e-3);
    if (std::fabs(v[2] - 0.05f) < 1e-3f) ++ground;
  }
  EXPECT_GT(ground, voxels / 3);
}

TEST_F(StagesTest, SteadyStateOf100SweepsDoesNotAllocate) {
  constexpr int kWarmup = 3, kSweeps = 100;
  constexpr std::int64_t kPeriod = 100 * kMs;
  // The input messages are made up front (allocates); then everything the stage threads do runs
  // armed: pose insertion, decode + deskew + merge, integrate + window, network, fusion + island
  // removal (both on, the defaults), risk cloud + native risk map.
  std::vector<sensor_msgs::msg::PointCloud2> clouds;
  for (int k = 0; k < kWarmup + kSweeps; ++k) {
    const std::int64_t stamp = kT0 + k * kPeriod;
    for (std::size_t s = 0; s < 2; ++s) {
      clouds.push_back(MakeCloud(cfg_.sensors[s].frame_id, stamp, cfg_.sensors[s].T_base_sensor(),
                                 SweepPoints(stamp, 2000, 49000, 0.2 * k + static_cast<double>(s))));
    }
  }
  InsertPose(&poses_, kT0);
  std::uint64_t published = 0, allocations = 0;
  std::int64_t voxels_sum = 0;
  auto run_sweep = [&](int k) {
    const std::int64_t end = kT0 + (k + 1) * kPeriod;
    const std::int64_t now = 1000 * kMs + end;
    for (std::size_t s = 0; s < 2; ++s) {
      if (!as_.Offer(s, clouds[static_cast<std::size_t>(2 * k) + s], now).ok()) return;
    }
    const Eigen::Isometry3d T = TrueOdomBase(end);
    if (!poses_.Insert(end, T.translation(), Eigen::Quaterniond(T.rotation())).ok()) return;
    if (!as_.TryAssemble(now, poses_, &scan_)) return;
    if (!map_.Run(scan_, &window_).ok()) return;
    if (!infer_->Run(window_, &frame_).ok()) return;
    post_.Apply(&frame_);
    if (!encoder_.WriteCloud(frame_, &risk_).ok()) return;
    if (!encoder_.WriteRiskMap(frame_, static_cast<std::uint32_t>(k), &risk_map_).ok()) return;
    voxels_sum += frame_.count;
    ++published;
  };
  for (int k = 0; k < kWarmup; ++k) run_sweep(k);
  published = 0;
  {
    voxtrav::test::AllocScope scope;
    for (int k = kWarmup; k < kWarmup + kSweeps; ++k) run_sweep(k);
    allocations = scope.allocations();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(published, static_cast<std::uint64_t>(kSweeps));
  EXPECT_GT(voxels_sum, 100 * kSweeps);
  EXPECT_EQ(as_.counters().incomplete_sweeps.load(), 0u);
}

TEST(InferenceStageTest, MissingAndCorruptModelFilesAreRefusedWithTheReason) {
  PipelineConfig cfg = PipelineConfig::Defaults();
  std::unique_ptr<voxtrav::pipeline::InferenceStage> st;
  voxtrav::Status s = voxtrav::pipeline::InferenceStage::Load(cfg, &st);
  EXPECT_EQ(s.code(), voxtrav::StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("--model"), std::string::npos);
  cfg.model_path = voxtrav::test::TempPath("no_such_model.vxw");
  s = voxtrav::pipeline::InferenceStage::Load(cfg, &st);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.message()).find("no_such_model.vxw"), std::string::npos);
  // A valid model with another resolution than the map's.
  voxtrav::weights::Architecture arch;
  arch.resolution_m = 0.05;
  voxtrav::weights::ModelWriter writer;
  ASSERT_TRUE(voxtrav::weights::GenerateRandomModel(arch, 1, &writer).ok());
  cfg.model_path = voxtrav::test::TempPath("voxtrav_res005.vxw");
  ASSERT_TRUE(writer.WriteFile(cfg.model_path).ok());
  s = voxtrav::pipeline::InferenceStage::Load(cfg, &st);
  EXPECT_EQ(s.code(), voxtrav::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("resolution"), std::string::npos) << s.message();
  std::remove(cfg.model_path.c_str());
}

}  // namespace

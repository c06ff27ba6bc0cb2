// Golden digests of the whole in-process pipeline (scan assembly -> map ->
// window -> int8 network
// -> fusion + island removal -> native risk map) with the shipped model on a
// fixed input.
//
// Theory of operation. The input is golden_scene.hpp's (two sensors, six sweeps
// of a moving, turning robot over ground, a wall and a table; the same bytes on
// every IEEE-754 machine). Each stage's output is folded into an FNV-1a digest, and
// the digests are compared with the ones recorded below. The same test runs
// once per kernel variant (VOXTRAV_KERNELS, one ctest registration each) on
// x86-64, and in the aarch64 cross tree under qemu (scripts/test-arm-runtime):
// every variant on every architecture must give the recorded digests, so the
// int8 risks published on a Jetson are bit for bit the x86 ones. The stages are
// compared in order, so a mismatch names the first one that differs.
//
// When a change is meant to alter results (new model, map rule, ...), run the
// test, check that the change is intended, and record the digests it prints.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "golden_scene.hpp"
#include "sensor_msgs/msg/PointCloud2.h"
#include "synthetic_sweep.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/output/risk_encoder.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"
#include "voxtrav/runtime/input/scan_assembly.hpp"
#include "voxtrav/runtime/pipeline/stages.hpp"
#include "voxtrav/runtime/postprocess/postprocessor.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace {

using voxtrav::test::kMs;
using voxtrav::test::kT0;
using voxtrav::test::golden::Digest;
using voxtrav::test::golden::Hex;
using voxtrav::test::golden::kPeriod;
using voxtrav::test::golden::kPointsPerCloud;
using voxtrav::test::golden::kSweeps;
using voxtrav::test::golden::OdomBase;
using voxtrav::test::golden::ScenePoints;

struct StageDigests {
  std::uint64_t clouds, rays, window, network, published;
};

// Digests recorded on x86-64 (every variant) and checked on aarch64 (every
// variant).
constexpr StageDigests kRecorded = {
    0x5676a87ef01ad747ULL, 0xd779b987ada9445bULL, 0xa36ad0b034e93fe9ULL,
    0x743427a33dd7f1f4ULL, voxtrav::test::golden::kPublishedDigest};

TEST(PipelineGolden, ShippedModelGivesTheRecordedDigestsOnEveryVariant) {
  const char *forced = std::getenv("VOXTRAV_KERNELS");
  const voxtrav::kernels::DispatchChoice &choice =
      voxtrav::kernels::ActiveDispatch();
  if (forced != nullptr && forced[0] != '\0') {
    if (choice.forced_ignored)
      GTEST_SKIP() << "variant '" << forced << "' cannot run here";
    ASSERT_STREQ(voxtrav::kernels::VariantName(choice.variant), forced);
  }

  voxtrav::pipeline::PipelineConfig cfg =
      voxtrav::pipeline::PipelineConfig::Defaults();
  cfg.model_path = VOXTRAV_SHIPPED_MODEL;
  for (auto &s : cfg.sensors)
    s.max_points = kPointsPerCloud;
  voxtrav::input::SweepAssembler as;
  voxtrav::pipeline::MapStage map;
  std::unique_ptr<voxtrav::pipeline::InferenceStage> infer;
  voxtrav::postprocess::RiskFrame frame;
  voxtrav::postprocess::Postprocessor post;
  voxtrav::output::RiskEncoder encoder;
  voxtrav_msgs::msg::RiskMap risk_map;
  voxtrav::input::PoseBuffer poses;
  voxtrav::input::Scan scan;
  voxtrav::pipeline::Window window;
  ASSERT_TRUE(as.Plan(cfg.Sweep()).ok());
  ASSERT_TRUE(map.Plan(cfg).ok());
  const voxtrav::Status s =
      voxtrav::pipeline::InferenceStage::Load(cfg, &infer);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(infer->identity().mode, "int8");
  ASSERT_TRUE(infer->PlanFrame(&frame).ok());
  ASSERT_TRUE(encoder
                  .Plan(infer->channel_names(), cfg.odom_frame,
                        voxtrav::pipeline::InferenceStage::kMaxOutputVoxels)
                  .ok());
  ASSERT_TRUE(post.Plan(cfg.fusion, cfg.islands,
                        static_cast<int>(infer->channel_names().size()),
                        voxtrav::pipeline::InferenceStage::kMaxOutputVoxels)
                  .ok());
  ASSERT_TRUE(encoder.PlanRiskMap(&risk_map).ok());
  ASSERT_TRUE(poses.Plan(1024).ok());
  ASSERT_TRUE(scan.Plan(as.max_rays()).ok());
  ASSERT_TRUE(window.Plan().ok());

  Digest clouds, rays, cells, network, published;
  auto insert_pose = [&](std::int64_t t) {
    const Eigen::Isometry3d T = OdomBase(t);
    ASSERT_TRUE(
        poses.Insert(t, T.translation(), Eigen::Quaterniond(T.rotation()))
            .ok());
  };
  for (int p = 0; p <= 10; ++p)
    insert_pose(kT0 - 100 * kMs + p * 10 * kMs);
  std::int64_t voxels = 0, walkable = 0, risky = 0;
  for (int k = 0; k < kSweeps; ++k) {
    const std::int64_t stamp = kT0 + k * kPeriod;
    for (int p = 1; p <= 10; ++p)
      insert_pose(stamp + p * 10 * kMs);
    for (std::size_t i = 0; i < cfg.sensors.size(); ++i) {
      const auto msg = voxtrav::test::MakeCloud(
          cfg.sensors[i].frame_id, stamp, cfg.sensors[i].T_base_sensor(),
          ScenePoints(stamp,
                      static_cast<std::uint32_t>(2 * k + static_cast<int>(i))),
          OdomBase);
      clouds.Bytes(msg.data().data(), msg.data().size());
      ASSERT_TRUE(as.Offer(i, msg, 0).ok());
    }
    ASSERT_TRUE(as.TryAssemble(kMs, poses, &scan)) << "sweep " << k;
    for (std::size_t r = 0; r < scan.count; ++r) {
      const voxtrav::map::ScanRay &ray = scan.rays[r];
      for (float v : {ray.ox, ray.oy, ray.oz, ray.ex, ray.ey, ray.ez})
        rays.Value(v);
      rays.Value(ray.no_return);
    }
    ASSERT_TRUE(map.Run(scan, &window).ok());
    cells.Value(window.count);
    for (std::size_t c = 0; c < window.count; ++c) {
      cells.Value(window.coords[c].x);
      cells.Value(window.coords[c].y);
      cells.Value(window.coords[c].z);
    }
    const voxtrav::Status r = infer->Run(window, &frame);
    ASSERT_TRUE(r.ok()) << r.message();
    // int8 model: each risk is 1 - q / 127 of the head's int8 output q, so its
    // bits are q's.
    network.Value(frame.count);
    for (std::int32_t i = 0; i < frame.count; ++i) {
      network.Value(frame.keys[i].x);
      network.Value(frame.keys[i].y);
      network.Value(frame.keys[i].z);
      for (int c = 0; c < frame.channels; ++c)
        network.Value(frame.Risk(i, c));
    }
    post.Apply(&frame);
    ASSERT_TRUE(
        encoder.WriteRiskMap(frame, static_cast<std::uint32_t>(k), &risk_map)
            .ok());
    voxtrav::test::golden::FoldRiskMap(risk_map, &published);
    voxels += frame.count;
    for (std::int32_t i = 0; i < frame.count; ++i) {
      walkable += frame.MinRisk(i) < 0.3f;
      risky += frame.MinRisk(i) > 0.7f;
    }
  }
  // The input is a real scene for the model: thousands of voxels per frame,
  // both floor it may walk on and voxels it rates otherwise (at least 2 % not
  // walkable, some risky), so the digests cover risks at both ends.
  EXPECT_GT(voxels, 2000 * kSweeps);
  EXPECT_GT(walkable, voxels / 10);
  EXPECT_GT(voxels - walkable, voxels / 50);
  EXPECT_GT(risky, 0);

  const StageDigests got = {clouds.value(), rays.value(), cells.value(),
                            network.value(), published.value()};
  std::printf("variant %s, %lld output voxels (%lld walkable, %lld risky); "
              "digests {%s, %s, %s, %s, %s}\n",
              voxtrav::kernels::VariantName(choice.variant),
              static_cast<long long>(voxels), static_cast<long long>(walkable),
              static_cast<long long>(risky), Hex(got.clouds).c_str(),
              Hex(got.rays).c_str(), Hex(got.window).c_str(),
              Hex(got.network).c_str(), Hex(got.published).c_str());
  // In pipeline order: the first mismatch is the stage that differs.
  ASSERT_EQ(Hex(got.clouds), Hex(kRecorded.clouds))
      << "the input clouds differ (test generator)";
  ASSERT_EQ(Hex(got.rays), Hex(kRecorded.rays))
      << "decode + deskew + merge differ";
  ASSERT_EQ(Hex(got.window), Hex(kRecorded.window))
      << "map integration or window extraction differ";
  ASSERT_EQ(Hex(got.network), Hex(kRecorded.network))
      << "the int8 network's outputs differ";
  ASSERT_EQ(Hex(got.published), Hex(kRecorded.published))
      << "fusion, islands or the writer differ";
}

} // namespace

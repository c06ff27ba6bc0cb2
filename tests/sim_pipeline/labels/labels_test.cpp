// Patch labelling end to end on a small generated patch: determinism across threads, shards that
// merge to the unsharded result, resume from a checkpoint, the HDF5 round trip, aggregation, and a
// short mujoco run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "voxtrav/sim/labels/labels.hpp"
#include "temp_path.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

vl::TerrainScene SmallPatch() {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 8.0;
  c.perlin_amplitude = 0.2;
  vl::TerrainScene s;
  EXPECT_TRUE(vl::GenerateTerrain(c, 31, &s).ok());
  return s;
}

vl::LabelConfig KinConfig() {
  vl::LabelConfig c;
  c.backend = vl::Backend::kKinematic;
  c.seed = 5;
  c.trials = 10;
  c.poses.stride = 4;
  return c;
}

void ExpectSameResults(const vl::PatchLabels& a, const vl::PatchLabels& b) {
  EXPECT_EQ(a.support.size(), b.support.size());
  EXPECT_EQ(a.evaluated, b.evaluated);
  EXPECT_EQ(a.pose_status, b.pose_status);
  EXPECT_EQ(a.successes, b.successes);
}

}  // namespace

TEST(sim_pipeline_labels_patch, KinematicDeterministicAcrossThreads) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c = KinConfig();
  vl::PatchLabels one, three;
  ASSERT_TRUE(vl::LabelPatch(s, c, &one).ok());
  c.threads = 3;
  ASSERT_TRUE(vl::LabelPatch(s, c, &three).ok());
  ExpectSameResults(one, three);
  ASSERT_GT(one.support.size(), 100u);
  std::size_t placed = 0, succ = 0;
  for (std::uint8_t st : one.pose_status) placed += st == 0;
  for (std::uint8_t v : one.successes) succ += v;
  std::printf("%zu support voxels, %zu poses placed, %llu trials, %zu successes, %.3f s\n", one.support.size(), placed,
              static_cast<unsigned long long>(one.trials_run), succ, one.seconds);
  EXPECT_GT(placed, 0u);
  EXPECT_GT(succ, 0u);
  EXPECT_LT(succ, placed * 6 * 10);
}

TEST(sim_pipeline_labels_patch, ShardsMergeToTheFullResult) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c = KinConfig();
  vl::PatchLabels full, a, b, merged;
  ASSERT_TRUE(vl::LabelPatch(s, c, &full).ok());
  c.shard_count = 2;
  c.shard_index = 0;
  ASSERT_TRUE(vl::LabelPatch(s, c, &a).ok());
  c.shard_index = 1;
  ASSERT_TRUE(vl::LabelPatch(s, c, &b).ok());
  ASSERT_TRUE(vl::MergeLabels({a, b}, &merged).ok());
  ExpectSameResults(full, merged);
  vl::PatchLabels twice;
  EXPECT_FALSE(vl::MergeLabels({a, a}, &twice).ok());
}

TEST(sim_pipeline_labels_patch, ResumesFromCheckpoint) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c = KinConfig();
  c.checkpoint_path = voxtrav::test::TempPath("labels_ckpt.bin");
  std::remove(c.checkpoint_path.c_str());
  vl::PatchLabels full, partial, resumed;
  ASSERT_TRUE(vl::LabelPatch(s, c, &full).ok());
  // Interrupt a second run after the first progress report.
  std::atomic<bool> stop{false};
  ASSERT_TRUE(vl::LabelPatch(s, c, &partial, [&](std::size_t, std::size_t) { stop = true; }, &stop).ok());
  std::size_t done = 0;
  for (std::uint8_t e : partial.evaluated) done += e;
  EXPECT_GT(done, 0u);
  EXPECT_LT(done, partial.support.size());
  c.resume = true;
  ASSERT_TRUE(vl::LabelPatch(s, c, &resumed).ok());
  ExpectSameResults(full, resumed);
  EXPECT_EQ(partial.trials_run + resumed.trials_run, full.trials_run);  // the resumed run only did the rest
  // A checkpoint of another configuration is refused.
  c.seed = 6;
  vl::PatchLabels other;
  EXPECT_EQ(vl::LabelPatch(s, c, &other).code(), voxtrav::StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_labels_patch, Hdf5RoundTripAndAggregation) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c = KinConfig();
  c.shard_count = 2;  // half the voxels stay unevaluated
  vl::PatchLabels L, back;
  ASSERT_TRUE(vl::LabelPatch(s, c, &L).ok());
  const std::string path = voxtrav::test::TempPath("labels_test.h5");
  ASSERT_TRUE(vl::WriteLabels(L, path).ok());
  const voxtrav::Status st = vl::ReadLabels(path, &back);
  ASSERT_TRUE(st.ok()) << st.message();
  ExpectSameResults(L, back);
  EXPECT_EQ(back.grid.occupancy, L.grid.occupancy);
  EXPECT_EQ(back.seed, L.seed);
  EXPECT_EQ(back.policy_hash, L.policy_hash);
  EXPECT_EQ(back.config_json, L.config_json);
  const vl::Aggregates a = vl::Aggregate(L);
  for (std::size_t v = 0; v < L.support.size(); ++v) {
    if (!L.evaluated[v]) {
      EXPECT_TRUE(std::isnan(a.c1[v]));  // unknown, not untraversable
      continue;
    }
    EXPECT_GE(a.c1[v], 0.0f);
    EXPECT_LE(a.c1[v], 1.0f);
  }
  EXPECT_EQ(vl::ReadLabels("/nonexistent.h5", &back).code(), voxtrav::StatusCode::kNotFound);
}

// Limit sets (calibration): each set runs on the same poses and trial seeds as a plain run with
// those limits, and a set equal to the run's own limits reproduces its successes.
TEST(sim_pipeline_labels_patch, LimitSetsMatchPlainRunsWithThoseLimits) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c = KinConfig();
  c.trials = 3;
  vl::KinematicLimits other;
  other.step_up = 0.16;
  other.footprint_width = 0.4;
  other.randomize = 0.0;
  c.limit_sets = {c.kinematic, other};
  vl::PatchLabels L, plain;
  ASSERT_TRUE(vl::LabelPatch(s, c, &L).ok());
  const std::size_t cases = L.successes.size();
  ASSERT_EQ(L.limit_set_successes.size(), 2 * cases);
  EXPECT_TRUE(std::equal(L.successes.begin(), L.successes.end(), L.limit_set_successes.begin()));
  vl::LabelConfig p = KinConfig();
  p.trials = 3;
  p.kinematic = other;
  ASSERT_TRUE(vl::LabelPatch(s, p, &plain).ok());
  EXPECT_EQ(plain.pose_status, L.pose_status);
  EXPECT_TRUE(std::equal(plain.successes.begin(), plain.successes.end(), L.limit_set_successes.begin() + cases));
  EXPECT_NE(plain.successes, L.successes) << "the two limit sets should differ somewhere on this patch";
  // The sets as JSON parse back to the same limits; unknown fields are refused.
  std::vector<vl::KinematicLimits> back;
  ASSERT_TRUE(vl::ParseKinematicLimits(L.limit_sets_json, vl::KinematicLimits(), "t", &back).ok());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].step_up, 0.16);
  EXPECT_EQ(back[1].randomize, 0.0);
  EXPECT_EQ(vl::ParseKinematicLimits("{\"step_upp\": 1}", vl::KinematicLimits(), "t", &back).code(),
            voxtrav::StatusCode::kInvalidArgument);
  // Physics and shards are refused with limit sets.
  c.backend = vl::Backend::kMujoco;
  EXPECT_EQ(vl::LabelPatch(s, c, &L).code(), voxtrav::StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_labels_patch, AggregationBins) {
  vl::PatchLabels L;
  L.headings = 36;
  L.trials = 10;
  L.support = {{0, 0, 0}};
  L.evaluated = {1};
  L.pose_status.assign(36, 0);
  L.successes.assign(36 * 6, 0);
  // Heading 0 (0 deg) and heading 19 (190 deg), forward: 10 of 10; everything else fails.
  L.successes[L.SuccessIndex(0, 0, 0)] = 10;
  L.successes[L.SuccessIndex(0, 19, 0)] = 10;
  const vl::Aggregates a = vl::Aggregate(L);
  EXPECT_NEAR(a.c1[0], 20.0 / (36 * 6 * 10), 1e-6);
  // Orientation bin k = headings k and k + 18 (front/back symmetry): 190 deg folds onto 10 deg.
  EXPECT_NEAR(a.c18[0], 10.0 / (2 * 6 * 10), 1e-6);
  EXPECT_NEAR(a.c18[1], 10.0 / (2 * 6 * 10), 1e-6);
  for (int k = 2; k < 18; ++k) EXPECT_NEAR(a.c18[static_cast<std::size_t>(k)], 0.0, 1e-6) << k;
  // c4 bin 0 (+x +- 45 deg): for each linear command the 9 headings that move the robot that way
  // (forward from headings -40..40 deg, backward from 140..220, ...): 36 poses x 10 trials.
  EXPECT_NEAR(a.c4[0], 10.0 / (9 * 4 * 10), 1e-6);
  EXPECT_NEAR(a.c4[1], 0.0, 1e-6);
  EXPECT_NEAR(a.c4[2], 10.0 / (9 * 4 * 10), 1e-6);  // forward from 190 deg moves along -x
}

TEST(sim_pipeline_labels_patch, MujocoShortRun) {
  const vl::TerrainScene s = SmallPatch();
  vl::LabelConfig c;
  c.backend = vl::Backend::kMujoco;
  c.seed = 5;
  c.trials = 1;
  c.poses.headings = 4;
  c.max_voxels = 3;
  c.threads = 2;
  vl::PatchLabels L;
  const voxtrav::Status st = vl::LabelPatch(s, c, &L);
  ASSERT_TRUE(st.ok()) << st.message();
  std::size_t evaluated = 0;
  for (std::uint8_t e : L.evaluated) evaluated += e;
  EXPECT_EQ(evaluated, 3u);
  std::printf("mujoco: %llu trials in %.2f s\n", static_cast<unsigned long long>(L.trials_run), L.seconds);
  vl::PatchLabels again;
  ASSERT_TRUE(vl::LabelPatch(s, c, &again).ok());
  ExpectSameResults(L, again);
}

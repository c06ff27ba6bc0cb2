#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "risk_frame_builder.hpp"
#include "voxtrav/runtime/postprocess/fusion.hpp"
#include "voxtrav/runtime/postprocess/islands.hpp"
#include "voxtrav/runtime/postprocess/postprocessor.hpp"
#include "voxtrav/runtime/postprocess/risk_frame.hpp"

namespace voxtrav::postprocess {
namespace {

postprocess::FusionConfig Fusion(double tau_s = 0.5, double max_weight = 4.0) {
  postprocess::FusionConfig c;
  c.time_constant_s = tau_s;
  c.max_weight = max_weight;
  c.max_age_s = 5.0;
  c.capacity = 4096;
  return c;
}

// --- temporal fusion ------------------------------------------------------------------------------

TEST(TemporalFusion, FirstSightPassesThroughThenTheFilterIsExact) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(), 1).ok());
  FrameBuilder a;
  a.Add(50, 40, 15, 0.8f);
  a.frame.pose_ns = 10 * kSec;
  f.Apply(&a.frame);
  EXPECT_FLOAT_EQ(a.frame.Risk(0, 0), 0.8f);
  EXPECT_EQ(f.last_stats().fresh, 1u);
  // 0.1 s later, new evidence 0.2: w = 1 * exp(-0.1 / 0.5); r = (w * 0.8 + 0.2) / (w + 1).
  FrameBuilder b;
  b.Add(50, 40, 15, 0.2f);
  b.frame.pose_ns = 10 * kSec + kSec / 10;
  f.Apply(&b.frame);
  const double w = std::exp(-0.2);
  EXPECT_NEAR(b.frame.Risk(0, 0), (w * 0.8 + 0.2) / (w + 1.0), 1e-6);
  EXPECT_EQ(f.last_stats().fused, 1u);
}

TEST(TemporalFusion, SteadyEvidenceIsCappedByMaxWeight) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(/*tau_s=*/1e6, /*max_weight=*/4.0), 1).ok());
  for (int k = 0; k < 20; ++k) {
    FrameBuilder fb;
    fb.Add(10, 10, 10, 0.0f);
    fb.frame.pose_ns = k;
    f.Apply(&fb.frame);
  }
  // The prior is capped at max_weight - 1 = 3 (tau huge: no decay): a sudden 1 moves the filter
  // to 1 / 4, the new frame's guaranteed share.
  FrameBuilder fb;
  fb.Add(10, 10, 10, 1.0f);
  fb.frame.pose_ns = 20;
  f.Apply(&fb.frame);
  EXPECT_NEAR(fb.frame.Risk(0, 0), 1.0 / 4.0, 1e-6);
}

TEST(TemporalFusion, MaxWeightOneMeansNoSmoothing) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(/*tau_s=*/1e6, /*max_weight=*/1.0), 1).ok());
  for (float r : {0.9f, 0.1f, 0.6f}) {
    FrameBuilder fb;
    fb.Add(3, 3, 3, r);
    fb.frame.pose_ns = 1;
    f.Apply(&fb.frame);
    EXPECT_FLOAT_EQ(fb.frame.Risk(0, 0), r);
  }
}

TEST(TemporalFusion, AVoxelListedTwiceInAFrameIsFilteredOnce) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(/*tau_s=*/1e6, /*max_weight=*/100.0), 1).ok());
  FrameBuilder a;
  a.Add(5, 5, 5, 0.0f);
  a.frame.pose_ns = 1;
  f.Apply(&a.frame);
  // Two cells sampling the same map voxel (same key), raw 1.0 and 0.0: one update with the first
  // (w = 1: (1 * 0 + 1) / 2), and the second reports that same value.
  FrameBuilder b;
  b.Add(5, 5, 5, 1.0f);
  b.Add(6, 5, 5, 0.0f);
  b.frame.keys[1] = b.frame.keys[0];
  b.frame.pose_ns = 2;
  f.Apply(&b.frame);
  EXPECT_FLOAT_EQ(b.frame.Risk(0, 0), 0.5f);
  EXPECT_FLOAT_EQ(b.frame.Risk(1, 0), 0.5f);
  EXPECT_EQ(f.last_stats().duplicates, 1u);
  EXPECT_EQ(f.last_stats().fused, 1u);
  // Next frame: the weight rose by one per frame (2), so raw 1.0 gives (2 * 0.5 + 1) / 3.
  FrameBuilder c;
  c.Add(5, 5, 5, 1.0f);
  c.frame.pose_ns = 3;
  f.Apply(&c.frame);
  EXPECT_NEAR(c.frame.Risk(0, 0), 2.0 / 3.0, 1e-6);
}

TEST(TemporalFusion, OldAndFutureEvidenceIsForgotten) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(), 2).ok());
  auto frame_at = [](std::int64_t t, float r) {
    FrameBuilder fb(2);
    fb.Add(1, 2, 3, r);
    fb.frame.pose_ns = t;
    return fb;
  };
  FrameBuilder a = frame_at(100 * kSec, 0.9f);
  f.Apply(&a.frame);
  // Older than max_age (5 s): raw value again.
  FrameBuilder b = frame_at(106 * kSec, 0.1f);
  f.Apply(&b.frame);
  EXPECT_FLOAT_EQ(b.frame.Risk(0, 0), 0.1f);
  EXPECT_FLOAT_EQ(b.frame.Risk(0, 1), 0.1f);
  // Time going back (a clock jump): raw value, never a blend with the "future".
  FrameBuilder c = frame_at(50 * kSec, 0.7f);
  f.Apply(&c.frame);
  EXPECT_FLOAT_EQ(c.frame.Risk(0, 0), 0.7f);
  // Reset forgets even fresh evidence.
  f.Reset();
  FrameBuilder d = frame_at(50 * kSec, 0.3f);
  f.Apply(&d.frame);
  EXPECT_FLOAT_EQ(d.frame.Risk(0, 0), 0.3f);
  EXPECT_EQ(f.last_stats().fresh, 1u);
}

TEST(TemporalFusion, AFullTablePassesVoxelsThroughAndCountsThem) {
  postprocess::FusionConfig cfg = Fusion();
  cfg.capacity = 1024;
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(cfg, 1).ok());
  FrameBuilder fb(1, 4096);
  for (int i = 0; i < 64; ++i) {
    for (int j = 0; j < 40; ++j) fb.Add(i, j, 0, 0.5f);  // 2560 distinct voxels > 1024 slots
  }
  fb.frame.pose_ns = kSec;
  f.Apply(&fb.frame);
  const FusionStats st = f.last_stats();
  EXPECT_EQ(st.fresh + st.overflow, 2560u);
  EXPECT_GE(st.overflow, 2560u - 1024u);
  for (std::int32_t n = 0; n < fb.frame.count; ++n) EXPECT_FLOAT_EQ(fb.frame.Risk(n, 0), 0.5f);
  // After max_age the stale entries are reused: a new frame finds room again.
  FrameBuilder later;
  later.Add(70, 70, 30, 0.25f);
  later.frame.pose_ns = 7 * kSec;
  f.Apply(&later.frame);
  EXPECT_EQ(f.last_stats().fresh, 1u);
  EXPECT_EQ(f.last_stats().overflow, 0u);
}

TEST(TemporalFusion, KeysBeyondThePackedRangePassThrough) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(), 1).ok());
  FrameBuilder fb;
  fb.Add(0, 0, 0, 0.4f);
  fb.frame.keys[0] = VoxelKey{1 << 21, 0, 0};
  f.Apply(&fb.frame);
  EXPECT_EQ(f.last_stats().overflow, 1u);
  EXPECT_FLOAT_EQ(fb.frame.Risk(0, 0), 0.4f);
}

TEST(TemporalFusion, ApplyDoesNotAllocate) {
  TemporalFusion f;
  ASSERT_TRUE(f.Plan(Fusion(), 4).ok());
  FrameBuilder fb(4, 8192);
  for (int i = 0; i < 80; ++i) {
    for (int j = 0; j < 80; ++j) fb.Add(i, j, 15, 0.1f);
  }
  test::AllocScope scope;
  for (int k = 0; k < 10; ++k) {
    fb.frame.pose_ns = k * kSec / 10;
    f.Apply(&fb.frame);
  }
  f.Reset();
  EXPECT_EQ(scope.allocations(), 0u);
}

// --- island removal -----------------------------------------------------------------------------------

postprocess::IslandConfig Islands() {
  postprocess::IslandConfig c;
  c.traversable_risk = 0.5;
  c.seed_radius_m = 0.6;
  c.seed_below_m = 1.2;
  return c;
}

// A floor (k = 15: z = 0.05 m) of 30 x 30 cells around the base, and a table: four risky legs and a
// safe-looking top (k = 22: z = 0.75 m) that touches the floor only through the legs.
FrameBuilder FloorAndTable(int channels = 1) {
  FrameBuilder fb(channels);
  for (int i = 25; i < 55; ++i) {
    for (int j = 25; j < 55; ++j) fb.Add(i, j, 15, 0.1f);
  }
  for (int k = 16; k < 22; ++k) {
    for (int leg : {0, 1, 2, 3}) fb.Add(48 + 5 * (leg % 2), 30 + 5 * (leg / 2), k, 0.9f);
  }
  for (int i = 48; i <= 53; ++i) {
    for (int j = 30; j <= 35; ++j) fb.Add(i, j, 22, 0.05f);
  }
  return fb;
}

TEST(IslandFilter, TabletopIsRemovedAndTheFloorUnderTheRobotKept) {
  IslandFilter isl;
  ASSERT_TRUE(isl.Plan(Islands(), 4096).ok());
  FrameBuilder fb = FloorAndTable();
  isl.Apply(&fb.frame);
  const IslandStats& st = isl.last_stats();
  EXPECT_FALSE(st.no_seed);
  EXPECT_GT(st.seeds, 0);
  EXPECT_EQ(st.removed, 36);
  EXPECT_EQ(st.connected, 900);
  for (int i = 48; i <= 53; ++i) {
    for (int j = 30; j <= 35; ++j) EXPECT_FLOAT_EQ(fb.frame.Risk(fb.Find(i, j, 22), 0), 1.0f);
  }
  EXPECT_FLOAT_EQ(fb.frame.Risk(fb.Find(26, 26, 15), 0), 0.1f);  // far corner of the floor
  EXPECT_FLOAT_EQ(fb.frame.Risk(fb.Find(48, 30, 18), 0), 0.9f);  // a leg, untouched
}

TEST(IslandFilter, DiagonalContactConnectsAndAStepUpStaysReachable) {
  IslandFilter isl;
  ASSERT_TRUE(isl.Plan(Islands(), 4096).ok());
  FrameBuilder fb = FloorAndTable();
  // A staircase to the tabletop: one safe voxel per level, touching the next only diagonally.
  for (int k = 16; k < 22; ++k) fb.Add(47 - (21 - k), 29 - (21 - k), k, 0.2f);
  isl.Apply(&fb.frame);
  EXPECT_EQ(isl.last_stats().removed, 0);
  EXPECT_FLOAT_EQ(fb.frame.Risk(fb.Find(50, 32, 22), 0), 0.05f);
}

TEST(IslandFilter, NoFootprintMeansNoChange) {
  IslandFilter isl;
  ASSERT_TRUE(isl.Plan(Islands(), 4096).ok());
  FrameBuilder fb;
  // Traversable voxels only far from the base (> 0.6 m): nothing to seed from.
  for (int i = 60; i < 70; ++i) fb.Add(i, 40, 15, 0.1f);
  isl.Apply(&fb.frame);
  EXPECT_TRUE(isl.last_stats().no_seed);
  EXPECT_EQ(isl.last_stats().removed, 0);
  for (std::int32_t n = 0; n < fb.frame.count; ++n) EXPECT_FLOAT_EQ(fb.frame.Risk(n, 0), 0.1f);
}

TEST(IslandFilter, UsesTheBestChannelAndRemovesEveryChannel) {
  IslandFilter isl;
  ASSERT_TRUE(isl.Plan(Islands(), 4096).ok());
  FrameBuilder fb = FloorAndTable(/*channels=*/3);
  // The floor is risky in two of three orientations but safe in one: still traversable.
  for (std::int32_t n = 0; n < fb.frame.count; ++n) {
    if (fb.frame.cells[n].z == 15) {
      fb.frame.Risk(n, 0) = 0.9f;
      fb.frame.Risk(n, 2) = 0.8f;
    }
  }
  isl.Apply(&fb.frame);
  EXPECT_EQ(isl.last_stats().connected, 900);
  const std::int32_t top = fb.Find(50, 32, 22);
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(fb.frame.Risk(top, c), 1.0f);
}

TEST(IslandFilter, ApplyDoesNotAllocateAndLeavesNoStateBehind) {
  IslandFilter isl;
  ASSERT_TRUE(isl.Plan(Islands(), 4096).ok());
  FrameBuilder first = FloorAndTable();
  FrameBuilder second = FloorAndTable();
  test::AllocScope scope;
  isl.Apply(&first.frame);
  isl.Apply(&second.frame);  // the dense index was cleared: same answer again
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(isl.last_stats().removed, 36);
}

// --- the Postprocessor ----------------------------------------------------------------------------

TEST(Postprocessor, RunsWhatIsEnabledAndRetunesWithoutReplanning) {
  FusionConfig fusion = Fusion();
  fusion.enabled = false;
  Postprocessor post;
  ASSERT_TRUE(post.Plan(fusion, Islands(), 1, 4096).ok());
  EXPECT_FALSE(post.fusion_planned());
  EXPECT_TRUE(post.islands_enabled());
  FrameBuilder fb = FloorAndTable();
  post.Apply(&fb.frame);
  EXPECT_EQ(post.island_stats().removed, 36);

  // Fusion was not planned: switching it on needs a restart, and nothing changes.
  fusion.enabled = true;
  IslandConfig islands = Islands();
  islands.enabled = false;
  EXPECT_EQ(post.Retune(fusion, islands).code(), StatusCode::kUnsupported);
  EXPECT_FALSE(post.fusion_enabled());
  EXPECT_TRUE(post.islands_enabled());
  fusion.enabled = false;
  ASSERT_TRUE(post.Retune(fusion, islands).ok());
  EXPECT_FALSE(post.islands_enabled());
  FrameBuilder untouched = FloorAndTable();
  FrameBuilder reference = FloorAndTable();
  {
    test::AllocScope scope;
    post.Apply(&untouched.frame);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  for (std::int32_t i = 0; i < reference.frame.count; ++i) {
    EXPECT_EQ(untouched.frame.Risk(i, 0), reference.frame.Risk(i, 0));
  }
}

}  // namespace
}  // namespace voxtrav::postprocess

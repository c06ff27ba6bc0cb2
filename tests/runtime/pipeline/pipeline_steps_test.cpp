// The stage threads' shared steps (runtime/src/pipeline/pipeline_steps.hpp): where a scan or a
// window stands against the consumer's resets (AdmitEpoch), and the bounded drain of an input ring
// (DrainBounded) against a producer that never stops.
#include "pipeline_steps.hpp"

#include <gtest/gtest.h>

#include <cstddef>

#include "voxtrav/dds/slot_ring.hpp"

namespace voxtrav::pipeline {
namespace {

// Finding: the infer thread checked for a reset at its safe point only, so a window the map thread
// cut after a reset posted in between was fused with the pre-reset history once. Such an item now
// makes its consumer apply the reset first; older items are dropped as before.
TEST(PipelineSteps, AnItemCutAfterAnUnappliedResetAppliesItFirst) {
  EXPECT_EQ(AdmitEpoch(0, 0), EpochAdmission::kCurrent);
  EXPECT_EQ(AdmitEpoch(3, 3), EpochAdmission::kCurrent);
  EXPECT_EQ(AdmitEpoch(1, 0), EpochAdmission::kAfterReset);
  EXPECT_EQ(AdmitEpoch(5, 3), EpochAdmission::kAfterReset);  // several resets at once
  EXPECT_EQ(AdmitEpoch(0, 1), EpochAdmission::kBeforeReset);
  EXPECT_EQ(AdmitEpoch(2, 3), EpochAdmission::kBeforeReset);
}

// Finding: the assemble thread drained each input ring with `while (Acquire())`, unbounded while a
// publisher kept up. One pass now takes at most the given number of samples.
TEST(PipelineSteps, DrainTakesAtMostItsBoundWhileTheProducerKeepsPublishing) {
  dds::SlotRing<int> ring(4);
  int next = 0;
  const auto publish = [&] {
    ring.write_slot() = next++;
    (void)ring.Publish();
  };
  for (int i = 0; i < 4; ++i) publish();
  int last = -1;
  // Every sample taken makes the producer publish another: a drain to empty would never end.
  const std::size_t taken = DrainBounded(ring, ring.capacity(), [&](int& v) {
    EXPECT_GT(v, last);  // oldest first
    last = v;
    publish();
  });
  EXPECT_EQ(taken, ring.capacity());
  // What arrived meanwhile is still there for the next pass.
  EXPECT_EQ(DrainBounded(ring, 100, [](int&) {}), 4u);
  EXPECT_EQ(DrainBounded(ring, 100, [](int&) {}), 0u);
}

}  // namespace
}  // namespace voxtrav::pipeline

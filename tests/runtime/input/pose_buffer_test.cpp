#include "voxtrav/runtime/input/pose_buffer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "alloc_counter.hpp"

namespace voxtrav::input {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Quaterniond Yaw(double angle) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
}

void Plan(PoseBuffer* b, std::size_t capacity) {
  const Status s = b->Plan(capacity);
  ASSERT_TRUE(s.ok()) << s.message();
}

bool Contains(const Status& s, const std::string& part) {
  return std::string(s.message()).find(part) != std::string::npos;
}

TEST(PoseBuffer, PlanValidatesCapacity) {
  PoseBuffer b;
  EXPECT_EQ(b.Plan(0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.Plan(PoseBuffer::kMaxCapacity + 1).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(b.Plan(16).ok());
  EXPECT_EQ(b.capacity(), 16u);
  EXPECT_TRUE(b.empty());
}

TEST(PoseBuffer, InsertBeforePlanIsRejected) {
  PoseBuffer b;
  EXPECT_EQ(b.Insert(1, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(b.counters().rejected_not_planned.load(), 1u);
}

TEST(PoseBuffer, QueryOnEmptyIsOutOfRange) {
  PoseBuffer b;
  Plan(&b, 4);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Status s = b.Query(123, &T);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(Contains(s, "123")) << s.message();
  EXPECT_TRUE(Contains(s, "empty")) << s.message();
  EXPECT_EQ(b.counters().query_out_of_range.load(), 1u);
}

TEST(PoseBuffer, ExactAtSamples) {
  PoseBuffer b;
  Plan(&b, 8);
  ASSERT_TRUE(b.Insert(1000, Eigen::Vector3d(1, 2, 3), Yaw(0.3)).ok());
  ASSERT_TRUE(b.Insert(2000, Eigen::Vector3d(4, 5, 6), Yaw(-1.0)).ok());
  ASSERT_TRUE(b.Insert(5000, Eigen::Vector3d(-1, 0, 9), Yaw(2.0)).ok());
  const std::int64_t times[3] = {1000, 2000, 5000};
  const Eigen::Vector3d positions[3] = {{1, 2, 3}, {4, 5, 6}, {-1, 0, 9}};
  const double yaws[3] = {0.3, -1.0, 2.0};
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d T;
    ASSERT_TRUE(b.Query(times[i], &T).ok());
    EXPECT_TRUE(T.translation().isApprox(positions[i], 1e-12)) << i;
    EXPECT_TRUE(T.linear().isApprox(Yaw(yaws[i]).toRotationMatrix(), 1e-12)) << i;
  }
  EXPECT_EQ(b.oldest_ns(), 1000);
  EXPECT_EQ(b.newest_ns(), 5000);
}

TEST(PoseBuffer, InterpolatesPositionLinearlyAndRotationBySlerp) {
  PoseBuffer b;
  Plan(&b, 8);
  ASSERT_TRUE(b.Insert(1'000'000'000, Eigen::Vector3d(0, 0, 0), Yaw(0.0)).ok());
  ASSERT_TRUE(b.Insert(2'000'000'000, Eigen::Vector3d(2, -4, 1), Yaw(kPi / 2)).ok());

  Eigen::Isometry3d T;
  ASSERT_TRUE(b.Query(1'500'000'000, &T).ok());
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(1, -2, 0.5), 1e-12));
  const Eigen::AngleAxisd mid(T.rotation());
  EXPECT_NEAR(mid.angle(), kPi / 4, 1e-12);
  EXPECT_NEAR(std::abs(mid.axis().z()), 1.0, 1e-12);
  EXPECT_TRUE(T.linear().isApprox(Yaw(kPi / 4).toRotationMatrix(), 1e-12));

  ASSERT_TRUE(b.Query(1'250'000'000, &T).ok());
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0.5, -1, 0.25), 1e-12));
  EXPECT_TRUE(T.linear().isApprox(Yaw(kPi / 8).toRotationMatrix(), 1e-12));
  // The result is a rigid transform: T maps base points into the world frame.
  const Eigen::Vector3d p_world = T * Eigen::Vector3d(1, 0, 0);
  EXPECT_TRUE(p_world.isApprox(Eigen::Vector3d(0.5 + std::cos(kPi / 8), -1 + std::sin(kPi / 8), 0.25),
                               1e-12));
}

TEST(PoseBuffer, SlerpTakesTheShortestArc) {
  PoseBuffer b;
  Plan(&b, 4);
  const Eigen::Quaterniond q1 = Yaw(kPi / 2);
  const Eigen::Quaterniond q1_negated(-q1.w(), -q1.x(), -q1.y(), -q1.z());  // same rotation
  ASSERT_TRUE(b.Insert(0, Eigen::Vector3d::Zero(), Yaw(0.0)).ok());
  ASSERT_TRUE(b.Insert(100, Eigen::Vector3d::Zero(), q1_negated).ok());
  Eigen::Isometry3d T;
  ASSERT_TRUE(b.Query(50, &T).ok());
  EXPECT_TRUE(T.linear().isApprox(Yaw(kPi / 4).toRotationMatrix(), 1e-12));
}

TEST(PoseBuffer, OutsideSpanIsOutOfRangeWithSpanInMessage) {
  PoseBuffer b;
  Plan(&b, 4);
  ASSERT_TRUE(b.Insert(1000, Eigen::Vector3d::Zero(), Yaw(0)).ok());
  ASSERT_TRUE(b.Insert(3000, Eigen::Vector3d::Ones(), Yaw(0)).ok());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(7, 7, 7);
  for (const std::int64_t t : {std::int64_t{999}, std::int64_t{3001}}) {
    const Status s = b.Query(t, &T);
    EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
    EXPECT_TRUE(Contains(s, std::to_string(t))) << s.message();
    EXPECT_TRUE(Contains(s, "[1000, 3000]")) << s.message();
  }
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(7, 7, 7)));  // untouched on error
  EXPECT_EQ(b.counters().query_out_of_range.load(), 2u);
}

TEST(PoseBuffer, OutOfOrderIsRejectedAndEqualTimeReplaces) {
  PoseBuffer b;
  Plan(&b, 4);
  ASSERT_TRUE(b.Insert(1000, Eigen::Vector3d(1, 0, 0), Yaw(0)).ok());
  ASSERT_TRUE(b.Insert(2000, Eigen::Vector3d(2, 0, 0), Yaw(0)).ok());
  const Status s = b.Insert(1500, Eigen::Vector3d(9, 9, 9), Yaw(0));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(s, "out of order")) << s.message();
  EXPECT_EQ(b.counters().rejected_out_of_order.load(), 1u);
  EXPECT_EQ(b.size(), 2u);

  ASSERT_TRUE(b.Insert(2000, Eigen::Vector3d(5, 0, 0), Yaw(1.0)).ok());
  EXPECT_EQ(b.size(), 2u);
  EXPECT_EQ(b.counters().replaced.load(), 1u);
  Eigen::Isometry3d T;
  ASSERT_TRUE(b.Query(2000, &T).ok());
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(5, 0, 0)));
  EXPECT_TRUE(T.linear().isApprox(Yaw(1.0).toRotationMatrix(), 1e-12));
}

TEST(PoseBuffer, RejectsNonFiniteAndZeroQuaternionAndNormalises) {
  PoseBuffer b;
  Plan(&b, 4);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(b.Insert(1, Eigen::Vector3d(nan, 0, 0), Yaw(0)).ok());
  EXPECT_FALSE(b.Insert(1, Eigen::Vector3d(0, inf, 0), Yaw(0)).ok());
  EXPECT_FALSE(b.Insert(1, Eigen::Vector3d::Zero(), Eigen::Quaterniond(nan, 0, 0, 1)).ok());
  EXPECT_EQ(b.counters().rejected_non_finite.load(), 3u);
  const Status zero = b.Insert(1, Eigen::Vector3d::Zero(), Eigen::Quaterniond(0, 0, 0, 0));
  EXPECT_EQ(zero.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(zero, "zero orientation")) << zero.message();
  EXPECT_EQ(b.counters().rejected_zero_quaternion.load(), 1u);
  EXPECT_TRUE(b.empty());

  const Eigen::Quaterniond q = Yaw(0.7);
  ASSERT_TRUE(b.Insert(5, Eigen::Vector3d::Zero(), Eigen::Quaterniond(3 * q.coeffs())).ok());
  EXPECT_NEAR(b.At(0).orientation.norm(), 1.0, 1e-15);
  EXPECT_TRUE(b.At(0).orientation.coeffs().isApprox(q.coeffs(), 1e-15));
}

TEST(PoseBuffer, CapacityWrapKeepsTheNewest) {
  PoseBuffer b;
  Plan(&b, 4);
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(b.Insert(i * 100, Eigen::Vector3d(i, 0, 0), Yaw(0.1 * i)).ok());
  }
  EXPECT_EQ(b.size(), 4u);
  EXPECT_EQ(b.oldest_ns(), 600);
  EXPECT_EQ(b.newest_ns(), 900);
  EXPECT_EQ(b.counters().evicted.load(), 6u);
  EXPECT_EQ(b.counters().inserted.load(), 10u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(b.At(i).t_ns, static_cast<std::int64_t>(600 + 100 * i));
  Eigen::Isometry3d T;
  EXPECT_EQ(b.Query(599, &T).code(), StatusCode::kOutOfRange);
  // Interpolation across the ring's physical wrap point (samples 7 and 8 sit at the end and start).
  for (const std::int64_t t : {std::int64_t{650}, std::int64_t{750}, std::int64_t{850}}) {
    ASSERT_TRUE(b.Query(t, &T).ok()) << t;
    EXPECT_NEAR(T.translation().x(), t / 100.0, 1e-12) << t;
    EXPECT_TRUE(T.linear().isApprox(Yaw(0.001 * t).toRotationMatrix(), 1e-12)) << t;
  }
  b.Clear();
  EXPECT_TRUE(b.empty());
  EXPECT_TRUE(b.Insert(1, Eigen::Vector3d::Zero(), Yaw(0)).ok());  // older than before: fine after Clear
}

TEST(PoseBuffer, ExtremeTimesInterpolateWithoutOverflow) {
  PoseBuffer b;
  Plan(&b, 2);
  const std::int64_t lo = std::numeric_limits<std::int64_t>::min();
  const std::int64_t hi = std::numeric_limits<std::int64_t>::max();
  ASSERT_TRUE(b.Insert(lo, Eigen::Vector3d(0, 0, 0), Yaw(0)).ok());
  ASSERT_TRUE(b.Insert(hi, Eigen::Vector3d(2, 0, 0), Yaw(0)).ok());
  Eigen::Isometry3d T;
  ASSERT_TRUE(b.Query(0, &T).ok());
  EXPECT_NEAR(T.translation().x(), 1.0, 1e-9);
}

TEST(PoseBuffer, InsertAndQueryDoNotAllocate) {
  PoseBuffer b;
  Plan(&b, 64);
  std::uint64_t allocations = 0;
  bool all_ok = true;
  {
    test::AllocScope scope;
    for (int i = 0; i < 200; ++i) {
      all_ok &= b.Insert(i * 10, Eigen::Vector3d(i, 1, 2), Yaw(0.01 * i)).ok();
    }
    Eigen::Isometry3d T;
    for (int i = 1400; i < 1990; ++i) all_ok &= b.Query(i, &T).ok();
    all_ok &= !b.Query(0, &T).ok();                                             // error path
    all_ok &= !b.Insert(0, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()).ok();
    allocations = scope.allocations();
  }
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(allocations, 0u);
}

TEST(PoseBuffer, QueryAcrossAGapIsRefusedAndCounted) {
  PoseBuffer b;
  Plan(&b, 16);
  b.SetLimits(/*max_gap_ns=*/250, /*clock_jump_ns=*/0);
  for (std::int64_t t : {0, 100, 200, 1000, 1100}) {
    ASSERT_TRUE(b.Insert(t, Eigen::Vector3d(t * 1e-3, 0, 0), Yaw(0)).ok());
  }
  Eigen::Isometry3d T;
  EXPECT_TRUE(b.Query(150, &T).ok());
  EXPECT_NEAR(T.translation().x(), 0.15, 1e-12);
  const Status s = b.Query(600, &T);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_TRUE(Contains(s, "gap")) << s.message();
  EXPECT_EQ(b.counters().query_in_gap.load(), 1u);
  // The samples bounding the gap are still exact, and the stream after it interpolates.
  EXPECT_TRUE(b.Query(200, &T).ok());
  EXPECT_TRUE(b.Query(1000, &T).ok());
  EXPECT_TRUE(b.Query(1050, &T).ok());
  EXPECT_NEAR(T.translation().x(), 1.05, 1e-12);
  // Without the limit the same query interpolates across the gap.
  b.SetLimits(0, 0);
  EXPECT_TRUE(b.Query(600, &T).ok());
}

// TryQuery / TryQuerySample (the Run path's per-point queries): Query's poses bit for bit, the
// same counters, the failure's kind instead of a formatted reason.
TEST(PoseBuffer, TryQueryIsQueryWithoutTheReasonText) {
  PoseBuffer b;
  Plan(&b, 16);
  Eigen::Isometry3d T;
  EXPECT_EQ(b.TryQuery(5, &T), PoseQuery::kOutOfRange);  // empty
  b.SetLimits(/*max_gap_ns=*/250, /*clock_jump_ns=*/0);
  for (std::int64_t t : {0, 100, 200, 1000, 1100}) {
    ASSERT_TRUE(b.Insert(t, Eigen::Vector3d(t * 1e-3, 0, 0), Yaw(t * 1e-3)).ok());
  }
  for (std::int64_t t : {0, 37, 100, 150, 1000, 1077, 1100}) {
    Eigen::Isometry3d a, tried;
    ASSERT_TRUE(b.Query(t, &a).ok());
    ASSERT_EQ(b.TryQuery(t, &tried), PoseQuery::kOk);
    EXPECT_EQ(tried.matrix(), a.matrix()) << t;
  }
  Eigen::Isometry3d untouched = Eigen::Isometry3d::Identity();
  untouched.translation() = Eigen::Vector3d(7, 7, 7);
  T = untouched;
  EXPECT_EQ(b.TryQuery(600, &T), PoseQuery::kInGap);
  EXPECT_EQ(b.TryQuery(-1, &T), PoseQuery::kOutOfRange);
  EXPECT_EQ(b.TryQuery(1101, &T), PoseQuery::kOutOfRange);
  EXPECT_EQ(T.matrix(), untouched.matrix());
  EXPECT_EQ(b.counters().query_in_gap.load(), 1u);
  EXPECT_EQ(b.counters().query_out_of_range.load(), 3u);
  // The Status form counts once per query too, and keeps the gap's bounds in its reason.
  const Status s = b.Query(600, &T);
  EXPECT_TRUE(Contains(s, "[200, 1000]")) << s.message();
  EXPECT_EQ(b.counters().query_in_gap.load(), 2u);
}

TEST(PoseBuffer, ClockJumpBackClearsTheHistoryButReorderingIsStillRejected) {
  PoseBuffer b;
  Plan(&b, 16);
  b.SetLimits(0, /*clock_jump_ns=*/1000);
  for (std::int64_t t : {5000, 5100, 5200}) {
    ASSERT_TRUE(b.Insert(t, Eigen::Vector3d::Zero(), Yaw(0)).ok());
  }
  // 500 ns back: reordering, rejected.
  EXPECT_FALSE(b.Insert(4700, Eigen::Vector3d::Zero(), Yaw(0)).ok());
  EXPECT_EQ(b.counters().rejected_out_of_order.load(), 1u);
  EXPECT_EQ(b.size(), 3u);
  // One stale message far in the past is rejected and the history kept.
  EXPECT_FALSE(b.Insert(10, Eigen::Vector3d::Zero(), Yaw(0)).ok());
  EXPECT_EQ(b.counters().clock_jumps.load(), 0u);
  ASSERT_TRUE(b.Insert(5300, Eigen::Vector3d::Zero(), Yaw(0)).ok());
  EXPECT_EQ(b.size(), 4u);
  // 5300 -> 100, 200: a jump, confirmed by the second sample on the new clock. The history
  // restarts with both.
  EXPECT_FALSE(b.Insert(100, Eigen::Vector3d(1, 2, 3), Yaw(0)).ok());
  {
    test::AllocScope scope;
    EXPECT_TRUE(b.Insert(200, Eigen::Vector3d(2, 2, 3), Yaw(0)).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(b.counters().clock_jumps.load(), 1u);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b.oldest_ns(), 100);
  Eigen::Isometry3d T;
  ASSERT_TRUE(b.Query(150, &T).ok());
  EXPECT_NEAR(T.translation().x(), 1.5, 1e-12);
  EXPECT_FALSE(b.Query(5100, &T).ok());
}

}  // namespace
}  // namespace voxtrav::input

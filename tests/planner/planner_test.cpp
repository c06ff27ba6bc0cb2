// planner::Planner on synthetic risk maps (built as voxtrav_msgs/RiskMap and decoded by the client,
// so the planner sees exactly what it sees at run time): a straight corridor, a wall forcing a
// detour, the lambda at which a short risky route and a long safe route swap, unreachable and
// untraversable goals, start selection below the base, no allocation in Run, and nav_msgs/Path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "alloc_counter.hpp"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/planner/path_message.hpp"
#include "voxtrav/planner/planner.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::planner {
namespace {

using client::RiskMap;
using client::VoxelIndex;

constexpr float kRes = 0.1f;

// Voxels by map index with a risk byte (risk = byte / 255). origin = 0, so index = voxel offset.
class MapBuilder {
 public:
  MapBuilder& Set(int x, int y, int z, std::uint8_t risk) {
    voxels_[{x, y, z}] = risk;
    return *this;
  }
  // The plane z = 0 over [x0, x1] x [y0, y1] with one risk.
  MapBuilder& Plane(int x0, int x1, int y0, int y1, std::uint8_t risk) {
    for (int x = x0; x <= x1; ++x) {
      for (int y = y0; y <= y1; ++y) Set(x, y, 0, risk);
    }
    return *this;
  }
  MapBuilder& Base(float x, float y, float z, float yaw) {
    base_[0] = x;
    base_[1] = y;
    base_[2] = z;
    base_[3] = yaw;
    has_base_ = true;
    return *this;
  }
  void Build(RiskMap* map) const {
    voxtrav_msgs::msg::RiskMap m;
    m.stamp().sec(1700000123);
    m.stamp().nanosec(456);
    m.frame_id("odom");
    m.resolution_m(kRes);
    const float nan = std::nanf("");
    m.base_x(has_base_ ? base_[0] : nan);
    m.base_y(has_base_ ? base_[1] : nan);
    m.base_z(has_base_ ? base_[2] : nan);
    m.base_yaw(has_base_ ? base_[3] : nan);
    m.channel_count(1);
    m.channel_names().push_back("risk");
    for (const auto& [k, r] : voxels_) {
      voxtrav_msgs::msg::RiskVoxel v;
      v.x(static_cast<std::int16_t>(std::get<0>(k)));
      v.y(static_cast<std::int16_t>(std::get<1>(k)));
      v.z(static_cast<std::int16_t>(std::get<2>(k)));
      m.voxels().push_back(v);
      m.risk().push_back(r);
    }
    ASSERT_TRUE(map->Plan(std::max<std::size_t>(1, voxels_.size()), 1).ok());
    const Status s = client::DecodeRiskMap(m, map);
    ASSERT_TRUE(s.ok()) << s.message();
  }

 private:
  std::map<std::tuple<int, int, int>, std::uint8_t> voxels_;
  float base_[4] = {};
  bool has_base_ = false;
};

Eigen::Vector3f Centre(int x, int y, int z) {
  return {(x + 0.5f) * kRes, (y + 0.5f) * kRes, (z + 0.5f) * kRes};
}

double Risk(std::uint8_t b) { return static_cast<double>(static_cast<float>(b) / 255.0f); }

// Recomputes a path's cost from its waypoints: sum of |step| + lambda * risk entered.
double PathCost(const std::vector<Waypoint>& w, double lambda) {
  double cost = 0.0;
  for (std::size_t k = 1; k < w.size(); ++k) {
    cost += static_cast<double>((w[k].position - w[k - 1].position).norm()) +
            lambda * static_cast<double>(w[k].min_risk);
  }
  return cost;
}

TEST(Planner, StraightCorridorGivesTheStraightPathAndItsCost) {
  // A 3-wide corridor along x; the centre row has varying risk, the side rows more (so any
  // deviation is longer and riskier).
  MapBuilder b;
  b.Plane(0, 20, -1, 1, 115);
  double risk_sum = 0.0;
  for (int x = 0; x <= 20; ++x) {
    const auto r = static_cast<std::uint8_t>((x * 37) % 110);
    b.Set(x, 0, 0, r);
    if (x > 0) risk_sum += Risk(r);
  }
  RiskMap map;
  b.Build(&map);
  Planner planner;
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  PlanStats stats;
  PlanError error = PlanError::kNotPlanned;
  const Status s = planner.Run(map, Centre(0, 0, 0), Centre(20, 0, 0), &stats, &error);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(error, PlanError::kNone);
  const auto& w = planner.waypoints();
  ASSERT_EQ(w.size(), 21u);
  for (int x = 0; x <= 20; ++x) {
    EXPECT_EQ(w[x].index, (VoxelIndex{x, 0, 0})) << x;
    EXPECT_LT((w[x].position - Centre(x, 0, 0)).norm(), 1e-6f);
  }
  const double res = static_cast<double>(kRes);
  EXPECT_NEAR(stats.length_m, 20 * res, 1e-9);
  EXPECT_NEAR(stats.cost, 20 * res + 0.1 * risk_sum, 1e-9);
  EXPECT_NEAR(w.back().cost, stats.cost, 1e-12);
  EXPECT_NEAR(PathCost(w, 0.1), stats.cost, 1e-5);
  EXPECT_EQ(stats.start_voxel, map.Find({0, 0, 0}));
  EXPECT_EQ(stats.goal_voxel, map.Find({20, 0, 0}));
  EXPECT_EQ(stats.traversable, map.size());
  EXPECT_GT(stats.expanded, 20u);
  EXPECT_LE(stats.expanded, map.size());
}

TEST(Planner, WallOfRiskyVoxelsForcesADetourThroughTheGap) {
  // Plane x 0..20, y -10..10; wall at x = 10 (risk 0.9) except the gap y = 8..10.
  MapBuilder b;
  b.Plane(0, 20, -10, 10, 0);
  for (int y = -10; y <= 7; ++y) b.Set(10, y, 0, 230);
  RiskMap map;
  b.Build(&map);
  Planner planner;
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  PlanStats stats;
  const Status s = planner.Run(map, Centre(0, 0, 0), Centre(20, 0, 0), &stats);
  ASSERT_TRUE(s.ok()) << s.message();
  bool through_gap = false;
  for (const Waypoint& w : planner.waypoints()) {
    EXPECT_LT(w.min_risk, 0.5f) << "path enters a wall voxel at y=" << w.index.y;
    if (w.index.x == 10) through_gap = w.index.y >= 8;
  }
  EXPECT_TRUE(through_gap);
  // Shortest detour on the 26-grid: 8 diagonal steps up to y = 8, 2 straight, 8 diagonal down, 2 straight.
  const double res = static_cast<double>(kRes);
  EXPECT_NEAR(stats.length_m, (16 * std::sqrt(2.0) + 4) * res, 1e-6);
  EXPECT_NEAR(stats.cost, stats.length_m, 1e-9);  // all entered voxels have risk 0

  // Without the wall the path is straight.
  MapBuilder open;
  open.Plane(0, 20, -10, 10, 0);
  RiskMap open_map;
  open.Build(&open_map);
  ASSERT_TRUE(planner.Run(open_map, Centre(0, 0, 0), Centre(20, 0, 0), &stats).ok());
  EXPECT_NEAR(stats.length_m, 20 * res, 1e-9);
}

// Two routes from S = (0,0) to G = (10,0), with no shortcut between them:
//   A (short, risky): (1..9, 0), risk rA each, length 10 voxels;
//   B (long, safe):   (-1,1), (0..10, 2), (11,1), risk 0, length 10 + 4 sqrt(2) voxels.
// cost A = 10 r + lambda * 9 rA, cost B = (10 + 4 sqrt 2) r: they swap at
//   lambda* = 4 sqrt(2) r / (9 rA).
void BuildTwoRoutes(RiskMap* map, std::uint8_t risk_a) {
  MapBuilder b;
  b.Set(0, 0, 0, 0).Set(10, 0, 0, 0);
  for (int x = 1; x <= 9; ++x) b.Set(x, 0, 0, risk_a);
  b.Set(-1, 1, 0, 0).Set(11, 1, 0, 0);
  for (int x = 0; x <= 10; ++x) b.Set(x, 2, 0, 0);
  b.Build(map);
}

bool TookShortRoute(const std::vector<Waypoint>& w) {
  for (const Waypoint& p : w) {
    if (p.index.y != 0) return false;
  }
  return true;
}

TEST(Planner, LambdaSwapsTheShortRiskyAndTheLongSafeRouteAtTheComputedValue) {
  const std::uint8_t risk_a = 102;  // 0.4
  RiskMap map;
  BuildTwoRoutes(&map, risk_a);
  const double res = static_cast<double>(kRes);
  const double ra = Risk(risk_a);
  const double lambda_star = 4.0 * std::sqrt(2.0) * res / (9.0 * ra);
  ASSERT_NEAR(lambda_star, 0.157, 0.001);
  for (const double f : {0.0, 0.5, 0.99, 1.01, 2.0}) {
    PlannerConfig config;
    config.lambda = f * lambda_star;
    config.goal_radius_m = 0.05f;
    config.start_radius_m = 0.05f;
    Planner planner;
    ASSERT_TRUE(planner.Plan(map.size(), config).ok());
    PlanStats stats;
    const Status s = planner.Run(map, Centre(0, 0, 0), Centre(10, 0, 0), &stats);
    ASSERT_TRUE(s.ok()) << s.message();
    const bool short_route = TookShortRoute(planner.waypoints());
    EXPECT_EQ(short_route, f < 1.0) << "lambda " << config.lambda << " (lambda* " << lambda_star << ")";
    const double expected = short_route ? 10 * res + config.lambda * 9 * ra
                                        : (10 + 4 * std::sqrt(2.0)) * res;
    EXPECT_NEAR(stats.cost, expected, 1e-6) << config.lambda;
    EXPECT_NEAR(PathCost(planner.waypoints(), config.lambda), stats.cost, 1e-5);
    EXPECT_NEAR(stats.length_m, short_route ? 10 * res : (10 + 4 * std::sqrt(2.0)) * res, 1e-6);
  }
}

TEST(Planner, UnreachableGoalIsNoPath) {
  // Two islands separated by a full risky wall.
  MapBuilder b;
  b.Plane(0, 20, -3, 3, 0);
  for (int y = -3; y <= 3; ++y) b.Set(10, y, 0, 255);
  RiskMap map;
  b.Build(&map);
  Planner planner;
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  PlanStats stats;
  PlanError error{};
  const Status s = planner.Run(map, Centre(0, 0, 0), Centre(20, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kNoPath);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("no path from voxel (0, 0, 0) to voxel (20, 0, 0)"),
            std::string::npos)
      << s.message();
  EXPECT_TRUE(planner.waypoints().empty());
  EXPECT_EQ(stats.expanded, 10u * 7u);  // exactly the start's island
}

TEST(Planner, StartAndGoalErrorsSayWhy) {
  MapBuilder b;
  b.Plane(0, 10, 0, 0, 0);
  b.Plane(20, 22, 0, 0, 200);  // risky island
  RiskMap map;
  b.Build(&map);
  Planner planner;
  PlannerConfig config;
  config.goal_radius_m = 0.25f;
  config.start_radius_m = 0.25f;
  ASSERT_TRUE(planner.Plan(map.size(), config).ok());
  PlanStats stats;
  PlanError error{};
  Status s = planner.Run(map, Centre(0, 0, 0), Centre(21, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kGoalNotTraversable) << s.message();
  EXPECT_NE(std::string(s.message()).find("goal not traversable: all 3 voxels within 0.25 m"),
            std::string::npos)
      << s.message();
  s = planner.Run(map, Centre(0, 0, 0), Centre(50, 50, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kGoalNotFound) << s.message();
  s = planner.Run(map, Centre(21, 0, 0), Centre(0, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kStartNotTraversable) << s.message();
  s = planner.Run(map, Centre(-30, 0, 0), Centre(0, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kStartNotFound) << s.message();
  s = planner.Run(map, Eigen::Vector3f(std::nanf(""), 0, 0), Centre(0, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kInvalidPoint) << s.message();
  s = planner.RunFromBase(map, Centre(5, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kNoBasePose) << s.message();
  // The goal snaps to the nearest traversable voxel within the radius.
  s = planner.Run(map, Centre(0, 0, 0), Centre(10, 0, 0) + Eigen::Vector3f(0.12f, 0, 0.1f), &stats,
                  &error);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(planner.waypoints().back().index, (VoxelIndex{10, 0, 0}));

  Planner unplanned;
  EXPECT_EQ(unplanned.Run(map, Centre(0, 0, 0), Centre(1, 0, 0), &stats, &error).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(error, PlanError::kNotPlanned);
  Planner small;
  ASSERT_TRUE(small.Plan(3).ok());
  EXPECT_EQ(small.Run(map, Centre(0, 0, 0), Centre(1, 0, 0), &stats, &error).code(),
            StatusCode::kBudgetExceeded);
  EXPECT_EQ(error, PlanError::kOverBudget);
}

TEST(Planner, StartsOnTheGroundBelowTheBase) {
  // Ground at z = 0 with a risky voxel right under the base, a floor 1.2 m lower, and a table top
  // above the base (never a start).
  MapBuilder b;
  b.Plane(0, 10, 0, 10, 0);
  for (int x = 0; x <= 10; ++x) {
    for (int y = 0; y <= 10; ++y) b.Set(x, y, -12, 0);
  }
  b.Set(5, 5, 0, 255);
  b.Set(5, 5, 10, 0);
  b.Base(0.55f, 0.55f, 0.6f, 0.0f);  // over column (5, 5), 0.55 m above the ground's centre
  RiskMap map;
  b.Build(&map);
  Planner planner;  // base_drop_m 1.5: the floor at z = -1.15 m is out of reach
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  std::size_t candidates = 0;
  const std::ptrdiff_t s = planner.GroundBelowBase(map, &candidates);
  ASSERT_GE(s, 0);
  const VoxelIndex k = map.index(static_cast<std::size_t>(s));
  // The risky voxel is skipped: one of its four edge neighbours on the ground.
  EXPECT_EQ(k.z, 0);
  EXPECT_EQ(std::abs(k.x - 5) + std::abs(k.y - 5), 1) << k.x << "," << k.y;
  EXPECT_GT(candidates, 1u);

  // With the voxel under the base safe and the lower floor within reach, both lie straight below;
  // the tie goes to the highest (the ground under the feet).
  MapBuilder b2 = b;
  b2.Set(5, 5, 0, 0);
  RiskMap map2;
  b2.Build(&map2);
  PlannerConfig deep;
  deep.base_drop_m = 2.0f;
  Planner planner2;
  ASSERT_TRUE(planner2.Plan(map2.size(), deep).ok());
  const std::ptrdiff_t s2 = planner2.GroundBelowBase(map2);
  ASSERT_GE(s2, 0);
  EXPECT_EQ(map2.index(static_cast<std::size_t>(s2)), (VoxelIndex{5, 5, 0}));
  PlanStats stats;
  const Status st = planner2.RunFromBase(map2, Centre(10, 5, 0), &stats);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(planner2.waypoints().front().index, (VoxelIndex{5, 5, 0}));
  EXPECT_EQ(planner2.waypoints().back().index, (VoxelIndex{10, 5, 0}));
  EXPECT_NEAR(stats.length_m, 5 * static_cast<double>(kRes), 1e-9);

  // A base with nothing below it within the radius.
  MapBuilder far;
  far.Plane(0, 3, 0, 3, 0).Base(5.0f, 5.0f, 0.6f, 0.0f);
  RiskMap far_map;
  far.Build(&far_map);
  PlanError error{};
  const Status sf = planner2.RunFromBase(far_map, Centre(0, 0, 0), &stats, &error);
  EXPECT_EQ(error, PlanError::kStartNotFound);
  EXPECT_NE(std::string(sf.message()).find("below/around the base"), std::string::npos) << sf.message();
}

TEST(Planner, RunNeverAllocates) {
  MapBuilder b;
  b.Plane(0, 40, -20, 20, 20);
  for (int y = -20; y <= 15; ++y) b.Set(20, y, 0, 240);
  RiskMap map;
  b.Build(&map);
  Planner planner;
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  PlanStats stats;
  Status ok_status;
  Status fail_status;
  std::size_t waypoints = 0;
  {
    voxtrav::test::AllocScope scope;
    for (int i = 0; i < 3; ++i) {
      ok_status = planner.Run(map, Centre(0, 0, 0), Centre(40, 0, 0), &stats);
      waypoints = planner.waypoints().size();
      fail_status = planner.Run(map, Centre(0, 0, 0), Centre(400, 0, 0), &stats);
    }
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_TRUE(ok_status.ok()) << ok_status.message();
  EXPECT_GT(waypoints, 40u);
  EXPECT_EQ(fail_status.code(), StatusCode::kNotFound);
}

TEST(Planner, PlanRejectsBadConfigurations) {
  Planner planner;
  PlannerConfig c;
  c.risk_threshold = 0.0f;
  EXPECT_EQ(planner.Plan(10, c).code(), StatusCode::kInvalidArgument);
  c = PlannerConfig{};
  c.lambda = -1.0;
  EXPECT_EQ(planner.Plan(10, c).code(), StatusCode::kInvalidArgument);
  c = PlannerConfig{};
  c.goal_radius_m = 0.0f;
  EXPECT_EQ(planner.Plan(10, c).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(planner.Plan(0).code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(planner.planned());
  EXPECT_TRUE(planner.Plan(10).ok());
}

Waypoint At(const RiskMap& map, int x, int y, int z) {
  Waypoint w;
  w.index = {x, y, z};
  w.voxel = static_cast<std::int32_t>(map.Find(w.index));
  w.position = map.position(static_cast<std::size_t>(w.voxel));
  return w;
}

TEST(PathMessage, FillsFrameStampPositionsAndHeading) {
  // An L: +x for 3 voxels, +y for 2, then a purely vertical step (keeps the heading).
  MapBuilder b;
  for (int x = 0; x <= 3; ++x) b.Set(x, 0, 0, 0);
  b.Set(3, 1, 0, 0).Set(3, 2, 0, 0).Set(3, 2, 1, 0);
  RiskMap map;
  b.Build(&map);
  const std::vector<Waypoint> w = {At(map, 0, 0, 0), At(map, 1, 0, 0), At(map, 2, 0, 0),
                                   At(map, 3, 0, 0), At(map, 3, 1, 0), At(map, 3, 2, 0),
                                   At(map, 3, 2, 1)};
  nav_msgs::msg::Path path;
  PlanPathMessage(64, &path);
  {
    voxtrav::test::AllocScope scope;
    FillPath(map, w, &path);
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(path.header().frame_id(), "odom");
  EXPECT_EQ(path.header().stamp().sec(), 1700000123);
  EXPECT_EQ(path.header().stamp().nanosec(), 456u);
  ASSERT_EQ(path.poses().size(), 7u);
  const double expected_yaw[7] = {0, 0, 0, M_PI / 2, M_PI / 2, M_PI / 2, M_PI / 2};
  for (std::size_t k = 0; k < 7; ++k) {
    const auto& pose = path.poses()[k];
    EXPECT_EQ(pose.header().frame_id(), "odom");
    EXPECT_EQ(pose.header().stamp().sec(), 1700000123);
    EXPECT_DOUBLE_EQ(pose.pose().position().x(), w[k].position.x());
    EXPECT_DOUBLE_EQ(pose.pose().position().y(), w[k].position.y());
    EXPECT_DOUBLE_EQ(pose.pose().position().z(), w[k].position.z());
    const auto& q = pose.pose().orientation();
    EXPECT_DOUBLE_EQ(q.x(), 0.0);
    EXPECT_DOUBLE_EQ(q.y(), 0.0);
    EXPECT_NEAR(q.z(), std::sin(expected_yaw[k] / 2), 1e-9) << k;
    EXPECT_NEAR(q.w(), std::cos(expected_yaw[k] / 2), 1e-9) << k;
    EXPECT_NEAR(q.z() * q.z() + q.w() * q.w(), 1.0, 1e-12);
  }
  // A single-voxel path takes the fallback heading; an empty path clears the poses.
  Planner planner;
  ASSERT_TRUE(planner.Plan(map.size()).ok());
  PlanStats stats;
  ASSERT_TRUE(planner.Run(map, Centre(0, 0, 0), Centre(0, 0, 0), &stats).ok());
  ASSERT_EQ(planner.waypoints().size(), 1u);
  EXPECT_EQ(stats.cost, 0.0);
  FillPath(map, planner.waypoints(), &path, M_PI);
  ASSERT_EQ(path.poses().size(), 1u);
  EXPECT_NEAR(path.poses()[0].pose().orientation().w(), 0.0, 1e-9);
  FillPath(map, {}, &path);
  EXPECT_TRUE(path.poses().empty());
  EXPECT_EQ(path.header().frame_id(), "odom");
}

}  // namespace
}  // namespace voxtrav::planner

// Planner: shortest paths over the traversable voxels of a decoded voxtrav risk map.
//
// Theory of operation
//   Graph: the voxels of a client::RiskMap. Voxel i is traversable iff MinRisk(i) < risk_threshold
//   (T(i) = 1 - MinRisk(i) is the traversability of its best channel). Two traversable voxels are
//   adjacent iff their map voxel indices differ by at most 1 on every axis (26-neighbourhood),
//   found through the map's hash index. The edge s -> g costs
//       |p_g - p_s| + lambda * (1 - T(g))        (metres; |.| between voxel centres)
//   so a path's cost is its length plus lambda times the summed risk of every voxel it enters
//   (the start voxel excluded). Dijkstra with an indexed binary min-heap (decrease-key), stopped
//   when the goal is settled; ties are broken by voxel number, so results are deterministic.
//   Start: the traversable voxel nearest to the start point within start_radius_m (3-D distance),
//   or, from the base pose, the traversable voxel below / around the base: centre within
//   start_radius_m horizontally and between base_z - base_drop_m and base_z + resolution, nearest
//   horizontally, ties to the highest (the ground right under the feet, not a floor below).
//   Goal: the traversable voxel nearest to the goal point within goal_radius_m (3-D).
//
// Load / Plan / Run
//   Plan(max_voxels, config) validates the configuration and allocates the per-voxel arrays
//   (traversable flags, distances, parents, heap and heap positions) and the waypoint vector.
//   Run*() never allocates, never locks, never throws; every loop is bounded by the map size
//   (each voxel is settled at most once; a path has at most map.size() waypoints).
//
// Errors (Status + PlanError): a map over budget, no base pose when planning from the base, a
// start or goal with no traversable voxel in its radius (the message says whether there were only
// risky voxels or none at all), and no path between them.
//
// Thread-safety: one Planner per thread; Run reads the map only (const).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::planner {

struct PlannerConfig {
  float risk_threshold = 0.5f;  // traversable iff MinRisk < threshold; in (0, 1]
  double lambda = 0.1;          // metres of path per unit of risk; >= 0
  float start_radius_m = 1.0f;  // > 0
  float goal_radius_m = 1.0f;   // > 0
  float base_drop_m = 1.5f;     // from the base: how far below base_z the ground may be; >= 0

  // kInvalidArgument naming the bad setting. Never allocates.
  Status Validate() const noexcept;
};

enum class PlanError : std::uint8_t {
  kNone = 0,
  kNotPlanned,        // Plan() was not called (or failed)
  kOverBudget,        // the map has more voxels than Plan's max_voxels
  kInvalidPoint,      // a non-finite start or goal point
  kNoBasePose,        // RunFromBase on a map without a base pose (e.g. from PointCloud2)
  kStartNotFound,     // no voxel at all around the start
  kStartNotTraversable,  // voxels around the start, none traversable
  kGoalNotFound,      // no voxel at all around the goal
  kGoalNotTraversable,   // voxels around the goal, none traversable
  kNoPath,            // goal not reachable from start over traversable voxels
};

// Stable lowercase name, e.g. "no_path". Never null.
const char* PlanErrorName(PlanError error) noexcept;

// One path vertex: a voxel of the map the path was planned on.
struct Waypoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // voxel centre, metres, map frame
  client::VoxelIndex index;                             // map voxel index
  std::int32_t voxel = -1;                              // i in the RiskMap
  float min_risk = 0.0f;                                // MinRisk(voxel)
  double cost = 0.0;                                    // path cost from the start to here
};

struct PlanStats {
  double length_m = 0.0;    // sum of |p_{k+1} - p_k| along the waypoints
  double cost = 0.0;        // length_m + lambda * sum of MinRisk of every waypoint but the first
  std::size_t expanded = 0;    // voxels settled by Dijkstra
  std::size_t traversable = 0; // traversable voxels in the map
  std::int32_t start_voxel = -1;
  std::int32_t goal_voxel = -1;
};

class Planner {
 public:
  // Plan: validates `config`, allocates for maps of up to max_voxels (1 .. client::kMaxPlanVoxels)
  // voxels (about 30 bytes per voxel plus max_voxels waypoints). Allocates.
  Status Plan(std::size_t max_voxels, const PlannerConfig& config = {});
  bool planned() const noexcept { return max_voxels_ != 0; }
  const PlannerConfig& config() const noexcept { return config_; }
  std::size_t max_voxels() const noexcept { return max_voxels_; }

  // Run: plans from the voxel nearest to `start` to the voxel nearest to `goal` (metres, map frame).
  // On success waypoints() holds the path from start to goal and *stats its numbers; on failure
  // waypoints() is empty, *stats holds what was known (e.g. expanded) and `error` (if not null)
  // the reason. Never allocates, never throws.
  Status Run(const client::RiskMap& map, const Eigen::Vector3f& start, const Eigen::Vector3f& goal,
             PlanStats* stats, PlanError* error = nullptr) noexcept;
  // As Run, starting from the map's base pose (see the top of this file).
  Status RunFromBase(const client::RiskMap& map, const Eigen::Vector3f& goal, PlanStats* stats,
                     PlanError* error = nullptr) noexcept;

  // The last successful path, start first. Capacity reserved by Plan.
  const std::vector<Waypoint>& waypoints() const noexcept { return waypoints_; }

  // Start / goal selection, exposed for tools and tests. Return the voxel, or -1 (and how many
  // voxels, of any risk, were inside the search region in *candidates when not null).
  std::ptrdiff_t NearestTraversable(const client::RiskMap& map, const Eigen::Vector3f& point,
                                    float radius_m, std::size_t* candidates = nullptr) const noexcept;
  std::ptrdiff_t GroundBelowBase(const client::RiskMap& map,
                                 std::size_t* candidates = nullptr) const noexcept;

 private:
  enum class Mode : std::uint8_t { kPoint, kBase };
  Status RunImpl(const client::RiskMap& map, Mode mode, const Eigen::Vector3f& start,
                 const Eigen::Vector3f& goal, PlanStats* stats, PlanError* error) noexcept;

  // Indexed binary min-heap on dist_ (ties: smaller voxel first).
  bool Less(std::int32_t a, std::int32_t b) const noexcept;
  void HeapUp(std::size_t k) noexcept;
  void HeapDown(std::size_t k) noexcept;
  void HeapPushOrDecrease(std::int32_t v) noexcept;
  std::int32_t HeapPop() noexcept;

  PlannerConfig config_;
  std::size_t max_voxels_ = 0;
  std::unique_ptr<std::uint8_t[]> state_;     // 0 not traversable, 1 open, 2 in heap, 3 settled
  std::unique_ptr<double[]> dist_;
  std::unique_ptr<std::int32_t[]> parent_;
  std::unique_ptr<std::int32_t[]> heap_;       // voxels
  std::unique_ptr<std::int32_t[]> heap_pos_;   // position of a voxel in heap_
  std::size_t heap_size_ = 0;
  std::vector<Waypoint> waypoints_;
};

}  // namespace voxtrav::planner

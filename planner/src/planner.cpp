// Dijkstra over a risk map's traversable voxels; see planner.hpp for the contract.
#include "voxtrav/planner/planner.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

namespace voxtrav::planner {
namespace {

constexpr std::uint8_t kBlocked = 0;  // not traversable
constexpr std::uint8_t kOpen = 1;     // traversable, not reached yet
constexpr std::uint8_t kQueued = 2;   // in the heap
constexpr std::uint8_t kSettled = 3;  // final distance known

struct Offset {
  std::int32_t dx, dy, dz;
  double length;  // in voxels: sqrt(dx^2 + dy^2 + dz^2)
};

// The 26 neighbours of a voxel.
struct Neighbourhood {
  Offset offsets[26];
  constexpr Neighbourhood() : offsets() {
    int n = 0;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const int k = dx * dx + dy * dy + dz * dz;
          offsets[n++] = {dx, dy, dz, k == 1 ? 1.0 : k == 2 ? 1.4142135623730951 : 1.7320508075688772};
        }
      }
    }
  }
};
constexpr Neighbourhood kNeighbours;

bool Finite(const Eigen::Vector3f& p) noexcept {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

template <typename... Args>
Status Fail(PlanError* error, PlanError reason, StatusCode code, fmt::format_string<Args...> fmt_str,
            Args&&... args) noexcept {
  if (error != nullptr) *error = reason;
  return Status::Error(code, fmt_str, std::forward<Args>(args)...);
}

}  // namespace

const char* PlanErrorName(PlanError error) noexcept {
  switch (error) {
    case PlanError::kNone: return "none";
    case PlanError::kNotPlanned: return "not_planned";
    case PlanError::kOverBudget: return "over_budget";
    case PlanError::kInvalidPoint: return "invalid_point";
    case PlanError::kNoBasePose: return "no_base_pose";
    case PlanError::kStartNotFound: return "start_not_found";
    case PlanError::kStartNotTraversable: return "start_not_traversable";
    case PlanError::kGoalNotFound: return "goal_not_found";
    case PlanError::kGoalNotTraversable: return "goal_not_traversable";
    case PlanError::kNoPath: return "no_path";
  }
  return "unknown";
}

Status PlannerConfig::Validate() const noexcept {
  if (!(risk_threshold > 0.0f && risk_threshold <= 1.0f)) {
    return Status::Error(StatusCode::kInvalidArgument, "planner: risk_threshold {} not in (0, 1]",
                         risk_threshold);
  }
  if (!(lambda >= 0.0) || !std::isfinite(lambda)) {
    return Status::Error(StatusCode::kInvalidArgument, "planner: lambda {} must be finite >= 0",
                         lambda);
  }
  if (!(start_radius_m > 0.0f) || !std::isfinite(start_radius_m) || !(goal_radius_m > 0.0f) ||
      !std::isfinite(goal_radius_m)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "planner: start_radius_m {} and goal_radius_m {} must be finite > 0",
                         start_radius_m, goal_radius_m);
  }
  if (!(base_drop_m >= 0.0f) || !std::isfinite(base_drop_m)) {
    return Status::Error(StatusCode::kInvalidArgument, "planner: base_drop_m {} must be finite >= 0",
                         base_drop_m);
  }
  return Status::Ok();
}

Status Planner::Plan(std::size_t max_voxels, const PlannerConfig& config) {
  VOXTRAV_RETURN_IF_ERROR(config.Validate());
  if (max_voxels < 1 || max_voxels > client::kMaxPlanVoxels) {
    return Status::Error(StatusCode::kInvalidArgument, "planner: max_voxels {} not in 1..{}",
                         max_voxels, client::kMaxPlanVoxels);
  }
  state_ = std::make_unique<std::uint8_t[]>(max_voxels);
  dist_ = std::make_unique<double[]>(max_voxels);
  parent_ = std::make_unique<std::int32_t[]>(max_voxels);
  heap_ = std::make_unique<std::int32_t[]>(max_voxels);
  heap_pos_ = std::make_unique<std::int32_t[]>(max_voxels);
  waypoints_.clear();
  waypoints_.reserve(max_voxels);
  heap_size_ = 0;
  config_ = config;
  max_voxels_ = max_voxels;
  return Status::Ok();
}

std::ptrdiff_t Planner::NearestTraversable(const client::RiskMap& map, const Eigen::Vector3f& point,
                                           float radius_m, std::size_t* candidates) const noexcept {
  const float r2 = radius_m * radius_m;
  float best = std::numeric_limits<float>::infinity();
  std::ptrdiff_t best_i = -1;
  std::size_t n = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const float d2 = (map.position(i) - point).squaredNorm();
    if (!(d2 <= r2)) continue;
    ++n;
    if (map.MinRisk(i) < config_.risk_threshold && d2 < best) {
      best = d2;
      best_i = static_cast<std::ptrdiff_t>(i);
    }
  }
  if (candidates != nullptr) *candidates = n;
  return best_i;
}

std::ptrdiff_t Planner::GroundBelowBase(const client::RiskMap& map,
                                        std::size_t* candidates) const noexcept {
  if (candidates != nullptr) *candidates = 0;
  if (!map.base().known()) return -1;
  const Eigen::Vector3f b = map.base().position();
  const float r2 = config_.start_radius_m * config_.start_radius_m;
  const float z_lo = b.z() - config_.base_drop_m;
  const float z_hi = b.z() + map.resolution_m();
  float best_d2 = std::numeric_limits<float>::infinity();
  float best_z = -std::numeric_limits<float>::infinity();
  std::ptrdiff_t best_i = -1;
  std::size_t n = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const Eigen::Vector3f& p = map.position(i);
    if (p.z() < z_lo || p.z() > z_hi) continue;
    const float d2 = (p.head<2>() - b.head<2>()).squaredNorm();
    if (!(d2 <= r2)) continue;
    ++n;
    if (!(map.MinRisk(i) < config_.risk_threshold)) continue;
    if (d2 < best_d2 || (d2 == best_d2 && p.z() > best_z)) {
      best_d2 = d2;
      best_z = p.z();
      best_i = static_cast<std::ptrdiff_t>(i);
    }
  }
  if (candidates != nullptr) *candidates = n;
  return best_i;
}

Status Planner::Run(const client::RiskMap& map, const Eigen::Vector3f& start,
                    const Eigen::Vector3f& goal, PlanStats* stats, PlanError* error) noexcept {
  return RunImpl(map, Mode::kPoint, start, goal, stats, error);
}

Status Planner::RunFromBase(const client::RiskMap& map, const Eigen::Vector3f& goal,
                            PlanStats* stats, PlanError* error) noexcept {
  return RunImpl(map, Mode::kBase, Eigen::Vector3f::Zero(), goal, stats, error);
}

Status Planner::RunImpl(const client::RiskMap& map, Mode mode, const Eigen::Vector3f& start,
                        const Eigen::Vector3f& goal, PlanStats* stats, PlanError* error) noexcept {
  using C = StatusCode;
  using E = PlanError;
  if (error != nullptr) *error = E::kNone;
  *stats = PlanStats{};
  waypoints_.clear();
  if (!planned()) return Fail(error, E::kNotPlanned, C::kInvalidArgument, "planner: not planned");
  const std::size_t n = map.size();
  if (n > max_voxels_) {
    return Fail(error, E::kOverBudget, C::kBudgetExceeded,
                "planner: map has {} voxels, planned for {}", n, max_voxels_);
  }
  if (!Finite(goal) || (mode == Mode::kPoint && !Finite(start))) {
    return Fail(error, E::kInvalidPoint, C::kInvalidArgument,
                "planner: start ({}, {}, {}) or goal ({}, {}, {}) is not finite", start.x(),
                start.y(), start.z(), goal.x(), goal.y(), goal.z());
  }
  if (mode == Mode::kBase && !map.base().known()) {
    return Fail(error, E::kNoBasePose, C::kInvalidArgument,
                "planner: the map has no base pose (PointCloud2 source?); give a start point");
  }

  std::size_t candidates = 0;
  const std::ptrdiff_t s = mode == Mode::kBase
                               ? GroundBelowBase(map, &candidates)
                               : NearestTraversable(map, start, config_.start_radius_m, &candidates);
  if (s < 0) {
    const Eigen::Vector3f p = mode == Mode::kBase ? map.base().position() : start;
    const char* where = mode == Mode::kBase ? "below/around the base" : "of the start";
    if (candidates == 0) {
      return Fail(error, E::kStartNotFound, C::kNotFound,
                  "planner: no voxel within {} m {} ({:.3f}, {:.3f}, {:.3f})", config_.start_radius_m,
                  where, p.x(), p.y(), p.z());
    }
    return Fail(error, E::kStartNotTraversable, C::kNotFound,
                "planner: start not traversable: all {} voxels within {} m {} ({:.3f}, {:.3f}, "
                "{:.3f}) have min risk >= {}",
                candidates, config_.start_radius_m, where, p.x(), p.y(), p.z(),
                config_.risk_threshold);
  }
  const std::ptrdiff_t g = NearestTraversable(map, goal, config_.goal_radius_m, &candidates);
  if (g < 0) {
    if (candidates == 0) {
      return Fail(error, E::kGoalNotFound, C::kNotFound,
                  "planner: no voxel within {} m of the goal ({:.3f}, {:.3f}, {:.3f})",
                  config_.goal_radius_m, goal.x(), goal.y(), goal.z());
    }
    return Fail(error, E::kGoalNotTraversable, C::kNotFound,
                "planner: goal not traversable: all {} voxels within {} m of the goal ({:.3f}, "
                "{:.3f}, {:.3f}) have min risk >= {}",
                candidates, config_.goal_radius_m, goal.x(), goal.y(), goal.z(),
                config_.risk_threshold);
  }
  stats->start_voxel = static_cast<std::int32_t>(s);
  stats->goal_voxel = static_cast<std::int32_t>(g);

  std::size_t traversable = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool ok = map.MinRisk(i) < config_.risk_threshold;
    state_[i] = ok ? kOpen : kBlocked;
    traversable += ok ? 1 : 0;
    dist_[i] = std::numeric_limits<double>::infinity();
    parent_[i] = -1;
  }
  stats->traversable = traversable;

  // Dijkstra: every voxel is settled at most once, so the loop runs at most n times.
  const double res = map.resolution_m();
  const double lambda = config_.lambda;
  const auto si = static_cast<std::int32_t>(s);
  const auto gi = static_cast<std::int32_t>(g);
  heap_size_ = 0;
  dist_[si] = 0.0;
  HeapPushOrDecrease(si);
  std::size_t expanded = 0;
  while (heap_size_ > 0) {
    const std::int32_t u = HeapPop();
    state_[u] = kSettled;
    ++expanded;
    if (u == gi) break;
    const client::VoxelIndex ku = map.index(static_cast<std::size_t>(u));
    for (const Offset& o : kNeighbours.offsets) {
      const std::int64_t x = std::int64_t{ku.x} + o.dx;
      const std::int64_t y = std::int64_t{ku.y} + o.dy;
      const std::int64_t z = std::int64_t{ku.z} + o.dz;
      if (x < INT32_MIN || x > INT32_MAX || y < INT32_MIN || y > INT32_MAX || z < INT32_MIN ||
          z > INT32_MAX) {
        continue;
      }
      const std::ptrdiff_t j = map.Find({static_cast<std::int32_t>(x), static_cast<std::int32_t>(y),
                                         static_cast<std::int32_t>(z)});
      if (j < 0) continue;
      const auto v = static_cast<std::int32_t>(j);
      if (state_[v] == kBlocked || state_[v] == kSettled) continue;
      const double nd = dist_[u] + o.length * res + lambda * static_cast<double>(map.MinRisk(j));
      if (nd < dist_[v]) {
        dist_[v] = nd;
        parent_[v] = u;
        HeapPushOrDecrease(v);
      }
    }
  }
  stats->expanded = expanded;
  if (state_[gi] != kSettled) {
    const client::VoxelIndex ks = map.index(static_cast<std::size_t>(s));
    const client::VoxelIndex kg = map.index(static_cast<std::size_t>(g));
    return Fail(error, E::kNoPath, C::kNotFound,
                "planner: no path from voxel ({}, {}, {}) to voxel ({}, {}, {}) over traversable "
                "voxels ({} reachable of {} traversable)",
                ks.x, ks.y, ks.z, kg.x, kg.y, kg.z, expanded, traversable);
  }

  // Walk the parents back from the goal: at most n steps (parents form a tree rooted at start).
  std::int32_t v = gi;
  for (std::size_t steps = 0; v >= 0 && steps < n; ++steps) {
    const auto vi = static_cast<std::size_t>(v);
    Waypoint w;
    w.position = map.position(vi);
    w.index = map.index(vi);
    w.voxel = v;
    w.min_risk = map.MinRisk(vi);
    w.cost = dist_[vi];
    waypoints_.push_back(w);  // within the capacity reserved by Plan (n <= max_voxels)
    v = parent_[vi];
  }
  std::reverse(waypoints_.begin(), waypoints_.end());
  double length = 0.0;
  for (std::size_t k = 1; k < waypoints_.size(); ++k) {
    const client::VoxelIndex& a = waypoints_[k - 1].index;
    const client::VoxelIndex& b = waypoints_[k].index;
    const double dx = static_cast<double>(b.x) - a.x;
    const double dy = static_cast<double>(b.y) - a.y;
    const double dz = static_cast<double>(b.z) - a.z;
    length += std::sqrt(dx * dx + dy * dy + dz * dz) * res;
  }
  stats->length_m = length;
  stats->cost = dist_[gi];
  return Status::Ok();
}

bool Planner::Less(std::int32_t a, std::int32_t b) const noexcept {
  return dist_[a] < dist_[b] || (dist_[a] == dist_[b] && a < b);
}

void Planner::HeapUp(std::size_t k) noexcept {
  const std::int32_t v = heap_[k];
  while (k > 0) {
    const std::size_t parent = (k - 1) / 2;
    if (!Less(v, heap_[parent])) break;
    heap_[k] = heap_[parent];
    heap_pos_[heap_[k]] = static_cast<std::int32_t>(k);
    k = parent;
  }
  heap_[k] = v;
  heap_pos_[v] = static_cast<std::int32_t>(k);
}

void Planner::HeapDown(std::size_t k) noexcept {
  const std::int32_t v = heap_[k];
  for (;;) {
    const std::size_t l = 2 * k + 1;
    if (l >= heap_size_) break;
    std::size_t c = l;
    if (l + 1 < heap_size_ && Less(heap_[l + 1], heap_[l])) c = l + 1;
    if (!Less(heap_[c], v)) break;
    heap_[k] = heap_[c];
    heap_pos_[heap_[k]] = static_cast<std::int32_t>(k);
    k = c;
  }
  heap_[k] = v;
  heap_pos_[v] = static_cast<std::int32_t>(k);
}

void Planner::HeapPushOrDecrease(std::int32_t v) noexcept {
  if (state_[v] == kQueued) {
    HeapUp(static_cast<std::size_t>(heap_pos_[v]));  // distances only ever decrease
    return;
  }
  assert(heap_size_ < max_voxels_);
  state_[v] = kQueued;
  heap_[heap_size_] = v;
  ++heap_size_;
  HeapUp(heap_size_ - 1);
}

std::int32_t Planner::HeapPop() noexcept {
  const std::int32_t top = heap_[0];
  --heap_size_;
  if (heap_size_ > 0) {
    heap_[0] = heap_[heap_size_];
    heap_pos_[heap_[0]] = 0;
    HeapDown(0);
  }
  return top;
}

}  // namespace voxtrav::planner

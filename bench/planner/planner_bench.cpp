// bench_planner: planning time of planner::Planner on risk maps the size of the daemon's window
// (80 x 80 x 40 cells at 0.1 m), decoded from a risk PointCloud2 by voxtrav::client.
// Cases:
//   dense_80x80x40   every cell of the window is a voxel (256,000; the worst case the cloud can
//                    carry), random risk in [0, 0.6): about 1/6 untraversable; corner to corner
//   surface_80x80    a rolling height field, one or two voxels per column (what the daemon sees
//                    on open terrain), random risk; across the window
// One JSON line per case:
//   {"bench":"planner","case":..,"voxels":..,"traversable":..,"decode_ms":..,"plan_ms_p50":..,
//    "plan_ms_max":..,"expanded":..,"length_m":..,"cost":..,"runs":..}
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/planner/planner.hpp"

namespace {

using voxtrav::client::RiskMap;
using voxtrav::planner::Planner;
using voxtrav::planner::PlanStats;

constexpr float kRes = 0.1f;
constexpr int kNx = 80, kNy = 80, kNz = 40;

struct Cell {
  int x, y, z;
};

sensor_msgs::msg::PointCloud2 MakeCloud(const std::vector<Cell>& cells, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> risk(0.0f, 0.6f);
  sensor_msgs::msg::PointCloud2 m;
  m.header().frame_id("odom");
  m.height(1);
  m.width(static_cast<std::uint32_t>(cells.size()));
  m.point_step(16);
  m.row_step(16 * m.width());
  std::uint32_t offset = 0;
  for (const char* n : {"x", "y", "z", "risk"}) {
    sensor_msgs::msg::PointField f;
    f.name(n);
    f.offset(offset);
    f.datatype(7);
    f.count(1);
    m.fields().push_back(f);
    offset += 4;
  }
  m.data().resize(std::size_t{16} * cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const float p[4] = {(cells[i].x + 0.5f) * kRes, (cells[i].y + 0.5f) * kRes,
                        (cells[i].z + 0.5f) * kRes, risk(rng)};
    std::memcpy(&m.data()[16 * i], p, sizeof(p));
  }
  return m;
}

void RunCase(const char* name, const std::vector<Cell>& cells, const Eigen::Vector3f& start,
             const Eigen::Vector3f& goal, int runs) {
  const sensor_msgs::msg::PointCloud2 cloud = MakeCloud(cells, 7);
  RiskMap map;
  if (!map.Plan(cells.size(), 1).ok()) std::abort();
  const auto t0 = std::chrono::steady_clock::now();
  const voxtrav::Status ds = voxtrav::client::DecodeRiskCloud(cloud, {}, &map);
  const double decode_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!ds.ok()) {
    std::fprintf(stderr, "%s: %s\n", name, ds.message());
    std::abort();
  }
  Planner planner;
  voxtrav::planner::PlannerConfig config;
  config.start_radius_m = 0.5f;
  config.goal_radius_m = 0.5f;
  if (!planner.Plan(map.size(), config).ok()) std::abort();
  std::vector<double> ms;
  PlanStats stats;
  for (int r = 0; r < runs; ++r) {
    const auto t = std::chrono::steady_clock::now();
    const voxtrav::Status s = planner.Run(map, start, goal, &stats);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count());
    if (!s.ok()) {
      std::fprintf(stderr, "%s: %s\n", name, s.message());
      std::abort();
    }
  }
  std::sort(ms.begin(), ms.end());
  fmt::print("{{\"bench\":\"planner\",\"case\":\"{}\",\"voxels\":{},\"traversable\":{},"
             "\"decode_ms\":{:.3f},\"plan_ms_p50\":{:.3f},\"plan_ms_max\":{:.3f},\"expanded\":{},"
             "\"length_m\":{:.3f},\"cost\":{:.3f},\"runs\":{}}}\n",
             name, map.size(), stats.traversable, decode_ms, ms[ms.size() / 2], ms.back(),
             stats.expanded, stats.length_m, stats.cost, runs);
  std::fflush(stdout);
}

}  // namespace

int main() {
  std::vector<Cell> dense;
  for (int x = 0; x < kNx; ++x) {
    for (int y = 0; y < kNy; ++y) {
      for (int z = 0; z < kNz; ++z) dense.push_back({x, y, z});
    }
  }
  RunCase("dense_80x80x40", dense, Eigen::Vector3f(0.05f, 0.05f, 0.05f),
          Eigen::Vector3f(7.95f, 7.95f, 3.95f), 5);

  std::vector<Cell> surface;
  for (int x = 0; x < kNx; ++x) {
    for (int y = 0; y < kNy; ++y) {
      const int z = 10 + static_cast<int>(std::lround(4.0 * std::sin(x * 0.15) * std::cos(y * 0.11)));
      surface.push_back({x, y, z});
      if ((x + y) % 3 == 0) surface.push_back({x, y, z + 1});
    }
  }
  RunCase("surface_80x80", surface, Eigen::Vector3f(0.05f, 4.0f, 1.05f),
          Eigen::Vector3f(7.95f, 4.0f, 1.05f), 20);
  return 0;
}

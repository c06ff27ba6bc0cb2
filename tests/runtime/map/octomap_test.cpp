// Against OctoMap: the same rays into OccupancyMap and OcTree::insertPointCloud give the same
// occupied voxels (demo scene and the real spherical scan); .bt import and export
// (voxtrav::octomap_interop).
#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "map_test_util.hpp"
#include "voxtrav/interop/octomap_interop.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/map/window.hpp"
#include "voxtrav/sim/lidar/demo_scene.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"
#include "voxtrav/sim/lidar/trajectory.hpp"

#ifndef VOXTRAV_OCTOMAP_DATA_DIR
#error "VOXTRAV_OCTOMAP_DATA_DIR must be defined"
#endif

namespace voxtrav::map {
namespace {

using interop::ExportOctomapBt;
using interop::GraphScan;
using interop::ImportOctomap;
using interop::ImportStats;
using interop::ReadScanGraph;
using test::KeyTuple;

constexpr std::int32_t kOff = 32768;

octomap::OcTreeKey OctoKey(std::int32_t x, std::int32_t y, std::int32_t z) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(x + kOff),
                            static_cast<octomap::key_type>(y + kOff),
                            static_cast<octomap::key_type>(z + kOff));
}

std::set<KeyTuple> OctoOccupied(const octomap::OcTree& tree) {
  std::set<KeyTuple> out;
  const double r = tree.getResolution();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    // Leaves of a never-pruned insertion are at full depth; expand coarser ones.
    const int n = static_cast<int>(std::lround(it.getSize() / r));
    const octomap::point3d c = it.getCoordinate();
    const int x0 = static_cast<int>(std::floor((c.x() - it.getSize() / 2) / r + 0.5));
    const int y0 = static_cast<int>(std::floor((c.y() - it.getSize() / 2) / r + 0.5));
    const int z0 = static_cast<int>(std::floor((c.z() - it.getSize() / 2) / r + 0.5));
    for (int dz = 0; dz < n; ++dz) {
      for (int dy = 0; dy < n; ++dy) {
        for (int dx = 0; dx < n; ++dx) out.emplace(x0 + dx, y0 + dy, z0 + dz);
      }
    }
  }
  return out;
}

// Occupied cells of the window (window.hpp convention) in an OcTree.
std::set<std::uint32_t> OctoWindow(const octomap::OcTree& tree, const Eigen::Vector3d& base,
                                   double yaw) {
  std::set<std::uint32_t> out;
  for (int i = 0; i < kWindowNx; ++i) {
    for (int j = 0; j < kWindowNy; ++j) {
      for (int k = 0; k < kWindowNz; ++k) {
        const VoxelKey v = WindowCellVoxel(tree.getResolution(), base, yaw, i, j, k);
        const octomap::OcTreeNode* n = tree.search(OctoKey(v.x, v.y, v.z));
        if (n != nullptr && tree.isNodeOccupied(n)) {
          out.insert(PackWindowCoord(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j),
                                     static_cast<std::uint32_t>(k)));
        }
      }
    }
  }
  return out;
}

double SetIoU(const std::set<std::uint32_t>& a, const std::set<std::uint32_t>& b) {
  std::size_t inter = 0;
  for (std::uint32_t k : a) inter += b.count(k);
  const std::size_t uni = a.size() + b.size() - inter;
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

TEST(MapVsOctomap, DemoSceneWindowIoU) {
  sim::Scene scene;
  ASSERT_TRUE(sim::MakeDemoScene(&scene).ok());
  sim::Trajectory traj;
  ASSERT_TRUE(
      sim::Trajectory::Create(sim::DemoPath(), *scene.ground(), sim::TrajectoryConfig{}, &traj)
          .ok());
  const sim::LidarMount mounts[2] = {sim::FrontLidarMount(), sim::BackLidarMount()};
  sim::SweepOutput sweep;
  ASSERT_TRUE(sweep.Allocate(mounts[0].pattern).ok());

  MapConfig c;
  c.num_threads = 2;
  c.max_rays_per_scan = mounts[0].pattern.rays_per_sweep();
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  WindowExtractor window;
  ASSERT_TRUE(window.Plan().ok());
  octomap::OcTree tree(0.1);  // OctoMap's defaults: hit 0.7, miss 0.4, clamp 0.12 / 0.97, 0.5

  std::vector<ScanRay> rays;
  double iou_sum = 0;
  int windows = 0;
  for (int f = 0; f < 6; ++f) {
    const double t = 9.0 + 0.5 * f;  // through the door towards the table
    for (int s = 0; s < 2; ++s) {
      ASSERT_TRUE(sim::SimulateSweep(scene, traj, mounts[s], t, 77 + f * 2 + s, &sweep).ok());
      const Eigen::Vector3d o =
          sweep.T_world_sensor[static_cast<std::size_t>(sweep.width / 2)].translation();
      rays.clear();
      test::AppendSweepRays(sweep, mounts[s], &rays, &o);
      octomap::Pointcloud cloud;
      for (const ScanRay& r : rays) {
        if (!r.no_return) cloud.push_back(r.ex, r.ey, r.ez);
      }
      tree.insertPointCloud(cloud,
                            octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                             static_cast<float>(o.z())),
                            10.0);
      ASSERT_TRUE(map.Integrate(rays.data(), rays.size(), traj.T_world_base(t).translation()).ok());
    }
    const double tw = t + 0.1;
    const Eigen::Vector3d base = traj.T_world_base(tw).translation();
    ASSERT_TRUE(window.Extract(map, base, traj.Yaw(tw)).ok());
    const std::set<std::uint32_t> ours(window.data(), window.data() + window.size());
    const std::set<std::uint32_t> theirs = OctoWindow(tree, base, traj.Yaw(tw));
    EXPECT_GT(theirs.size(), 2000u);
    const double iou = SetIoU(ours, theirs);
    EXPECT_GE(iou, 0.99) << "frame " << f;
    iou_sum += iou;
    ++windows;
  }
  std::printf("demo scene window IoU (mean of %d): %.5f\n", windows, iou_sum / windows);
  // The whole map, not only the window.
  const double global = test::IoU(test::OccupiedSet(map), OctoOccupied(tree));
  std::printf("demo scene global occupied IoU: %.5f\n", global);
  EXPECT_GE(global, 0.99);
}

TEST(MapVsOctomap, RealSphericalScanIoU) {
  const std::string path = std::string(VOXTRAV_OCTOMAP_DATA_DIR) + "/spherical_scan.graph";
  if (!std::ifstream(path).good()) GTEST_SKIP() << path << " not present";
  std::vector<GraphScan> scans;
  const Status st = ReadScanGraph(path, &scans);
  ASSERT_TRUE(st.ok()) << st.message();
  std::size_t max_rays = 0;
  for (const GraphScan& g : scans) max_rays = std::max(max_rays, g.rays.size());
  MapConfig c;
  c.max_rays_per_scan = max_rays;
  c.max_origin_spread_m = 0.1;
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  octomap::OcTree tree(0.1);
  std::size_t rays = 0;
  for (const GraphScan& g : scans) {
    octomap::Pointcloud cloud;
    for (const ScanRay& r : g.rays) cloud.push_back(r.ex, r.ey, r.ez);
    tree.insertPointCloud(cloud, octomap::point3d(g.origin[0], g.origin[1], g.origin[2]), 10.0);
    const Eigen::Vector3d o(g.origin[0], g.origin[1], g.origin[2]);
    ASSERT_TRUE(map.Integrate(g.rays.data(), g.rays.size(), o).ok());
    rays += g.rays.size();
  }
  const auto ours = test::OccupiedSet(map);
  const auto theirs = OctoOccupied(tree);
  const double iou = test::IoU(ours, theirs);
  std::printf("spherical_scan: %zu scans, %zu rays, %zu / %zu occupied voxels, IoU %.5f\n",
              scans.size(), rays, ours.size(), theirs.size(), iou);
  EXPECT_GT(theirs.size(), 1000u);
  EXPECT_GE(iou, 0.99);
  // Inside the window at the first scan's origin.
  WindowExtractor window;
  ASSERT_TRUE(window.Plan().ok());
  const Eigen::Vector3d o(scans[0].origin[0], scans[0].origin[1], scans[0].origin[2]);
  ASSERT_TRUE(window.Extract(map, o, 0.3).ok());
  const std::set<std::uint32_t> w(window.data(), window.data() + window.size());
  const double wiou = SetIoU(w, OctoWindow(tree, o, 0.3));
  std::printf("spherical_scan window IoU %.5f (%zu cells)\n", wiou, w.size());
  EXPECT_GE(wiou, 0.99);
}

TEST(MapOctomapInterop, ImportGeb079FollowsTheResamplingRule) {
  const std::string path = std::string(VOXTRAV_OCTOMAP_DATA_DIR) + "/geb079.bt";
  if (!std::ifstream(path).good()) GTEST_SKIP() << path << " not present";
  MapConfig c;
  c.num_threads = 1;
  c.memory_budget_bytes = std::size_t{160} << 20;
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  ImportStats stats;
  const Status st = ImportOctomap(path, &map, &stats);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_NEAR(stats.file_resolution_m, 0.08, 1e-9);
  EXPECT_GT(stats.leaves, 10000u);

  // Expected occupied voxels by the documented rule, computed independently from the tree.
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(path));
  const double r = map.resolution();
  std::map<KeyTuple, float> best;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const octomap::point3d p = it.getCoordinate();
    const double s = it.getSize();
    auto merge = [&](const KeyTuple& k) {
      auto f = best.find(k);
      if (f == best.end() || it->getLogOdds() > f->second) best[k] = it->getLogOdds();
    };
    if (s <= r) {
      merge(KeyTuple(static_cast<int>(std::floor(p.x() / r)),
                     static_cast<int>(std::floor(p.y() / r)),
                     static_cast<int>(std::floor(p.z() / r))));
      continue;
    }
    for (int z = static_cast<int>(std::ceil((p.z() - s / 2) / r - 0.5));
         (z + 0.5) * r < p.z() + s / 2; ++z) {
      for (int y = static_cast<int>(std::ceil((p.y() - s / 2) / r - 0.5));
           (y + 0.5) * r < p.y() + s / 2; ++y) {
        for (int x = static_cast<int>(std::ceil((p.x() - s / 2) / r - 0.5));
             (x + 0.5) * r < p.x() + s / 2; ++x) {
          merge(KeyTuple(x, y, z));
        }
      }
    }
  }
  std::set<KeyTuple> expected_occ;
  for (const auto& [k, l] : best) {
    if (l >= 0.0f) expected_occ.insert(k);
  }
  const auto occ = test::OccupiedSet(map);
  std::size_t known = 0;
  map.ForEachKnownVoxel([&](const VoxelKey&, std::int16_t) { ++known; });
  std::printf(
      "geb079: %zu leaves at %.2f m -> %zu known, %zu occupied voxels at 0.1 m, %zu bricks\n",
      stats.leaves, stats.file_resolution_m, known, occ.size(), map.bricks_used());
  EXPECT_EQ(known, best.size());
  EXPECT_EQ(occ, expected_occ);
  EXPECT_GT(occ.size(), 10000u);
}

TEST(MapOctomapInterop, ExportRegionRoundTrips) {
  MapConfig c;
  c.num_threads = 1;
  c.memory_budget_bytes = std::size_t{16} << 20;
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(c).ok());
  // A small synthetic map: rays from the origin to a wall at x = 3 m.
  std::vector<ScanRay> rays;
  for (int i = -20; i <= 20; ++i) {
    for (int j = -10; j <= 10; ++j) {
      rays.push_back(ScanRay{0.05f, 0.05f, 1.0f, 3.05f, 0.1f * i + 0.05f, 1.0f + 0.1f * j, 0});
    }
  }
  for (int n = 0; n < 3; ++n)
    ASSERT_TRUE(map.Integrate(rays.data(), rays.size(), Eigen::Vector3d::Zero()).ok());
  char tmpl[] = "/tmp/voxtrav_map_export_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  const std::string out = std::string(tmpl) + ".bt";
  const VoxelKey lo{-5, -15, 0}, hi{40, 15, 25};
  std::size_t written = 0;
  const Status st = ExportOctomapBt(map, lo, hi, out, &written);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_GT(written, 1000u);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(out));
  std::size_t checked = 0, outside = 0;
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t v) {
    const octomap::OcTreeNode* n = tree.search(OctoKey(k.x, k.y, k.z));
    const bool inside =
        k.x >= lo.x && k.y >= lo.y && k.z >= lo.z && k.x <= hi.x && k.y <= hi.y && k.z <= hi.z;
    if (!inside) {
      ++outside;
      EXPECT_EQ(n, nullptr);
      return;
    }
    ASSERT_NE(n, nullptr);
    EXPECT_EQ(tree.isNodeOccupied(n), v >= map.threshold_q());
    ++checked;
  });
  EXPECT_EQ(checked, written);
  EXPECT_GT(outside, 0u);
  // The same tree as a full .ot file imports back to the exported voxels' occupancy.
  const std::string ot = std::string(tmpl) + ".ot";
  ASSERT_TRUE(tree.write(ot));
  OccupancyMap back;
  ASSERT_TRUE(back.Plan(c).ok());
  const Status ist = ImportOctomap(ot, &back);
  ASSERT_TRUE(ist.ok()) << ist.message();
  std::set<KeyTuple> exported_occ;
  for (const KeyTuple& k : test::OccupiedSet(map)) {
    const auto [x, y, z] = k;
    if (x >= lo.x && y >= lo.y && z >= lo.z && x <= hi.x && y <= hi.y && z <= hi.z) {
      exported_occ.insert(k);
    }
  }
  EXPECT_GT(exported_occ.size(), 100u);
  EXPECT_EQ(test::OccupiedSet(back), exported_occ);
  EXPECT_EQ(ImportOctomap("/nonexistent/x.bt", &back).code(), StatusCode::kNotFound);
  std::remove(ot.c_str());
  std::remove(out.c_str());
  std::remove(tmpl);
  EXPECT_EQ(ExportOctomapBt(map, VoxelKey{-40000, 0, 0}, hi, out).code(), StatusCode::kOutOfRange);
}

}  // namespace
}  // namespace voxtrav::map

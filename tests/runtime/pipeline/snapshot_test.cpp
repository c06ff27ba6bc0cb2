// The save_map service's snapshots and files (runtime/include/voxtrav/runtime/pipeline/snapshot.hpp):
//   - the daemon's own .bt encoder (no liboctomap in the daemon) writes the same tree bytes and
//     node count as liboctomap's OcTree::writeBinary of the same voxels (interop's
//     ExportOctomapBt), pruning included, and liboctomap reads the result back with every voxel's
//     occupancy;
//   - voxels outside OctoMap's key range are counted and left out; an empty map is an empty tree;
//   - MapSnapshot::Capture and RiskSnapshot::Capture do not allocate (they run on stage threads);
//   - the PLY file: header and little-endian float records as written, `risk` for one channel,
//     per-channel names plus `risk` (lowest channel) for several.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "temp_path.hpp"
#include "voxtrav/interop/octomap_interop.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/runtime/pipeline/snapshot.hpp"

namespace {

using voxtrav::Status;
using voxtrav::map::MapConfig;
using voxtrav::map::OccupancyMap;
using voxtrav::map::ScanRay;
using voxtrav::map::VoxelKey;
using voxtrav::pipeline::EncodeOctomapBt;
using voxtrav::pipeline::EncodeRiskPly;
using voxtrav::pipeline::MapSnapshot;
using voxtrav::pipeline::OctomapBtStats;
using voxtrav::pipeline::RiskSnapshot;

std::string ReadFile(const std::string& path) {
  std::string out;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    char chunk[4096];
    std::size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof(chunk), f)) > 0) out.append(chunk, n);
    std::fclose(f);
  }
  return out;
}

// The tree bytes after the header's "data" line, and the header's size.
std::string TreeBytes(const std::string& file, std::uint64_t* size) {
  const std::size_t data = file.find("\ndata\n");
  EXPECT_NE(data, std::string::npos);
  const std::size_t s = file.find("\nsize ");
  EXPECT_NE(s, std::string::npos);
  *size = std::stoull(file.substr(s + 6));
  return file.substr(data + 6);
}

// A map with: a scan of a ground plane and a wall around the origin (free space in front,
// occupied surfaces, negative coordinates, many bricks); an 8x8x8 occupied block on a brick
// boundary and a 16x16x16 free block (both pruned to single leaves by OctoMap); voxels just inside
// and outside OctoMap's key range.
void BuildMap(OccupancyMap* map) {
  MapConfig c;
  c.memory_budget_bytes = std::size_t{24} << 20;
  c.num_threads = 1;
  ASSERT_TRUE(map->Plan(c).ok());
  std::vector<ScanRay> rays;
  for (int i = 0; i < 2000; ++i) {
    const double a = 2.0 * M_PI * i / 2000.0;
    const double r = 2.0 + 3.0 * ((i * 7) % 100) / 100.0;
    ScanRay g;
    g.ox = 0.05f, g.oy = -0.03f, g.oz = 1.0f;
    g.ex = static_cast<float>(r * std::cos(a)), g.ey = static_cast<float>(r * std::sin(a));
    g.ez = -0.35f;
    rays.push_back(g);
    ScanRay w = g;
    w.ex = static_cast<float>(6.2 * std::cos(a)), w.ey = static_cast<float>(6.2 * std::sin(a));
    w.ez = static_cast<float>(0.2 + (i % 13) * 0.1);
    rays.push_back(w);
  }
  ASSERT_TRUE(map->Integrate(rays.data(), rays.size(), Eigen::Vector3d(0, 0, 1)).ok());
  for (int z = 0; z < 8; ++z)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) ASSERT_TRUE(map->MergeMaxLogOdds({x + 80, y - 96, z + 24}, 2.0f).ok());
  for (int z = 0; z < 16; ++z)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x)
        ASSERT_TRUE(map->MergeMaxLogOdds({x - 160, y + 64, z - 48}, -1.5f).ok());
  ASSERT_TRUE(map->MergeMaxLogOdds({32767, -32768, 5}, 1.0f).ok());   // key range edges
  ASSERT_TRUE(map->MergeMaxLogOdds({-32769, 0, 0}, 1.0f).ok());       // outside
  ASSERT_TRUE(map->MergeMaxLogOdds({40000, 1, 1}, -1.0f).ok());       // outside
}

TEST(OctomapBt, SameTreeAsLiboctomapWriteBinaryAndReadableByIt) {
  OccupancyMap map;
  BuildMap(&map);
  MapSnapshot snap;
  ASSERT_TRUE(snap.Plan(map.brick_capacity()).ok());
  ASSERT_TRUE(snap.Capture(map).ok());
  std::uint64_t known = 0, occupied = 0;
  map.ForEachKnownVoxel([&](const VoxelKey&, std::int16_t raw) {
    ++known;
    occupied += raw >= map.threshold_q() ? 1 : 0;
  });
  EXPECT_EQ(snap.known_voxels(), known);
  EXPECT_EQ(snap.occupied_voxels(), occupied);
  EXPECT_GT(known, 10000u);

  std::string ours;
  OctomapBtStats stats;
  ASSERT_TRUE(EncodeOctomapBt(snap, &ours, &stats).ok());
  EXPECT_EQ(stats.voxels_outside, 2u);
  EXPECT_EQ(stats.voxels + stats.voxels_outside, known);

  // liboctomap's writer on the same voxels (every one inside its key range).
  const std::string path = voxtrav::test::TempPath("snapshot_test_reference.bt");
  std::size_t exported = 0;
  ASSERT_TRUE(voxtrav::interop::ExportOctomapBt(map, {-32767, -32767, -32767},
                                                {32767, 32767, 32767}, path, &exported)
                  .ok());
  const std::string reference = ReadFile(path);
  std::remove(path.c_str());
  // The box leaves out -32768 (ExportOctomapBt's check); that voxel is ours alone.
  EXPECT_EQ(exported + 1, stats.voxels);
  // The same tree bytes as liboctomap's for the same voxels: a copy of the map without that one.
  OccupancyMap same;
  {
    MapConfig c;
    c.memory_budget_bytes = std::size_t{24} << 20;
    c.num_threads = 1;
    ASSERT_TRUE(same.Plan(c).ok());
    map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t raw) {
      if (k.y == -32768) return;
      ASSERT_TRUE(same.MergeMaxLogOdds(k, static_cast<float>(raw / voxtrav::map::kLogOddsScale)).ok());
    });
  }
  MapSnapshot snap2;
  ASSERT_TRUE(snap2.Plan(same.brick_capacity()).ok());
  ASSERT_TRUE(snap2.Capture(same).ok());
  std::string ours2;
  OctomapBtStats stats2;
  ASSERT_TRUE(EncodeOctomapBt(snap2, &ours2, &stats2).ok());
  std::uint64_t ref_size = 0, our_size = 0;
  const std::string ref_tree = TreeBytes(reference, &ref_size);
  const std::string our_tree = TreeBytes(ours2, &our_size);
  EXPECT_EQ(our_size, stats2.nodes);
  EXPECT_EQ(our_size, ref_size);
  EXPECT_EQ(our_tree.size(), ref_tree.size());
  EXPECT_TRUE(our_tree == ref_tree) << "the tree bytes differ from liboctomap's";

  // liboctomap reads ours (the full one, with the key-range edge voxel) back.
  std::istringstream in(ours);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(in));
  EXPECT_EQ(tree.size(), stats.nodes);
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.1);
  std::uint64_t leaf_voxels = 0, leaf_occupied = 0, big_leaves = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const std::uint64_t n = std::uint64_t{1} << (3 * (16 - it.getDepth()));
    leaf_voxels += n;
    if (tree.isNodeOccupied(*it)) leaf_occupied += n;
    if (it.getDepth() < 16) ++big_leaves;
  }
  EXPECT_EQ(leaf_voxels, stats.voxels);
  EXPECT_EQ(leaf_occupied, occupied - 1);  // minus the occupied voxel outside the key range
  EXPECT_GE(big_leaves, 2u);               // the 8^3 occupied and the 16^3 free block, pruned
  // Spot checks: every voxel's occupancy as the map's.
  int checked = 0;
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t raw) {
    if (k.x < -32768 || k.x > 32767 || ++checked % 7 != 0) return;
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(k.x + 32768),
                                 static_cast<octomap::key_type>(k.y + 32768),
                                 static_cast<octomap::key_type>(k.z + 32768));
    const octomap::OcTreeNode* node = tree.search(key);
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(tree.isNodeOccupied(node), raw >= map.threshold_q());
  });
  EXPECT_GT(checked, 1000);
}

TEST(OctomapBt, EmptyMapIsAnEmptyTree) {
  OccupancyMap map;
  MapConfig c;
  c.memory_budget_bytes = std::size_t{24} << 20;
  c.num_threads = 1;
  ASSERT_TRUE(map.Plan(c).ok());
  MapSnapshot snap;
  ASSERT_TRUE(snap.Plan(map.brick_capacity()).ok());
  ASSERT_TRUE(snap.Capture(map).ok());
  std::string bytes;
  OctomapBtStats stats;
  ASSERT_TRUE(EncodeOctomapBt(snap, &bytes, &stats).ok());
  EXPECT_EQ(stats.nodes, 0u);
  EXPECT_NE(bytes.find("\nsize 0\nres 0.1\ndata\n"), std::string::npos) << bytes;
  std::istringstream in(bytes);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(in));
  EXPECT_EQ(tree.size(), 0u);
}

TEST(Snapshots, CapturesDoNotAllocateAndRefuseWhatExceedsThePlan) {
  OccupancyMap map;
  BuildMap(&map);
  MapSnapshot snap;
  ASSERT_TRUE(snap.Plan(map.brick_capacity()).ok());
  {
    voxtrav::test::AllocScope scope;
    EXPECT_TRUE(snap.Capture(map).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  MapSnapshot small;
  ASSERT_TRUE(small.Plan(3).ok());
  const Status s = small.Capture(map);
  EXPECT_EQ(s.code(), voxtrav::StatusCode::kBudgetExceeded);
  EXPECT_EQ(small.size(), 0u);

  voxtrav::postprocess::RiskFrame frame;
  ASSERT_TRUE(frame.Plan(100, 2).ok());
  frame.count = 3;
  for (int i = 0; i < 3; ++i) {
    frame.keys[i] = {i, -i, 2 * i};
    frame.Risk(i, 0) = 0.25f * static_cast<float>(i);
    frame.Risk(i, 1) = 0.9f;
  }
  RiskSnapshot risk;
  ASSERT_TRUE(risk.Plan(100, 2).ok());
  {
    voxtrav::test::AllocScope scope;
    EXPECT_TRUE(risk.Capture(frame).ok());
    EXPECT_EQ(scope.allocations(), 0u);
  }
  EXPECT_EQ(risk.size(), 3u);
  EXPECT_FLOAT_EQ(risk.xyz()[3 * 2 + 0], 0.25f);   // (2 + 0.5) * 0.1
  EXPECT_FLOAT_EQ(risk.xyz()[3 * 2 + 1], -0.15f);  // (-2 + 0.5) * 0.1
  RiskSnapshot one_channel;
  ASSERT_TRUE(one_channel.Plan(100, 1).ok());
  EXPECT_EQ(one_channel.Capture(frame).code(), voxtrav::StatusCode::kBudgetExceeded);
}

// Parses a binary little-endian PLY of float properties: names and rows.
void ParsePly(const std::string& bytes, std::vector<std::string>* names,
              std::vector<std::vector<float>>* rows) {
  const std::size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  std::istringstream header(bytes.substr(0, end));
  std::string line;
  std::size_t vertices = 0;
  std::getline(header, line);
  ASSERT_EQ(line, "ply");
  std::getline(header, line);
  ASSERT_EQ(line, "format binary_little_endian 1.0");
  while (std::getline(header, line)) {
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
    if (line.rfind("property float ", 0) == 0) names->push_back(line.substr(15));
  }
  const char* p = bytes.data() + end + 11;
  ASSERT_EQ(bytes.size() - (end + 11), vertices * names->size() * 4);
  for (std::size_t v = 0; v < vertices; ++v) {
    std::vector<float> row(names->size());
    std::memcpy(row.data(), p, row.size() * 4);
    p += row.size() * 4;
    rows->push_back(row);
  }
}

TEST(RiskPly, OneChannelHasRiskAndSeveralHaveTheirNamesPlusTheLowest) {
  voxtrav::postprocess::RiskFrame frame;
  ASSERT_TRUE(frame.Plan(10, 2).ok());
  frame.count = 2;
  frame.keys[0] = {1, 2, 3};
  frame.keys[1] = {-1, 0, 5};
  frame.Risk(0, 0) = 0.75f;
  frame.Risk(0, 1) = 0.5f;
  frame.Risk(1, 0) = 0.0f;
  frame.Risk(1, 1) = 1.0f;
  frame.pose_ns = 1234;
  RiskSnapshot two;
  ASSERT_TRUE(two.Plan(10, 2).ok());
  ASSERT_TRUE(two.Capture(frame).ok());
  std::string bytes;
  ASSERT_TRUE(EncodeRiskPly(two, {"risk_orientation_0", "risk_orientation_1"}, "odom", &bytes).ok());
  EXPECT_NE(bytes.find("comment frame_id odom\ncomment stamp_ns 1234\n"), std::string::npos);
  std::vector<std::string> names;
  std::vector<std::vector<float>> rows;
  ParsePly(bytes, &names, &rows);
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "risk_orientation_0",
                                             "risk_orientation_1", "risk"}));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0], (std::vector<float>{0.15f, 0.25f, 0.35f, 0.75f, 0.5f, 0.5f}));
  EXPECT_EQ(rows[1], (std::vector<float>{-0.05f, 0.05f, 0.55f, 0.0f, 1.0f, 0.0f}));
  EXPECT_FALSE(EncodeRiskPly(two, {"risk"}, "odom", &bytes).ok());

  voxtrav::postprocess::RiskFrame f1;
  ASSERT_TRUE(f1.Plan(10, 1).ok());
  f1.count = 1;
  f1.keys[0] = {0, 0, 0};
  f1.Risk(0, 0) = 0.3f;
  RiskSnapshot one;
  ASSERT_TRUE(one.Plan(10, 1).ok());
  ASSERT_TRUE(one.Capture(f1).ok());
  ASSERT_TRUE(EncodeRiskPly(one, {"risk"}, "odom", &bytes).ok());
  names.clear();
  rows.clear();
  ParsePly(bytes, &names, &rows);
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "risk"}));
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_FLOAT_EQ(rows[0][3], 0.3f);
}

}  // namespace

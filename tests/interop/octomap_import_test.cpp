// ImportOctomap / ImportOctomapFromMemory: crafted files are refused with their reason before
// liboctomap or the map sees them (the map stays empty); data/octomap/geb079.bt imports to exactly
// the map it gave before the validator existed (digests recorded at commit 2ba8fa2 with the
// importer that handed the file straight to liboctomap's reader); limits are honoured.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include "octomap_bytes.hpp"
#include "voxtrav/interop/octomap_interop.hpp"
#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "temp_path.hpp"

#ifndef VOXTRAV_OCTOMAP_DATA_DIR
#error "VOXTRAV_OCTOMAP_DATA_DIR must be defined"
#endif

namespace voxtrav::interop {
namespace {

using map::MapConfig;
using map::OccupancyMap;
using map::VoxelKey;
using test::BtFile;
using test::Refusal;

const std::string kGeb079 = std::string(VOXTRAV_OCTOMAP_DATA_DIR) + "/geb079.bt";

// FNV-1a 64 over the known voxels sorted by key: (x, y, z, raw log-odds) as little-endian int32.
std::uint64_t MapDigest(const OccupancyMap& m, std::size_t* known) {
  std::vector<std::tuple<int, int, int, int>> v;
  m.ForEachKnownVoxel(
      [&](const VoxelKey& k, std::int16_t raw) { v.emplace_back(k.x, k.y, k.z, raw); });
  std::sort(v.begin(), v.end());
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](std::int32_t x) {
    for (int i = 0; i < 4; ++i) {
      h ^= (static_cast<std::uint32_t>(x) >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  for (const auto& [x, y, z, r] : v) {
    mix(x);
    mix(y);
    mix(z);
    mix(r);
  }
  *known = v.size();
  return h;
}

MapConfig ImportConfig(double resolution_m, std::size_t budget_mb = 160) {
  MapConfig c;
  c.num_threads = 1;
  c.resolution_m = resolution_m;
  c.memory_budget_bytes = budget_mb << 20;
  // No scans here: keep the fixed integration scratch small.
  c.max_rays_per_scan = 1024;
  c.max_range_m = 1.0;
  c.max_origin_spread_m = 0.1;
  return c;
}

std::size_t Known(const OccupancyMap& m) {
  std::size_t n = 0;
  m.ForEachKnownVoxel([&](const VoxelKey&, std::int16_t) { ++n; });
  return n;
}

TEST(InteropOctomapImport, Geb079ImportsAsBeforeTheValidator) {
  if (!std::ifstream(kGeb079).good()) GTEST_SKIP() << kGeb079 << " not present";
  struct Case {
    double r;
    std::size_t written, known;
    std::uint64_t digest;
  };
  // Recorded with the previous importer (liboctomap's reader on the path, same resampling).
  const Case cases[] = {{0.1, 773022, 608568, 0x1a7e4d7750dd2197ull},
                        {0.05, 4649414, 4649414, 0xfba793c7daee25ddull},
                        {0.2, 449925, 92442, 0x509a36ddba4239bfull}};
  const std::string bytes = test::ReadAll(kGeb079);
  for (const Case& c : cases) {
    for (bool from_memory : {false, true}) {
      OccupancyMap map;
      ASSERT_TRUE(map.Plan(ImportConfig(c.r)).ok());
      ImportStats stats;
      const Status st = from_memory ? ImportOctomapFromMemory(bytes, &map, &stats)
                                    : ImportOctomap(kGeb079, &map, &stats);
      ASSERT_TRUE(st.ok()) << st.message();
      EXPECT_DOUBLE_EQ(stats.file_resolution_m, 0.08);
      EXPECT_EQ(stats.nodes, 532566u);
      EXPECT_EQ(stats.leaves, 428144u);
      EXPECT_EQ(stats.voxels_written, c.written);
      std::size_t known = 0;
      EXPECT_EQ(MapDigest(map, &known), c.digest) << "r " << c.r << " memory " << from_memory;
      EXPECT_EQ(known, c.known);
    }
  }
  // The same tree as a full .ot (written by liboctomap) gives the same map as the .bt did.
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(kGeb079));
  const std::string ot = test::WriteOt(tree);
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(ImportConfig(0.1)).ok());
  ImportStats stats;
  const Status st = ImportOctomapFromMemory(ot, &map, &stats);
  ASSERT_TRUE(st.ok()) << st.message();
  std::size_t known = 0;
  EXPECT_EQ(MapDigest(map, &known), 0x1a7e4d7750dd2197ull);
  EXPECT_EQ(stats.leaves, 428144u);
}

TEST(InteropOctomapImport, CraftedFilesAreRefusedWithTheirReasonBeforeTheMapIsTouched) {
  const std::string geb = std::ifstream(kGeb079).good() ? test::ReadAll(kGeb079) : std::string();
  std::vector<Refusal> cases = {
      {"bad header",
       "# Octomap OcTree\nid OcTree\nsize 2\nres 0.1\ndata\n" + std::string("\x08\x00", 2),
       StatusCode::kCorrupt, "octomap import: not an OctoMap OcTree file"},
      {"NaN res", BtFile("id OcTree\nsize 2\nres nan\n", {0x08, 0x00}), StatusCode::kCorrupt,
       "octomap import: res nan m is outside [0.001, 10] m"},
      {"res 1e300", BtFile("id OcTree\nsize 2\nres 1e300\n", {0x08, 0x00}), StatusCode::kCorrupt,
       "octomap import: res 1e+300 m is outside [0.001, 10] m"},
      {"negative res", BtFile("id OcTree\nsize 2\nres -0.08\n", {0x08, 0x00}),
       StatusCode::kCorrupt, "octomap import: res -0.08 m is outside [0.001, 10] m"},
      {"oversize node count", BtFile("id OcTree\nsize 4000000000\nres 0.1\n", {0x08, 0x00}),
       StatusCode::kBudgetExceeded, "size 4000000000 nodes is above the configured maximum"},
      {"node count the bytes cannot hold", BtFile("id OcTree\nsize 10\nres 0.1\n", {0x08, 0x00}),
       StatusCode::kCorrupt, "size 10 nodes cannot fit in the 2 bytes after the header"},
      {"other tree type", BtFile("id ColorOcTree\nsize 2\nres 0.1\n", {0x08, 0x00}),
       StatusCode::kUnsupported, "tree type 'ColorOcTree'"},
  };
  if (!geb.empty()) {
    cases.push_back({"truncated stream", geb.substr(0, geb.size() - 1), StatusCode::kCorrupt,
                     "octomap import: tree data truncated at byte " +
                         std::to_string(geb.size() - 2)});
    cases.push_back({"truncated by half", geb.substr(0, geb.size() / 2), StatusCode::kCorrupt,
                     "cannot fit in the"});
  }
  for (const Refusal& c : cases) {
    OccupancyMap map;
    ASSERT_TRUE(map.Plan(ImportConfig(0.1, 8)).ok());
    ImportStats stats;
    stats.leaves = 12345;
    test::ExpectRefused(c, ImportOctomapFromMemory(c.bytes, &map, &stats));
    EXPECT_EQ(Known(map), 0u) << c.what;
    EXPECT_EQ(stats.leaves, 12345u) << c.what << ": stats written on failure";
  }
  // Through a file: the path is named.
  const std::string path = voxtrav::test::TempPath("interop_nan_res.bt");
  {
    std::ofstream out(path, std::ios::binary);
    out << cases[1].bytes;
  }
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(ImportConfig(0.1, 8)).ok());
  const Status st = ImportOctomap(path, &map);
  EXPECT_EQ(st.code(), StatusCode::kCorrupt);
  EXPECT_NE(std::string(st.message()).find("octomap import: " + path + ": res nan m"),
            std::string::npos)
      << st.message();
  EXPECT_EQ(ImportOctomap(path + ".missing", &map).code(), StatusCode::kNotFound);
  EXPECT_EQ(ImportOctomapFromMemory(cases[1].bytes, nullptr).code(), StatusCode::kInvalidArgument);
  std::remove(path.c_str());
}

TEST(InteropOctomapImport, LimitsAreHonoured) {
  if (!std::ifstream(kGeb079).good()) GTEST_SKIP() << kGeb079 << " not present";
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(ImportConfig(0.1)).ok());
  OctomapLimits limits;
  limits.max_nodes = 500000;  // geb079 has 532,566
  Status st = ImportOctomapFromMemory(test::ReadAll(kGeb079), &map, nullptr, limits);
  EXPECT_EQ(st.code(), StatusCode::kBudgetExceeded) << st.message();
  // A file larger than the limits can describe is refused before it is read.
  limits.max_nodes = 1000;
  limits.max_header_bytes = 4096;
  st = ImportOctomap(kGeb079, &map, nullptr, limits);
  EXPECT_EQ(st.code(), StatusCode::kBudgetExceeded) << st.message();
  EXPECT_NE(std::string(st.message()).find("above the 9096"), std::string::npos) << st.message();
  limits = OctomapLimits{};
  limits.max_resolution_m = 0.05;  // geb079 is at 0.08 m
  st = ImportOctomap(kGeb079, &map, nullptr, limits);
  EXPECT_EQ(st.code(), StatusCode::kCorrupt) << st.message();
  EXPECT_EQ(Known(map), 0u);
}

TEST(InteropOctomapImport, AHugeLeafEndsAtTheMapsBudgetNotInAHang) {
  // A root without children: one occupied cube of edge 2^16 * 10 m. The map refuses it once its
  // pool is full (or its key range is left), after about pool-size writes.
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(ImportConfig(0.1, 4)).ok());
  const Status st =
      ImportOctomapFromMemory(BtFile("id OcTree\nsize 1\nres 10\n", {0x00, 0x00}), &map);
  EXPECT_TRUE(st.code() == StatusCode::kOutOfRange || st.code() == StatusCode::kBudgetExceeded)
      << st.message();
  // At res 1 mm the same root is a 65.536 m cube: more bricks than a 4 MB map has.
  OccupancyMap small;
  ASSERT_TRUE(small.Plan(ImportConfig(0.1, 4)).ok());
  const Status st2 =
      ImportOctomapFromMemory(BtFile("id OcTree\nsize 1\nres 0.001\n", {0x00, 0x00}), &small);
  EXPECT_EQ(st2.code(), StatusCode::kBudgetExceeded) << st2.message();
  // An empty tree imports as nothing.
  ImportStats stats;
  ASSERT_TRUE(
      ImportOctomapFromMemory(BtFile("id OcTree\nsize 0\nres 0.1\n", {}), &small, &stats).ok());
  EXPECT_EQ(stats.leaves, 0u);
}

TEST(InteropOctomapImport, SmallTreesImportTheirLeaves) {
  // The sim reader's hand-made tree (tests/sim_pipeline/labels): from the root down child 7 then
  // child 0 to the last level, where children 0 and 3 are occupied leaves and 1 a free one.
  const std::string two_leaves = [] {
    std::string s = "# Octomap OcTree binary file\nid OcTree\nsize 19\nres 0.08\ndata\n";
    s += std::string("\x00\xC0", 2);
    for (int d = 1; d < 15; ++d) s += std::string("\x03\x00", 2);
    s += std::string("\x86\x00", 2);  // children 0 and 3 occupied, 1 free
    return s;
  }();
  OccupancyMap map;
  ASSERT_TRUE(map.Plan(ImportConfig(0.1, 4)).ok());
  ImportStats stats;
  const Status st = ImportOctomapFromMemory(two_leaves, &map, &stats);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(stats.nodes, 19u);
  EXPECT_EQ(stats.leaves, 3u);
  // Leaf centres (k - 32768 + 0.5) * 0.08: (0.04, 0.04, 0.04), (0.12, 0.04, 0.04) free,
  // (0.12, 0.12, 0.04); voxels at 0.1 m: (0,0,0) occupied, (1,0,0) free, (1,1,0) occupied.
  EXPECT_EQ(map.State(VoxelKey{0, 0, 0}), map::VoxelState::kOccupied);
  EXPECT_EQ(map.State(VoxelKey{1, 0, 0}), map::VoxelState::kFree);
  EXPECT_EQ(map.State(VoxelKey{1, 1, 0}), map::VoxelState::kOccupied);
  EXPECT_EQ(Known(map), 3u);
}

}  // namespace
}  // namespace voxtrav::interop

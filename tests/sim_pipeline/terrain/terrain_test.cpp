// Terrain generation: determinism per seed, object counts scaled with area, diameters, floating
// fraction, every library object, ground modes and the scene file round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

#include "voxtrav/sim/terrain/terrain.hpp"
#include "temp_path.hpp"

namespace vl = voxtrav::sim::labels;

namespace {
bool SameScene(const vl::TerrainScene& a, const vl::TerrainScene& b) {
  if (a.primitives.size() != b.primitives.size() || a.objects.size() != b.objects.size()) return false;
  if (a.ground.nx() != b.ground.nx() || a.ground.ny() != b.ground.ny()) return false;
  for (int iy = 0; iy < a.ground.ny(); ++iy) {
    for (int ix = 0; ix < a.ground.nx(); ++ix) {
      if (a.ground.vertex(ix, iy) != b.ground.vertex(ix, iy)) return false;
    }
  }
  for (std::size_t i = 0; i < a.primitives.size(); ++i) {
    const auto& p = a.primitives[i];
    const auto& q = b.primitives[i];
    if (p.shape != q.shape || p.size != q.size || !(p.T_world_prim.matrix() == q.T_world_prim.matrix())) return false;
  }
  return true;
}
}  // namespace

TEST(sim_pipeline_terrain, DeterministicPerSeed) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 16.0;
  vl::TerrainScene a, b, other;
  ASSERT_TRUE(vl::GenerateTerrain(c, 11, &a).ok());
  ASSERT_TRUE(vl::GenerateTerrain(c, 11, &b).ok());
  ASSERT_TRUE(vl::GenerateTerrain(c, 12, &other).ok());
  EXPECT_TRUE(SameScene(a, b));
  EXPECT_FALSE(SameScene(a, other));
}

TEST(sim_pipeline_terrain, CountsDiametersAndFloatingFollowTheConfig) {
  vl::TerrainConfig c;  // 32 x 32 m: 300..1000 objects
  vl::TerrainScene s;
  ASSERT_TRUE(vl::GenerateTerrain(c, 3, &s).ok());
  EXPECT_GE(s.objects.size(), 300u);
  EXPECT_LE(s.objects.size(), 1000u);
  int floating = 0, small = 0, large = 0;
  std::set<int> types;
  for (const auto& o : s.objects) {
    floating += o.float_height > 0.0;
    EXPECT_LE(o.float_height, 3.0);
    EXPECT_GE(o.scale, 0.5);
    EXPECT_LE(o.scale, 1.5);
    small += o.diameter < 0.6;
    large += o.diameter > 3.0;
    types.insert(static_cast<int>(o.type));
  }
  const double frac = static_cast<double>(floating) / static_cast<double>(s.objects.size());
  EXPECT_GT(frac, 0.05);
  EXPECT_LT(frac, 0.16);
  EXPECT_GT(small, large);  // spawn probability falls with diameter
  EXPECT_EQ(types.size(), static_cast<std::size_t>(vl::ObjectType::kCount));
  // Area scaling: an 8 x 8 m patch holds 1/16 of the count.
  c.size_x = c.size_y = 8.0;
  ASSERT_TRUE(vl::GenerateTerrain(c, 3, &s).ok());
  EXPECT_GE(s.objects.size(), 18u);
  EXPECT_LE(s.objects.size(), 63u);
}

TEST(sim_pipeline_terrain, SteppedGroundIsQuantised) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 8.0;
  c.ground_mode = vl::GroundMode::kStepped;
  c.step_height = 0.2;
  c.min_objects = c.max_objects = 0;
  vl::TerrainScene s;
  ASSERT_TRUE(vl::GenerateTerrain(c, 5, &s).ok());
  std::set<long> levels;
  for (int iy = 0; iy < s.ground.ny(); ++iy) {
    for (int ix = 0; ix < s.ground.nx(); ++ix) {
      const double h = s.ground.vertex(ix, iy) / 0.2;
      EXPECT_NEAR(h, std::round(h), 1e-9);
      levels.insert(std::lround(h));
    }
  }
  EXPECT_GE(levels.size(), 2u);
}

TEST(sim_pipeline_terrain, EveryLibraryObjectBuilds) {
  for (int t = 0; t < static_cast<int>(vl::ObjectType::kCount); ++t) {
    std::vector<vl::Primitive> prims;
    std::uint64_t rng = 9;
    const double d = vl::AppendObject(static_cast<vl::ObjectType>(t), 2.0, 1.0, 0.3, Eigen::Vector3d(1, 2, 0.5), &rng, &prims);
    EXPECT_FALSE(prims.empty()) << vl::ObjectTypeName(static_cast<vl::ObjectType>(t));
    EXPECT_GT(d, 0.1) << vl::ObjectTypeName(static_cast<vl::ObjectType>(t));
    EXPECT_LT(d, 6.0) << vl::ObjectTypeName(static_cast<vl::ObjectType>(t));
    // Rocks, spheres and ramps may be partly embedded, pipes may hang at height; built structures
    // stand exactly on the ground.
    const auto type = static_cast<vl::ObjectType>(t);
    const bool embedded = type == vl::ObjectType::kRock || type == vl::ObjectType::kSphere || type == vl::ObjectType::kRamp;
    double lo = 1e300, hi = -1e300;
    for (const auto& p : prims) {
      lo = std::min(lo, p.WorldBounds().min().z());
      hi = std::max(hi, p.WorldBounds().max().z());
    }
    EXPECT_GT(hi, 0.5) << vl::ObjectTypeName(type);
    if (embedded) {
      EXPECT_GE(lo, 0.5 - 1.0) << vl::ObjectTypeName(type);
    } else if (type == vl::ObjectType::kPipe) {  // on the ground or at height
      EXPECT_GE(lo, 0.5 - 1e-6);
    } else {
      EXPECT_NEAR(lo, 0.5, 1e-6) << vl::ObjectTypeName(type);
    }
  }
}

TEST(sim_pipeline_terrain, SceneFileRoundTripsExactly) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 8.0;
  vl::TerrainScene s, back;
  ASSERT_TRUE(vl::GenerateTerrain(c, 21, &s).ok());
  const std::string path = voxtrav::test::TempPath("labels_scene.txt");
  ASSERT_TRUE(vl::SaveScene(s, path).ok());
  const voxtrav::Status st = vl::LoadScene(path, &back);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_TRUE(SameScene(s, back));
  EXPECT_EQ(back.seed, 21u);
  EXPECT_EQ(vl::LoadScene("/nonexistent", &back).code(), voxtrav::StatusCode::kNotFound);
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("voxtrav-scene 1\nseed x\n", f);
    std::fclose(f);
  }
  EXPECT_EQ(vl::LoadScene(path, &back).code(), voxtrav::StatusCode::kCorrupt);
}

TEST(sim_pipeline_terrain, SceneParserRefusesHostileText) {
  // Inputs that once allocated gigabytes from a few bytes, overflowed, or were accepted wrongly.
  const std::string head = "voxtrav-scene 1\nseed 1\nsize 0x1p+2 0x1p+2\n";
  const char* bad[] = {
      "ground none\nobjects 10000000\n",                               // 10 M objects, 1 GB, from 40 bytes
      "ground none\nobjects 0\nprimitives 100000000\n",               // 100 M primitives
      "ground 0 0 0x1p-3 4294967296 4294967296\n",                      // nx * ny overflows 32 bits
      "ground 0 0 0x1p-3 9223372036854775807 9223372036854775807\n",    // and 64 bits
      "ground 0 0 0x1p-3 100000 100000\n0 0\n",                        // 1e10 heights promised, 4 given
      "ground 0x1p+1023 0 0x1p+1023 3 3\n0 0 0 0 0 0 0 0 0\nobjects 0\nprimitives 0\nend\n",  // extent inf
      "ground none\nobjects 1\n0 0 0 0 0 1 1 0 5 1\nprimitives 0\nend\n",  // primitives 5..5 of 0
      "ground none\nobjects 0\nprimitives 1\n0 0 0 0 0 -1 0 0 0 1 0 0 0 1 1 1 1\nend\n",  // a reflection
      "ground none\nobjects 1\n0 0 0 0 0 1 1 0 0 1\nprimitives 1\n0 1 0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nend\n",  // object 1 of 1
      "ground none\nobjects -1\n",
  };
  for (const char* tail : bad) {
    vl::TerrainScene s;
    const voxtrav::Status st = vl::ParseScene(head + tail, &s, "hostile");
    EXPECT_EQ(st.code(), voxtrav::StatusCode::kCorrupt) << tail << ": " << st.message();
  }
  vl::TerrainScene s;
  EXPECT_EQ(vl::ParseScene("voxtrav-scene 1\nseed -1\n", &s).code(), voxtrav::StatusCode::kCorrupt);
  EXPECT_EQ(vl::ParseScene("voxtrav-scene 2\n", &s).code(), voxtrav::StatusCode::kUnsupported);
  // The largest seed round-trips (it was read as a signed 64-bit number and clamped).
  s.seed = 18446744073709551615ull;
  s.size_x = s.size_y = 4.0;
  vl::TerrainScene back;
  const voxtrav::Status st = vl::ParseScene(vl::FormatScene(s), &back);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(back.seed, s.seed);
}

TEST(sim_pipeline_terrain, RejectsBadConfig) {
  vl::TerrainConfig c;
  c.max_objects = 10;
  c.min_objects = 20;
  vl::TerrainScene s;
  EXPECT_EQ(vl::GenerateTerrain(c, 1, &s).code(), voxtrav::StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_terrain, RaycastSceneMatchesPrimitives) {
  vl::TerrainScene s;
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-4, -4, 4, 4, 0.1, [](double, double) { return 0.0; }, &s.ground).ok());
  std::uint64_t rng = 1;
  vl::AppendObject(vl::ObjectType::kTable, 2.0, 1.0, 0.0, Eigen::Vector3d::Zero(), &rng, &s.primitives);
  voxtrav::sim::Scene scene;
  ASSERT_TRUE(s.BuildRaycastScene(&scene).ok());
  voxtrav::sim::Hit hit;
  ASSERT_TRUE(scene.Raycast(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, -1), 0.0, 10.0, &hit));
  // The table top's upper face.
  double top = -1;
  for (const auto& p : s.primitives) top = std::max(top, p.WorldBounds().max().z());
  EXPECT_NEAR(hit.point.z(), top, 1e-6);
}

// Training and validation libraries are disjoint: the train library never places a capsule, arch
// or tunnel (validation sees them), and the two libraries draw every shape parameter from
// disjoint bands. (kAll keeps the scenes of the code before libraries: the golden pipeline digests
// of the generated demo terrain pin that.)
TEST(sim_pipeline_terrain, TrainAndHeldOutLibrariesAreDisjoint) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 32.0;
  std::set<vl::ObjectType> seen_train, seen_heldout;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    vl::TerrainScene tr, ho;
    c.library = vl::ObjectLibrary::kTrain;
    ASSERT_TRUE(vl::GenerateTerrain(c, seed, &tr).ok());
    c.library = vl::ObjectLibrary::kHeldOut;
    ASSERT_TRUE(vl::GenerateTerrain(c, seed, &ho).ok());
    for (const auto& o : tr.objects) seen_train.insert(o.type);
    for (const auto& o : ho.objects) seen_heldout.insert(o.type);
  }
  for (vl::ObjectType t : {vl::ObjectType::kCapsule, vl::ObjectType::kArch, vl::ObjectType::kTunnel}) {
    EXPECT_EQ(seen_train.count(t), 0u) << vl::ObjectTypeName(t);
    EXPECT_EQ(seen_heldout.count(t), 1u) << vl::ObjectTypeName(t);
    EXPECT_FALSE(vl::LibraryHas(vl::ObjectLibrary::kTrain, t));
    EXPECT_TRUE(vl::LibraryHas(vl::ObjectLibrary::kHeldOut, t));
  }
  EXPECT_GE(seen_train.size(), 10u);

  // Parameter bands: a stairs' rise is U(0.08, 0.25); train rises fall in even eighths, held-out
  // rises in odd eighths of that range.
  for (auto lib : {vl::ObjectLibrary::kTrain, vl::ObjectLibrary::kHeldOut}) {
    for (std::uint64_t s = 0; s < 64; ++s) {
      std::uint64_t rng = s;
      std::vector<vl::Primitive> prims;
      vl::AppendObject(vl::ObjectType::kStairs, 3.0, 1.0, 0.0, Eigen::Vector3d::Zero(), &rng, &prims, lib);
      ASSERT_FALSE(prims.empty());
      const double rise = prims[0].size.z();  // the first step's height is one rise
      const int eighth = static_cast<int>(std::floor((rise - 0.08) / (0.25 - 0.08) * 8.0));
      EXPECT_EQ(eighth % 2, lib == vl::ObjectLibrary::kHeldOut ? 1 : 0) << "rise " << rise;
    }
  }
}

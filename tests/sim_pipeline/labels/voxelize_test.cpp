// Voxelizer against brute force: every voxel's verdict is compared with a dense point sampling of
// the voxel (a sample inside the solid forces "occupied"; "occupied" requires a sample within the
// sampling spacing of the solid), for each primitive in random poses, triangles and the ground;
// and a 32 m patch within the time budget.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "voxtrav/sim/labels/voxelize.hpp"
#include "temp_path.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

// Minimum signed distance of the primitive over an n^3 sample lattice of the cube (corners
// included).
double MinSampledSd(const vl::Primitive& p, const Eigen::Vector3d& c, double h, int n) {
  double best = 1e300;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d q = c + h * Eigen::Vector3d(-1 + 2.0 * i / (n - 1), -1 + 2.0 * j / (n - 1), -1 + 2.0 * k / (n - 1));
        best = std::min(best, p.SignedDistance(q));
      }
    }
  }
  return best;
}

vl::Primitive RandomPrimitive(vl::Shape shape, std::uint64_t* rng) {
  vl::Primitive p;
  p.shape = shape;
  const Eigen::Quaterniond q(vl::UniformRange(rng, -1, 1), vl::UniformRange(rng, -1, 1), vl::UniformRange(rng, -1, 1),
                             vl::UniformRange(rng, -1, 1));
  p.T_world_prim.linear() = q.normalized().toRotationMatrix();
  p.T_world_prim.translation() = Eigen::Vector3d(vl::UniformRange(rng, -0.05, 0.05), vl::UniformRange(rng, -0.05, 0.05),
                                                 vl::UniformRange(rng, -0.05, 0.05));
  p.size = Eigen::Vector3d(vl::UniformRange(rng, 0.05, 0.4), vl::UniformRange(rng, 0.05, 0.6), vl::UniformRange(rng, 0.05, 0.4));
  return p;
}

}  // namespace

TEST(sim_pipeline_labels_voxelize, PrimitiveTestsAgreeWithBruteForce) {
  std::uint64_t rng = 77;
  const double h = 0.05;
  const int n = 9;
  const double spacing = 2 * h / (n - 1);
  for (int s = 0; s < 4; ++s) {
    const vl::Shape shape = static_cast<vl::Shape>(s);
    int occupied = 0, checked = 0;
    for (int rep = 0; rep < 6; ++rep) {
      const vl::Primitive p = RandomPrimitive(shape, &rng);
      for (int ix = -8; ix < 8; ++ix) {
        for (int iy = -8; iy < 8; ++iy) {
          for (int iz = -8; iz < 8; ++iz) {
            const Eigen::Vector3d c = 2 * h * Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5);
            const bool exact = vl::CubeIntersectsPrimitive(p, c, h);
            const double sampled = MinSampledSd(p, c, h, n);
            if (sampled <= 0.0) {
              EXPECT_TRUE(exact) << vl::ShapeName(shape) << " voxel " << ix << "," << iy << "," << iz;
            }
            if (exact) {
              EXPECT_LE(sampled, spacing * 0.87 + 1e-9) << vl::ShapeName(shape);
            }
            occupied += exact;
            ++checked;
          }
        }
      }
    }
    std::printf("%s: %d of %d voxels occupied\n", vl::ShapeName(shape), occupied, checked);
    EXPECT_GT(occupied, 0);
  }
}

TEST(sim_pipeline_labels_voxelize, TriangleTestAgreesWithBruteForce) {
  std::uint64_t rng = 5;
  const double h = 0.05;
  for (int rep = 0; rep < 20; ++rep) {
    Eigen::Vector3d v[3];
    for (auto& x : v) x = Eigen::Vector3d(vl::UniformRange(&rng, -0.4, 0.4), vl::UniformRange(&rng, -0.4, 0.4), vl::UniformRange(&rng, -0.4, 0.4));
    for (int ix = -5; ix < 5; ++ix) {
      for (int iy = -5; iy < 5; ++iy) {
        for (int iz = -5; iz < 5; ++iz) {
          const Eigen::Vector3d c = 2 * h * Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5);
          const bool exact = vl::CubeIntersectsTriangle(c, h, v[0], v[1], v[2]);
          // Brute force: sample the triangle densely; a sample inside the cube forces "occupied".
          bool any = false;
          double best = 1e300;
          for (int a = 0; a <= 60; ++a) {
            for (int b = 0; a + b <= 60; ++b) {
              const Eigen::Vector3d q = v[0] + (v[1] - v[0]) * (a / 60.0) + (v[2] - v[0]) * (b / 60.0);
              const double d = ((q - c).cwiseAbs().array() - h).maxCoeff();
              best = std::min(best, d);
              any = any || d <= 0.0;
            }
          }
          if (any) {
            EXPECT_TRUE(exact);
          }
          if (exact) {
            EXPECT_LE(best, 0.8 / 60.0 + 1e-9);
          }
        }
      }
    }
  }
}

TEST(sim_pipeline_labels_voxelize, GroundSurfaceColumns) {
  vl::TerrainScene s;
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-2, -2, 2, 2, 0.1, [](double x, double) { return 0.25 * x; }, &s.ground).ok());
  vl::VoxelGrid g;
  ASSERT_TRUE(vl::Voxelize(s, vl::VoxelizeOptions(), &g).ok());
  for (int iy = 0; iy < g.ny; ++iy) {
    for (int ix = 0; ix < g.nx; ++ix) {
      const double x0 = g.origin.x() + ix * g.resolution, x1 = x0 + g.resolution;
      for (int iz = 0; iz < g.nz; ++iz) {
        const double z0 = g.origin.z() + iz * g.resolution, z1 = z0 + g.resolution;
        const bool expect = 0.25 * x1 >= z0 - 1e-9 && 0.25 * x0 <= z1 + 1e-9;
        if (expect != g.Occupied(ix, iy, iz)) {
          // Boundaries exactly on a voxel face may go either way.
          EXPECT_TRUE(std::fabs(0.25 * x1 - z0) < 1e-9 || std::fabs(0.25 * x0 - z1) < 1e-9) << ix << " " << iz;
        }
      }
    }
  }
}

TEST(sim_pipeline_labels_voxelize, ThreadsGiveTheSameGrid) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 12.0;
  vl::TerrainScene s;
  ASSERT_TRUE(vl::GenerateTerrain(c, 4, &s).ok());
  vl::VoxelGrid a, b;
  vl::VoxelizeOptions o;
  ASSERT_TRUE(vl::Voxelize(s, o, &a).ok());
  o.threads = 3;
  ASSERT_TRUE(vl::Voxelize(s, o, &b).ok());
  EXPECT_EQ(a.occupancy, b.occupancy);
}

TEST(sim_pipeline_labels_voxelize, Patch32mWithinBudget) {
  vl::TerrainConfig c;
  vl::TerrainScene s;
  ASSERT_TRUE(vl::GenerateTerrain(c, 8, &s).ok());
  vl::VoxelGrid g;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(vl::Voxelize(s, vl::VoxelizeOptions(), &g).ok());
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("32 m patch: %zu objects, %zu primitives, grid %d x %d x %d, %zu occupied, %.3f s\n", s.objects.size(),
              s.primitives.size(), g.nx, g.ny, g.nz, g.CountOccupied(), sec);
  EXPECT_LT(sec, 2.0);
  EXPECT_EQ(g.nx, 320);
}

TEST(sim_pipeline_labels_voxelize, MeshFileSurfaceMatchesTheSolid) {
  // An OBJ cube read with assimp: its voxels are exactly the box's voxels that touch its surface.
  const std::string path = voxtrav::test::TempPath("labels_cube.obj");
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    const double lo = 0.13, hi = 1.07;
    for (int i = 0; i < 8; ++i) std::fprintf(f, "v %f %f %f\n", (i & 1) ? hi : lo, (i & 2) ? hi : lo, (i & 4) ? hi : lo);
    const int q[6][4] = {{1, 3, 4, 2}, {5, 6, 8, 7}, {1, 2, 6, 5}, {3, 7, 8, 4}, {1, 5, 7, 3}, {2, 4, 8, 6}};
    for (const auto& face : q) std::fprintf(f, "f %d %d %d %d\n", face[0], face[1], face[2], face[3]);
    std::fclose(f);
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<std::uint32_t, 3>> tris;
  const voxtrav::Status st = vl::LoadMeshTriangles(path, Eigen::Isometry3d::Identity(), 1.0, &v, &tris);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(tris.size(), 12u);
  vl::VoxelGrid g;
  g.resolution = 0.1;
  g.nx = g.ny = g.nz = 14;
  g.occupancy.assign(14 * 14 * 14, 0);
  vl::VoxelizeTriangles(v, tris, &g);
  vl::Primitive box;
  box.shape = vl::Shape::kBox;
  box.T_world_prim.translation() = Eigen::Vector3d::Constant(0.6);
  box.size = Eigen::Vector3d::Constant(0.94);
  std::size_t n = 0;
  for (int iz = 0; iz < g.nz; ++iz) {
    for (int iy = 0; iy < g.ny; ++iy) {
      for (int ix = 0; ix < g.nx; ++ix) {
        const Eigen::Vector3d c = g.Center(ix, iy, iz);
        const bool touches = vl::CubeIntersectsPrimitive(box, c, 0.05);
        const bool inside = box.SignedDistance(c) < -0.05 * std::sqrt(3.0) ||
                            ((c - box.T_world_prim.translation()).cwiseAbs().array() + 0.05 < 0.47).all();
        EXPECT_EQ(g.Occupied(ix, iy, iz), touches && !inside) << ix << " " << iy << " " << iz;
        n += g.Occupied(ix, iy, iz);
      }
    }
  }
  EXPECT_GT(n, 0u);
  EXPECT_EQ(vl::LoadMeshTriangles("/nonexistent.obj", Eigen::Isometry3d::Identity(), 1.0, &v, &tris).code(),
            voxtrav::StatusCode::kNotFound);
}

TEST(sim_pipeline_labels_voxelize, OctomapBinaryTree) {
  // A hand-made OcTree (format of OcTree::writeBinary): from the root down the first key of the
  // upper half (key 32768 on every axis) to the last level, where leaves 0 and 3 are occupied and
  // leaf 1 is free. By the key convention leaf key k lies at (k - 32768 + 0.5) * res.
  // size: 19 nodes (the root, 15 inner nodes, 3 leaves) in 16 records; the reader checks it.
  const double res = 0.08;
  const std::string path = voxtrav::test::TempPath("labels_tree.bt");
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fprintf(f, "# Octomap OcTree binary file\n# a comment\nid OcTree\nsize 19\nres %g\ndata\n", res);
    const unsigned char root[2] = {0x00, 0xC0};   // child 7: inner
    std::fwrite(root, 1, 2, f);
    for (int d = 1; d < 15; ++d) {
      const unsigned char inner[2] = {0x03, 0x00};  // child 0: inner
      std::fwrite(inner, 1, 2, f);
    }
    const unsigned char last[2] = {0x86, 0x00};   // child 0 occupied, 1 free, 3 occupied
    std::fwrite(last, 1, 2, f);
    std::fclose(f);
  }
  std::vector<vl::OctoLeaf> leaves;
  double got_res = 0.0;
  const voxtrav::Status st = vl::ReadOctomapBinary(path, &leaves, &got_res);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_DOUBLE_EQ(got_res, res);
  ASSERT_EQ(leaves.size(), 2u);
  EXPECT_NEAR((leaves[0].centre - Eigen::Vector3d(0.5, 0.5, 0.5) * res).norm(), 0.0, 1e-9);
  EXPECT_NEAR((leaves[1].centre - Eigen::Vector3d(1.5, 1.5, 0.5) * res).norm(), 0.0, 1e-9);
  EXPECT_NEAR(leaves[0].half, 0.5 * res, 1e-12);
  vl::VoxelGrid g;
  ASSERT_TRUE(vl::VoxelizeOctomap(leaves, res, &g).ok());
  EXPECT_EQ(g.nx, 2);
  EXPECT_EQ(g.ny, 2);
  EXPECT_EQ(g.nz, 1);
  EXPECT_EQ(g.CountOccupied(), 2u);
  EXPECT_TRUE(g.Occupied(0, 0, 0));
  EXPECT_TRUE(g.Occupied(1, 1, 0));
  EXPECT_FALSE(g.Occupied(1, 0, 0));
  // Truncated data and a foreign tree type are refused.
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fprintf(f, "# Octomap OcTree binary file\nid OcTree\nres 0.1\ndata\n");
    std::fputc(0x03, f);
    std::fclose(f);
  }
  EXPECT_EQ(vl::ReadOctomapBinary(path, &leaves, &got_res).code(), voxtrav::StatusCode::kCorrupt);
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fprintf(f, "# Octomap OcTree binary file\nid ColorOcTree\nres 0.1\ndata\n");
    std::fclose(f);
  }
  EXPECT_EQ(vl::ReadOctomapBinary(path, &leaves, &got_res).code(), voxtrav::StatusCode::kUnsupported);
  // The stream overload; a resolution that is not a finite positive length is refused (inf and
  // nan were accepted and gave non-finite leaf centres).
  for (const char* res_text : {"inf", "nan", "0", "-0.1", "1e9", "x"}) {
    std::istringstream in(std::string("# Octomap OcTree binary file\nid OcTree\nres ") + res_text +
                          "\ndata\n" + std::string("\x08\x00", 2));
    EXPECT_EQ(vl::ReadOctomapBinary(in, &leaves, &got_res, "stream").code(), voxtrav::StatusCode::kCorrupt) << res_text;
  }
  std::istringstream ok(std::string("# Octomap OcTree binary file\nid OcTree\nres 0.5\ndata\n") +
                        std::string("\x08\x00", 2));  // root child 1: an occupied leaf of half 2^14 res
  ASSERT_TRUE(vl::ReadOctomapBinary(ok, &leaves, &got_res, "stream").ok());
  ASSERT_EQ(leaves.size(), 1u);
  EXPECT_DOUBLE_EQ(leaves[0].half, 16384.0 * 0.5);
}

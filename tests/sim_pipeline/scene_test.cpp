// Scene ray casting: analytic hits per primitive type (inside starts, rotated poses, grazing rays),
// the triangulated heightfield, meshes loaded with assimp, the life cycle, and the BVH against
// brute force on random scenes.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sim_testing.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim {
namespace {

using test::Pose;

constexpr double kTol = 1e-9;

// Casts with both the BVH and brute force, asserts they agree, and returns the BVH result.
bool Cast(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit* hit,
          double t_min = 0.0, double t_max = 100.0) {
  Hit brute;
  const bool a = s.Raycast(o, d, t_min, t_max, hit);
  const bool b = s.RaycastBruteForce(o, d, t_min, t_max, &brute);
  EXPECT_EQ(test::CompareHits(a, *hit, b, brute), "");
  return a;
}

Scene Single(const std::function<Status(Scene&)>& add) {
  Scene s;
  EXPECT_TRUE(add(s).ok());
  EXPECT_TRUE(s.Build().ok());
  return s;
}

TEST(sim_pipeline_scene, BoxFromOutsideAndInside) {
  Scene s = Single([](Scene& sc) { return sc.AddBox(Pose(1, 2, 3), {2.0, 1.0, 0.5}); });
  Hit h;
  ASSERT_TRUE(Cast(s, {-5, 2, 3}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 5.0, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, kTol);
  EXPECT_NEAR((h.point - Eigen::Vector3d(0, 2, 3)).norm(), 0.0, kTol);
  EXPECT_EQ(h.object, 0u);
  // From the centre: exits through each face at the half extent; normal against the ray.
  ASSERT_TRUE(Cast(s, {1, 2, 3}, {0, 0, 1}, &h));
  EXPECT_NEAR(h.distance, 0.25, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, kTol);
  ASSERT_TRUE(Cast(s, {1, 2, 3}, {0, -1, 0}, &h));
  EXPECT_NEAR(h.distance, 0.5, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, 1, 0)).norm(), 0.0, kTol);
  // Misses: beside the box, pointing away.
  EXPECT_FALSE(Cast(s, {-5, 2.6, 3}, {1, 0, 0}, &h));
  EXPECT_FALSE(Cast(s, {-5, 2, 3}, {-1, 0, 0}, &h));
}

TEST(sim_pipeline_scene, RotatedBox) {
  const Eigen::Isometry3d T = Pose(0.5, -1.0, 2.0, 0.7, -0.4, 1.1);
  Scene s = Single([&](Scene& sc) { return sc.AddBox(T, {1.0, 2.0, 3.0}); });
  const Eigen::Matrix3d R = T.linear();
  // Along each local axis from 10 m out: hits the face at the half extent.
  const double half[3] = {0.5, 1.0, 1.5};
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {1.0, -1.0}) {
      Eigen::Vector3d local = Eigen::Vector3d::Zero();
      local[axis] = sign;
      const Eigen::Vector3d o = T * (10.0 * local);
      const Eigen::Vector3d d = -(R * local);
      Hit h;
      ASSERT_TRUE(Cast(s, o, d, &h)) << axis << " " << sign;
      EXPECT_NEAR(h.distance, 10.0 - half[axis], 1e-9);
      EXPECT_NEAR((h.normal - R * local).norm(), 0.0, 1e-9);
      // From inside the box, off-centre, towards the same face.
      const Eigen::Vector3d inside = T * Eigen::Vector3d(0.1, -0.2, 0.3);
      const Eigen::Vector3d inside_local(0.1, -0.2, 0.3);
      ASSERT_TRUE(Cast(s, inside, R * local, &h));
      EXPECT_NEAR(h.distance, half[axis] - sign * inside_local[axis], 1e-9);
      EXPECT_NEAR((h.normal + R * local).norm(), 0.0, 1e-9);
    }
  }
}

TEST(sim_pipeline_scene, GrazingRays) {
  Scene s = Single([](Scene& sc) {
    VOXTRAV_RETURN_IF_ERROR(sc.AddBox(Pose(0, 0, 0), {2.0, 2.0, 0.5}));
    return sc.AddSphere(Pose(0, 10, 0), 1.0);
  });
  Hit h;
  // Along the box's top face plane (z = 0.25): the closed box is hit at its edge; just above
  // misses.
  ASSERT_TRUE(Cast(s, {-5, 0, 0.25}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 4.0, kTol);
  EXPECT_FALSE(Cast(s, {-5, 0, 0.25 + 1e-7}, {1, 0, 0}, &h));
  // Tangent to the sphere: touching counts, 1e-6 outside misses.
  ASSERT_TRUE(Cast(s, {-5, 10, 1.0}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 5.0, 1e-6);
  EXPECT_FALSE(Cast(s, {-5, 10, 1.0 + 1e-6}, {1, 0, 0}, &h));
  // A ray lying in a side face plane hits the box where it enters the face's slab.
  ASSERT_TRUE(Cast(s, {1.0, -5, 0}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 4.0, kTol);
}

TEST(sim_pipeline_scene, SphereInsideAndOutside) {
  Scene s = Single([](Scene& sc) { return sc.AddSphere(Pose(1, 1, 1), 0.5); });
  std::mt19937_64 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d d = test::RandomUnit(rng);
    Hit h;
    ASSERT_TRUE(Cast(s, {1, 1, 1}, d, &h));
    EXPECT_NEAR(h.distance, 0.5, 1e-9);
    EXPECT_NEAR((h.normal + d).norm(), 0.0, 1e-9);
    ASSERT_TRUE(Cast(s, Eigen::Vector3d(1, 1, 1) - 3.0 * d, d, &h));
    EXPECT_NEAR(h.distance, 2.5, 1e-9);
    EXPECT_NEAR((h.normal + d).norm(), 0.0, 1e-9);
  }
}

TEST(sim_pipeline_scene, CylinderSidesCapsAndRotation) {
  // Axis along world x (pitch 90 deg), radius 0.5, height 2.
  const Eigen::Isometry3d T = Pose(0, 0, 1, 0.0, 0.5 * test::kPi, 0.0);
  Scene s = Single([&](Scene& sc) { return sc.AddCylinder(T, 0.5, 2.0); });
  Hit h;
  // Side from above.
  ASSERT_TRUE(Cast(s, {0.3, 0, 5}, {0, 0, -1}, &h));
  EXPECT_NEAR(h.distance, 3.5, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, kTol);
  // Cap along the axis.
  ASSERT_TRUE(Cast(s, {-4, 0.2, 1.1}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 3.0, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, kTol);
  // From inside: along the axis to the cap, across to the side.
  ASSERT_TRUE(Cast(s, {0.5, 0, 1}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 0.5, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, kTol);
  ASSERT_TRUE(Cast(s, {0.5, 0, 1}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 0.5, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, kTol);
  // Grazing (exact tangency is decided by rounding in the rotated frame, so 1e-9 m inside and
  // 1e-6 m outside): along the side's top line, parallel to the axis, the ray enters through the
  // cap's rim; across the side, perpendicular to the axis, it touches the side.
  ASSERT_TRUE(Cast(s, {-4, 0, 1.5 - 1e-9}, {1, 0, 0}, &h));
  EXPECT_NEAR(h.distance, 3.0, kTol);
  EXPECT_FALSE(Cast(s, {-4, 0, 1.5 + 1e-6}, {1, 0, 0}, &h));
  ASSERT_TRUE(Cast(s, {0.3, -4, 1.5 - 1e-9}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 4.0, 1e-4);  // sqrt(2 r 1e-9): the chord is ~3e-5 m long
  EXPECT_FALSE(Cast(s, {0.3, -4, 1.5 + 1e-6}, {0, 1, 0}, &h));
  // Parallel to the axis outside the radius misses; beyond the caps misses.
  EXPECT_FALSE(Cast(s, {-4, 0.51, 1}, {1, 0, 0}, &h));
  EXPECT_FALSE(Cast(s, {1.01, 0, 5}, {0, 0, -1}, &h));
  // Oblique entry through the side: analytic circle intersection.
  const Eigen::Vector3d d = Eigen::Vector3d(0, 1, -1).normalized();
  ASSERT_TRUE(Cast(s, {0.2, -2, 3}, d, &h));
  // Local (y, z - 1) along the ray: (-2 + u, 2 - u) with u = t / sqrt(2); |.| = 0.5 at
  // 2 - u = sqrt(0.125), so t = sqrt(2) * (2 - sqrt(0.125)) = 2 sqrt(2) - 0.5.
  EXPECT_NEAR(h.distance, 2.0 * std::sqrt(2.0) - 0.5, 1e-9);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, -1, 1).normalized()).norm(), 0.0, 1e-9);
}

TEST(sim_pipeline_scene, CapsuleEndsAndBody) {
  // Axis along world y (roll 90 deg), radius 0.3, straight segment 1.0: tips at y = +-0.8.
  const Eigen::Isometry3d T = Pose(2, 0, 0.5, 0.0, 0.0, 0.5 * test::kPi);
  Scene s = Single([&](Scene& sc) { return sc.AddCapsule(T, 0.3, 1.0); });
  Hit h;
  ASSERT_TRUE(Cast(s, {2, -5, 0.5}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 4.2, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, kTol);
  ASSERT_TRUE(Cast(s, {2, 0.2, 5}, {0, 0, -1}, &h));
  EXPECT_NEAR(h.distance, 4.2, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, kTol);
  // Hemisphere off-axis: a vertical ray 0.1 m beyond the segment end, 0.2 m off the axis in x.
  ASSERT_TRUE(Cast(s, {2.2, 0.6, 5}, {0, 0, -1}, &h));
  const double dz = std::sqrt(0.09 - 0.04 - 0.01);
  EXPECT_NEAR(h.distance, 4.5 - dz, 1e-9);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(0.2, 0.1, dz).normalized()).norm(), 0.0, 1e-9);
  // From inside.
  ASSERT_TRUE(Cast(s, {2, 0, 0.5}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 0.8, kTol);
  ASSERT_TRUE(Cast(s, {2, 0.7, 0.5}, {0, 0, 1}, &h));
  EXPECT_NEAR(h.distance, std::sqrt(0.09 - 0.04), 1e-9);
  EXPECT_FALSE(Cast(s, {2, 0.81, 5}, {0, 0, -1}, &h));
}

TEST(sim_pipeline_scene, TMinTMaxAreInclusiveLimits) {
  Scene s = Single([](Scene& sc) { return sc.AddBox(Pose(0, 0, 0), {2.0, 2.0, 2.0}); });
  Hit h;
  EXPECT_FALSE(Cast(s, {-5, 0, 0}, {1, 0, 0}, &h, 0.0, 3.9));
  ASSERT_TRUE(Cast(s, {-5, 0, 0}, {1, 0, 0}, &h, 0.0, 4.0));
  EXPECT_NEAR(h.distance, 4.0, kTol);
  // t_min beyond the entry: the exit face is hit.
  ASSERT_TRUE(Cast(s, {-5, 0, 0}, {1, 0, 0}, &h, 4.5, 100.0));
  EXPECT_NEAR(h.distance, 6.0, kTol);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, kTol);
  EXPECT_FALSE(Cast(s, {-5, 0, 0}, {1, 0, 0}, &h, 6.5, 100.0));
  // A miss leaves *out untouched.
  Hit untouched;
  untouched.distance = -7.0;
  EXPECT_FALSE(s.Raycast({-5, 5, 0}, {1, 0, 0}, 0.0, 100.0, &untouched));
  EXPECT_EQ(untouched.distance, -7.0);
}

TEST(sim_pipeline_scene, HeightfieldRampAndBumps) {
  // A plane z = 0.1 x - 0.05 y + 0.3, sampled: the triangles reproduce it exactly.
  auto plane = [](double x, double y) { return 0.1 * x - 0.05 * y + 0.3; };
  Heightfield hf;
  ASSERT_TRUE(Heightfield::Sample(-5, -5, 5, 5, 0.25, plane, &hf).ok());
  EXPECT_EQ(hf.nx(), 41);
  EXPECT_NEAR(hf.x_max(), 5.0, 1e-12);
  Scene s;
  ObjectId ground_id = kNoObject;
  ASSERT_TRUE(s.SetGround(hf, &ground_id).ok());
  ASSERT_TRUE(s.Build().ok());
  EXPECT_EQ(s.kind(ground_id), ObjectKind::kGround);
  EXPECT_EQ(s.triangle_count(), 2u * 40u * 40u);
  const Eigen::Vector3d n_plane = Eigen::Vector3d(-0.1, 0.05, 1.0).normalized();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> xy(-4.5, 4.5);
  for (int i = 0; i < 500; ++i) {
    const double x = xy(rng);
    const double y = xy(rng);
    Hit h;
    ASSERT_TRUE(Cast(s, {x, y, 5.0}, {0, 0, -1}, &h));
    EXPECT_NEAR(h.point.z(), plane(x, y), 1e-5);
    EXPECT_NEAR(h.point.z(), s.GroundHeight(x, y), 1e-5);
    EXPECT_NEAR((h.normal - n_plane).norm(), 0.0, 1e-5);
    // Oblique ray from below-ish: the hit point lies on the plane, the distance is analytic.
    Eigen::Vector3d d(0.3, -0.2, -1.0);
    d.normalize();
    const Eigen::Vector3d o(x, y, plane(x, y) + 1.0);
    ASSERT_TRUE(Cast(s, o, d, &h));
    const double t_analytic = -1.0 / (n_plane.dot(d) / n_plane.z());
    EXPECT_NEAR(h.distance, t_analytic, 2e-5);
    // From below the (two-sided) surface upwards.
    ASSERT_TRUE(Cast(s, {x, y, plane(x, y) - 0.5}, {0, 0, 1}, &h));
    EXPECT_NEAR(h.distance, 0.5, 1e-5);
    EXPECT_NEAR((h.normal + n_plane).norm(), 0.0, 1e-5);
  }

  // A bumpy surface: vertical hits agree with the bilinear height within the documented bound.
  auto bumps = [](double x, double y) { return 0.3 * std::sin(1.3 * x) * std::cos(0.9 * y); };
  Heightfield hb;
  ASSERT_TRUE(Heightfield::Sample(-5, -5, 5, 5, 0.25, bumps, &hb).ok());
  Scene sb;
  ASSERT_TRUE(sb.SetGround(hb).ok());
  ASSERT_TRUE(sb.Build().ok());
  for (int i = 0; i < 500; ++i) {
    const double x = xy(rng);
    const double y = xy(rng);
    Hit h;
    ASSERT_TRUE(Cast(sb, {x, y, 5.0}, {0, 0, -1}, &h));
    const int ix = static_cast<int>(std::floor((x + 5.0) / 0.25));
    const int iy = static_cast<int>(std::floor((y + 5.0) / 0.25));
    const double bound = std::fabs(hb.vertex(ix, iy) + hb.vertex(ix + 1, iy + 1) -
                                   hb.vertex(ix + 1, iy) - hb.vertex(ix, iy + 1)) / 4.0;
    EXPECT_NEAR(h.point.z(), hb.HeightAt(x, y), bound + 1e-5);
    EXPECT_NEAR(h.point.z(), bumps(x, y), 0.01);
  }
}

TEST(sim_pipeline_scene, HeightfieldQueries) {
  Heightfield hf;
  // 3 x 2 vertices at spacing 2 from (1, 1): heights row-major.
  ASSERT_TRUE(Heightfield::Create(1, 1, 2, 3, 2, {0, 1, 2, 1, 2, 5}, &hf).ok());
  EXPECT_DOUBLE_EQ(hf.HeightAt(1, 1), 0.0);
  EXPECT_DOUBLE_EQ(hf.HeightAt(2, 1), 0.5);
  EXPECT_DOUBLE_EQ(hf.HeightAt(2, 2), 1.0);
  EXPECT_DOUBLE_EQ(hf.HeightAt(5, 3), 5.0);
  EXPECT_DOUBLE_EQ(hf.HeightAt(100, 100), 5.0);  // clamped to the border vertex
  EXPECT_DOUBLE_EQ(hf.HeightAt(-100, 1), 0.0);
  const Eigen::Vector2d g = hf.GradientAt(2, 1.5);
  EXPECT_NEAR(g.x(), 0.5, 1e-12);
  EXPECT_NEAR(g.y(), 0.5, 1e-12);
  EXPECT_EQ(hf.GradientAt(100, 1).norm(), 0.0);

  EXPECT_EQ(Heightfield::Create(0, 0, 1, 1, 2, {0, 0}, &hf).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Heightfield::Create(0, 0, 0, 2, 2, {0, 0, 0, 0}, &hf).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Heightfield::Create(0, 0, 1, 2, 2, {0, 0, 0}, &hf).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Heightfield::Create(0, 0, 1, 2, 2, {0, 0, NAN, 0}, &hf).code(),
            StatusCode::kInvalidArgument);
}

// A temporary directory removed at the end of the test.
struct TempDir {
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("voxtrav_sim_test_" + std::to_string(::getpid()) + "_" +
            std::to_string(std::random_device{}()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path path;
};

void WriteFile(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

TEST(sim_pipeline_scene, LoadMeshObjWithPoseAndScale) {
  TempDir dir;
  // A unit cube in millimetres (0..1000), quads (assimp triangulates them).
  const auto obj = dir.path / "cube.obj";
  WriteFile(obj,
            "v 0 0 0\nv 1000 0 0\nv 1000 1000 0\nv 0 1000 0\n"
            "v 0 0 1000\nv 1000 0 1000\nv 1000 1000 1000\nv 0 1000 1000\n"
            "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  Scene s;
  ASSERT_TRUE(s.AddSphere(Pose(0, 0, -10), 0.1).ok());
  ObjectId id = kNoObject;
  const Status st = s.LoadMesh(obj.string(), Pose(3, 0, 0, 0.5 * test::kPi), &id, 0.001);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(id, 1u);
  EXPECT_EQ(s.kind(id), ObjectKind::kMesh);
  EXPECT_EQ(s.triangle_count(), 12u);
  ASSERT_TRUE(s.Build().ok());
  // Yaw 90 deg: the cube occupies x in [2, 3], y in [0, 1], z in [0, 1].
  Hit h;
  ASSERT_TRUE(Cast(s, {0, 0.5, 0.5}, {1, 0, 0}, &h));
  EXPECT_EQ(h.object, id);
  EXPECT_NEAR(h.distance, 2.0, 1e-5);
  EXPECT_NEAR((h.normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, 1e-5);
  ASSERT_TRUE(Cast(s, {2.5, 0.5, 5}, {0, 0, -1}, &h));
  EXPECT_NEAR(h.distance, 4.0, 1e-5);
  // From inside, two-sided triangles are hit on the way out.
  ASSERT_TRUE(Cast(s, {2.5, 0.5, 0.5}, {0, 1, 0}, &h));
  EXPECT_NEAR(h.distance, 0.5, 1e-5);
  EXPECT_FALSE(Cast(s, {3.01, 0.5, 5}, {0, 0, -1}, &h));
}

TEST(sim_pipeline_scene, LoadMeshAsciiStl) {
  TempDir dir;
  const auto stl = dir.path / "tri.stl";
  WriteFile(stl,
            "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 2 0 0\n"
            "   vertex 0 2 0\n  endloop\n endfacet\nendsolid t\n");
  Scene s;
  ObjectId id = kNoObject;
  const Status st = s.LoadMesh(stl.string(), Pose(0, 0, 1), &id);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_TRUE(s.Build().ok());
  Hit h;
  ASSERT_TRUE(Cast(s, {0.5, 0.5, 3}, {0, 0, -1}, &h));
  EXPECT_EQ(h.object, id);
  EXPECT_NEAR(h.distance, 2.0, 1e-6);
  EXPECT_FALSE(Cast(s, {1.5, 1.5, 3}, {0, 0, -1}, &h));  // outside the hypotenuse
}

TEST(sim_pipeline_scene, LoadMeshErrors) {
  TempDir dir;
  Scene s;
  EXPECT_EQ(s.LoadMesh((dir.path / "missing.obj").string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kNotFound);
  EXPECT_EQ(s.LoadMesh(dir.path.string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kNotFound);  // a directory is not a model file
  const auto garbage_stl = dir.path / "garbage.stl";
  std::string bytes = "not a model";
  for (int i = 0; i < 300; ++i) bytes.push_back(static_cast<char>((i * 37) & 0xFF));
  WriteFile(garbage_stl, bytes);
  EXPECT_EQ(s.LoadMesh(garbage_stl.string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kCorrupt);
  const auto garbage_obj = dir.path / "garbage.obj";
  WriteFile(garbage_obj, "this is not\n a wavefront file \x01\x02\x03\n");
  EXPECT_EQ(s.LoadMesh(garbage_obj.string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kCorrupt);
  const auto unknown = dir.path / "model.xyzzy";
  WriteFile(unknown, "v 0 0 0\n");
  EXPECT_EQ(s.LoadMesh(unknown.string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kCorrupt);
  const auto lines_only = dir.path / "lines.obj";
  WriteFile(lines_only, "v 0 0 0\nv 1 0 0\nl 1 2\n");
  EXPECT_EQ(s.LoadMesh(lines_only.string(), Eigen::Isometry3d::Identity()).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(s.LoadMesh(garbage_obj.string(), Eigen::Isometry3d::Identity(), nullptr, 0.0).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(s.object_count(), 0u);
}

TEST(sim_pipeline_scene, TriangleMeshValidation) {
  Scene s;
  const std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}};
  EXPECT_EQ(s.AddTriangleMesh(Eigen::Isometry3d::Identity(), v, {{0, 1, 7}}).code(),
            StatusCode::kInvalidArgument);
  // Only a degenerate (collinear) triangle.
  EXPECT_EQ(s.AddTriangleMesh(Eigen::Isometry3d::Identity(), v, {{0, 1, 3}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(s.object_count(), 0u);
  EXPECT_EQ(s.triangle_count(), 0u);
  ObjectId id = kNoObject;
  ASSERT_TRUE(
      s.AddTriangleMesh(Eigen::Isometry3d::Identity(), v, {{0, 1, 3}, {0, 1, 2}}, &id).ok());
  EXPECT_EQ(id, 0u);
  EXPECT_EQ(s.triangle_count(), 1u);
}

TEST(sim_pipeline_scene, LifeCycleAndValidation) {
  Scene s;
  Hit h;
  EXPECT_FALSE(s.built());
  EXPECT_EQ(s.Build().code(), StatusCode::kInvalidArgument);  // empty
  EXPECT_EQ(s.AddBox(Pose(0, 0, 0), {1, -1, 1}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.AddSphere(Pose(0, 0, 0), 0.0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.AddCylinder(Pose(0, 0, 0), 1.0, NAN).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.AddCapsule(Pose(0, 0, 0), 1.0, -1.0).code(), StatusCode::kInvalidArgument);
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  EXPECT_EQ(s.AddBox(scaled, {1, 1, 1}).code(), StatusCode::kInvalidArgument);
  Eigen::Isometry3d mirrored = Eigen::Isometry3d::Identity();
  mirrored.linear()(0, 0) = -1.0;
  EXPECT_EQ(s.AddSphere(mirrored, 1.0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.SetGround(Heightfield()).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.object_count(), 0u);

  ObjectId a = kNoObject;
  ObjectId b = kNoObject;
  ASSERT_TRUE(s.AddBox(Pose(0, 0, 0), {1, 1, 1}, &a).ok());
  ASSERT_TRUE(s.AddCapsule(Pose(5, 0, 0), 0.5, 0.0, &b).ok());  // length 0: a sphere
  EXPECT_EQ(a, 0u);
  EXPECT_EQ(b, 1u);
  EXPECT_EQ(s.kind(b), ObjectKind::kCapsule);
  EXPECT_STREQ(ObjectKindName(ObjectKind::kCapsule), "capsule");
  EXPECT_FALSE(s.Raycast({-5, 0, 0}, {1, 0, 0}, 0.0, 100.0, &h));  // not built
  EXPECT_NEAR(s.bounds().min().x(), -0.5, 1e-12);
  EXPECT_NEAR(s.bounds().max().x(), 5.5, 1e-12);
  ASSERT_TRUE(s.Build().ok());
  EXPECT_TRUE(s.built());
  EXPECT_EQ(s.Build().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.AddSphere(Pose(0, 0, 0), 1.0).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(Cast(s, {10, 0, 0}, {-1, 0, 0}, &h));
  EXPECT_EQ(h.object, b);
  EXPECT_NEAR(h.distance, 4.5, kTol);
  // Moving keeps the built scene.
  Scene moved = std::move(s);
  EXPECT_TRUE(moved.built());
  ASSERT_TRUE(moved.Raycast({10, 0, 0}, {-1, 0, 0}, 0.0, 100.0, &h));
}

// Random scenes of every primitive kind plus meshes: the BVH must agree with brute force.
TEST(sim_pipeline_bvh, MatchesBruteForceOnRandomScenes) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> size(0.05, 1.5);
  std::uniform_real_distribution<double> pos(-6.0, 6.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int hits = 0;
  int total = 0;
  for (int scene_index = 0; scene_index < 12; ++scene_index) {
    Scene s;
    const int n = 5 + scene_index * 15;
    for (int i = 0; i < n; ++i) {
      const Eigen::Isometry3d T = test::RandomPose(rng, 5.0);
      switch (i % 5) {
        case 0: ASSERT_TRUE(s.AddBox(T, {size(rng), size(rng), size(rng)}).ok()); break;
        case 1: ASSERT_TRUE(s.AddCylinder(T, 0.5 * size(rng), size(rng)).ok()); break;
        case 2: ASSERT_TRUE(s.AddSphere(T, 0.5 * size(rng)).ok()); break;
        case 3: ASSERT_TRUE(s.AddCapsule(T, 0.5 * size(rng), size(rng)).ok()); break;
        case 4: {
          std::vector<Eigen::Vector3d> v;
          std::vector<std::array<std::uint32_t, 3>> f;
          for (std::uint32_t k = 0; k < 20; ++k) {
            v.emplace_back(size(rng) - 0.75, size(rng) - 0.75, size(rng) - 0.75);
            v.emplace_back(size(rng) - 0.75, size(rng) - 0.75, size(rng) - 0.75);
            v.emplace_back(size(rng) - 0.75, size(rng) - 0.75, size(rng) - 0.75);
            f.push_back({3 * k, 3 * k + 1, 3 * k + 2});
          }
          ASSERT_TRUE(s.AddTriangleMesh(T, v, f).ok());
          break;
        }
      }
    }
    if (scene_index % 3 == 0) {
      Heightfield hf;
      ASSERT_TRUE(Heightfield::Sample(
                      -6, -6, 6, 6, 0.5,
                      [](double x, double y) { return -4.0 + 0.3 * std::sin(x) * std::cos(y); },
                      &hf)
                      .ok());
      ASSERT_TRUE(s.SetGround(std::move(hf)).ok());
    }
    ASSERT_TRUE(s.Build().ok());
    EXPECT_LT(s.bvh_depth(), 64);
    for (int r = 0; r < 3000; ++r) {
      const Eigen::Vector3d o(pos(rng), pos(rng), pos(rng));
      Eigen::Vector3d d = test::RandomUnit(rng);
      if (r % 10 == 0) {  // axis-aligned rays exercise the zero-component slab paths
        d = Eigen::Vector3d::Zero();
        d[r % 3] = (r % 20 == 0) ? 1.0 : -1.0;
      }
      const double t_min = (r % 4 == 0) ? unit(rng) : 0.0;
      const double t_max = (r % 7 == 0) ? 1.0 + 3.0 * unit(rng) : 100.0;
      Hit a;
      Hit b;
      const bool ha = s.Raycast(o, d, t_min, t_max, &a);
      const bool hb = s.RaycastBruteForce(o, d, t_min, t_max, &b);
      ASSERT_EQ(test::CompareHits(ha, a, hb, b), "")
          << "scene " << scene_index << " ray " << r << " o " << o.transpose() << " d "
          << d.transpose();
      if (ha) {
        ++hits;
        EXPECT_GE(a.distance, t_min);
        EXPECT_LE(a.distance, t_max);
        EXPECT_NEAR(a.normal.norm(), 1.0, 1e-9);
        EXPECT_LE(a.normal.dot(d), 1e-12);
      }
      ++total;
    }
  }
  // The test is only meaningful if a good share of the rays hit something.
  EXPECT_GT(hits, total / 5);
  EXPECT_LT(hits, total);
}

TEST(sim_pipeline_bvh, RaycastDoesNotAllocate) {
  Scene s;
  test::MakeRoom(3, 2, 2.5, &s);
  std::mt19937_64 rng(1);
  std::vector<Eigen::Vector3d> dirs;
  for (int i = 0; i < 1000; ++i) dirs.push_back(test::RandomUnit(rng));
  int hits = 0;
  voxtrav::test::AllocScope scope;
  for (const Eigen::Vector3d& d : dirs) {
    Hit h;
    hits += s.Raycast({0.1, 0.2, 1.0}, d, 0.0, 50.0, &h) ? 1 : 0;
    hits += s.RaycastBruteForce({0.1, 0.2, 1.0}, d, 0.0, 50.0, &h) ? 1 : 0;
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(hits, 2000);  // a closed room: every ray hits
}

}  // namespace
}  // namespace voxtrav::sim

// Labelling on an occupancy grid alone (GridPlacer, LabelGrid): grid-based start poses agree with
// the scene-based ones on analytic terrain (flat ground, a generated patch); a synthetic grid with
// a 40 cm box on a flat floor labels the far floor traversable and the box's top edge not; the
// label file has the same datasets and attributes as a scene-based one (plus `source`); the
// mujoco backend is refused; results are deterministic across threads.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "voxtrav/sim/labels/labels.hpp"
#include "temp_path.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

vl::RobotBodies Robot() {
  const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
  vl::RobotBodies r;
  const voxtrav::Status st =
      vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &r);
  EXPECT_TRUE(st.ok()) << st.message();
  return r;
}

struct Agreement {
  std::size_t poses = 0;
  std::size_t placed_scene = 0, placed_grid = 0;
  std::size_t same_placed = 0;  // both placed or both rejected
  std::size_t same_status = 0;  // identical PoseReject
  std::size_t both_placed = 0;
  double max_dz = 0.0, mean_dz = 0.0, max_dtilt = 0.0;  // grid - scene, over poses placed by both
};

// Every (support voxel, heading) of `terrain` placed from the scene and from its voxel grid, for
// support voxels at least `border` metres inside the grid (the scene's objects reach beyond the
// patch, the grid does not).
Agreement Compare(const vl::TerrainScene& terrain, int stride, int headings, double border) {
  const vl::RobotBodies robot = Robot();
  vl::VoxelGrid grid;
  EXPECT_TRUE(vl::Voxelize(terrain, vl::VoxelizeOptions(), &grid).ok());
  voxtrav::sim::Scene scene;
  EXPECT_TRUE(terrain.BuildRaycastScene(&scene).ok());
  vl::StartPoseOptions o;
  o.stride = stride;
  o.ground_gradient = vl::GroundMaxGradient(terrain.ground);
  const vl::GridPlacer placer(grid);
  Agreement a;
  for (const vl::SupportVoxel& v : vl::FindSupportVoxels(grid, o)) {
    const Eigen::Vector3d top = grid.Center(v.ix, v.iy, v.iz) + Eigen::Vector3d(0, 0, 0.5 * grid.resolution);
    const Eigen::Vector3d far_corner = grid.origin + grid.resolution * Eigen::Vector3d(grid.nx, grid.ny, 0);
    if (top.x() < grid.origin.x() + border || top.y() < grid.origin.y() + border || top.x() > far_corner.x() - border ||
        top.y() > far_corner.y() - border) {
      continue;
    }
    for (int h = 0; h < headings; ++h) {
      const double yaw = 2.0 * M_PI * h / headings;
      vl::StartPose ps, pg;
      const vl::PoseReject rs = vl::PlacePose(terrain, scene, robot, top, yaw, o, &ps);
      const vl::PoseReject rg = placer.Place(robot, top, yaw, o, &pg);
      ++a.poses;
      a.placed_scene += rs == vl::PoseReject::kNone;
      a.placed_grid += rg == vl::PoseReject::kNone;
      a.same_placed += (rs == vl::PoseReject::kNone) == (rg == vl::PoseReject::kNone);
      a.same_status += rs == rg;
      if (rs == vl::PoseReject::kNone && rg == vl::PoseReject::kNone) {
        ++a.both_placed;
        a.max_dz = std::max(a.max_dz, std::fabs(pg.position.z() - ps.position.z()));
        a.mean_dz += pg.position.z() - ps.position.z();
        const double tilt_s = std::hypot(ps.pitch, ps.roll), tilt_g = std::hypot(pg.pitch, pg.roll);
        a.max_dtilt = std::max(a.max_dtilt, std::fabs(tilt_g - tilt_s));
      }
    }
  }
  if (a.both_placed > 0) a.mean_dz /= static_cast<double>(a.both_placed);
  std::printf("%zu poses: placed scene %zu grid %zu, placed agreement %.4f, status agreement %.4f, "
              "both placed %zu (dz mean %.3f max %.3f m, max |dtilt| %.3f rad)\n",
              a.poses, a.placed_scene, a.placed_grid, static_cast<double>(a.same_placed) / a.poses,
              static_cast<double>(a.same_status) / a.poses, a.both_placed, a.mean_dz, a.max_dz, a.max_dtilt);
  return a;
}

// A synthetic grid: 8 x 8 m at 0.1 m, a one-voxel floor (its top at z = 0) and a 1.0 x 1.1 m box
// of 0.4 m on it (voxels 31..40 in x, 30..40 in y: x in [3.1, 4.1) m, y in [3.0, 4.1) m).
vl::VoxelGrid BoxOnFloor() {
  vl::VoxelGrid g;
  g.resolution = 0.1;
  g.origin = Eigen::Vector3d(0.0, 0.0, -0.3);
  g.nx = g.ny = 80;
  g.nz = 20;
  g.occupancy.assign(static_cast<std::size_t>(g.nx * g.ny * g.nz), 0);
  for (int iy = 0; iy < g.ny; ++iy) {
    for (int ix = 0; ix < g.nx; ++ix) {
      g.occupancy[g.Index(ix, iy, 2)] = 1;  // [-0.1, 0) m
      if (ix >= 31 && ix <= 40 && iy >= 30 && iy <= 40) {
        for (int iz = 3; iz < 7; ++iz) g.occupancy[g.Index(ix, iy, iz)] = 1;  // [0, 0.4) m
      }
    }
  }
  return g;
}

vl::LabelConfig GridConfig() {
  vl::LabelConfig c;
  c.backend = vl::Backend::kKinematic;
  c.seed = 11;
  c.trials = 3;
  c.poses.headings = 12;
  c.poses.stride = 5;  // voxels 0, 5, 10, ...: the box's edges 40 in x, 30 and 40 in y among them
  return c;
}

std::size_t SupportIndex(const vl::PatchLabels& L, int ix, int iy, int iz) {
  for (std::size_t v = 0; v < L.support.size(); ++v) {
    if (L.support[v].ix == ix && L.support[v].iy == iy && L.support[v].iz == iz) return v;
  }
  return L.support.size();
}

std::string Describe(hid_t type, hid_t space) {
  if (H5Tget_class(type) == H5T_STRING) return "string";  // lengths differ with the content
  return std::to_string(H5Sget_simple_extent_ndims(space)) + "/" + std::to_string(H5Tget_class(type)) + "/" +
         std::to_string(H5Tget_size(type));
}

herr_t AddDataset(hid_t root, const char* name, const H5L_info_t*, void* out) {
  const hid_t ds = H5Dopen2(root, name, H5P_DEFAULT);
  const hid_t type = H5Dget_type(ds), space = H5Dget_space(ds);
  static_cast<std::set<std::string>*>(out)->insert(std::string("dataset ") + name + " " + Describe(type, space));
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(ds);
  return 0;
}

herr_t AddAttribute(hid_t root, const char* name, const H5A_info_t*, void* out) {
  const hid_t a = H5Aopen(root, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(a), space = H5Aget_space(a);
  static_cast<std::set<std::string>*>(out)->insert(std::string("attr ") + name + " " + Describe(type, space));
  H5Sclose(space);
  H5Tclose(type);
  H5Aclose(a);
  return 0;
}

// The root's datasets and attributes of an HDF5 file, each as "kind name rank/class/size".
std::set<std::string> Layout(const std::string& path) {
  std::set<std::string> out;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << path;
  if (f < 0) return out;
  EXPECT_GE(H5Literate(f, H5_INDEX_NAME, H5_ITER_INC, nullptr, &AddDataset, &out), 0);
  EXPECT_GE(H5Aiterate2(f, H5_INDEX_NAME, H5_ITER_INC, nullptr, &AddAttribute, &out), 0);
  H5Fclose(f);
  return out;
}

}  // namespace

TEST(sim_pipeline_labels_grid, StartPosesAgreeWithSceneOnFlatGround) {
  vl::TerrainScene t;
  ASSERT_TRUE(voxtrav::sim::Heightfield::Sample(-3, -3, 3, 3, 0.1, [](double, double) { return 0.0; }, &t.ground).ok());
  const Agreement a = Compare(t, 2, 36, 0.0);
  ASSERT_GT(a.poses, 1000u);
  EXPECT_GT(a.placed_scene, a.poses / 4);
  // Only poses whose feet straddle the patch border may differ.
  EXPECT_GE(static_cast<double>(a.same_placed) / a.poses, 0.99);
  EXPECT_LE(a.max_dz, 0.1 + 1e-9);  // voxel tops: at most one voxel above the surface
  EXPECT_LE(a.max_dtilt, 1e-9);
}

TEST(sim_pipeline_labels_grid, StartPosesAgreeWithSceneOnAGeneratedPatch) {
  vl::TerrainConfig c;
  c.size_x = c.size_y = 8.0;
  c.perlin_amplitude = 0.2;
  vl::TerrainScene t;
  ASSERT_TRUE(vl::GenerateTerrain(c, 31, &t).ok());
  const Agreement a = Compare(t, 3, 12, 1.0);
  ASSERT_GT(a.poses, 1000u);
  EXPECT_GT(a.placed_scene, a.poses / 10);
  EXPECT_LT(a.placed_scene, a.poses);
  // Measured 0.88 (clutter: poses within a few cm of an object flip with the 0.1 m quantization,
  // both ways about equally often).
  EXPECT_GE(static_cast<double>(a.same_placed) / a.poses, 0.85);
  EXPECT_GE(a.placed_grid, a.placed_scene * 3 / 4);
  EXPECT_LE(a.placed_grid, a.placed_scene * 5 / 4);
  EXPECT_GE(a.mean_dz, 0.0);  // voxel tops are upper bounds of the surface
  EXPECT_LE(a.mean_dz, 0.1);
}

TEST(sim_pipeline_labels_grid, BoxOnFloor) {
  const vl::VoxelGrid g = BoxOnFloor();
  vl::PatchLabels L;
  const voxtrav::Status st = vl::LabelGrid(g, GridConfig(), &L);
  ASSERT_TRUE(st.ok()) << st.message();
  // Support: the floor outside the box and the box's top; the floor under the box is covered.
  EXPECT_EQ(L.support.size(), static_cast<std::size_t>(16 * 16));
  EXPECT_EQ(SupportIndex(L, 35, 35, 2), L.support.size());
  EXPECT_LT(SupportIndex(L, 35, 35, 6), L.support.size());
  const vl::Aggregates a = vl::Aggregate(L);
  const std::size_t H = static_cast<std::size_t>(L.headings);
  // Floor 1.9 m from the box and 1 m from the grid's edge: every heading placed, forward passes.
  for (const auto& [ix, iy] : {std::pair{10, 35}, std::pair{35, 10}, std::pair{60, 60}, std::pair{70, 35}}) {
    const std::size_t v = SupportIndex(L, ix, iy, 2);
    ASSERT_LT(v, L.support.size());
    for (std::size_t h = 0; h < H; ++h) {
      EXPECT_EQ(L.pose_status[v * H + h], 0) << ix << "," << iy << " heading " << h;
      EXPECT_EQ(L.successes[L.SuccessIndex(v, static_cast<int>(h), 0)], L.trials) << ix << "," << iy << " heading " << h;
    }
    EXPECT_FLOAT_EQ(a.c1[v], 1.0f);
  }
  // The box's top edge (its outer voxels): no heading gets anywhere.
  for (const auto& [ix, iy] : {std::pair{40, 35}, std::pair{35, 30}, std::pair{35, 40}, std::pair{40, 40}}) {
    const std::size_t v = SupportIndex(L, ix, iy, 6);
    ASSERT_LT(v, L.support.size());
    std::printf("box edge %d,%d: c1 %.3f, statuses", ix, iy, a.c1[v]);
    for (std::size_t h = 0; h < H; ++h) std::printf(" %d", L.pose_status[v * H + h]);
    std::printf("\n");
    EXPECT_EQ(a.c1[v], 0.0f) << ix << "," << iy;
  }
  // On the floor 0.55 m before the box's side, facing it: placed, forward blocked, backward free.
  const std::size_t next = SupportIndex(L, 25, 35, 2);
  ASSERT_LT(next, L.support.size());
  EXPECT_EQ(L.pose_status[next * H], 0);
  EXPECT_EQ(L.successes[L.SuccessIndex(next, 0, 0)], 0);
  EXPECT_EQ(L.successes[L.SuccessIndex(next, 0, 1)], L.trials);
  EXPECT_EQ(L.source, "grid");
}

TEST(sim_pipeline_labels_grid, DeterministicAcrossThreadsAndRefusesMujoco) {
  const vl::VoxelGrid g = BoxOnFloor();
  vl::LabelConfig c = GridConfig();
  // A wide spread (+-50 % per limit) so that, around the box, the trials' limits cross voxel
  // boundaries and the seed shows in the successes.
  c.kinematic.randomize = 0.5;
  vl::PatchLabels one, two, again;
  ASSERT_TRUE(vl::LabelGrid(g, c, &one).ok());
  c.threads = 2;
  ASSERT_TRUE(vl::LabelGrid(g, c, &two).ok());
  EXPECT_EQ(one.pose_status, two.pose_status);
  EXPECT_EQ(one.successes, two.successes);
  c.seed = 12;
  ASSERT_TRUE(vl::LabelGrid(g, c, &again).ok());
  EXPECT_EQ(one.pose_status, again.pose_status);  // placement does not depend on the seed
  EXPECT_NE(one.successes, again.successes);      // the trials' randomized limits do
  c.backend = vl::Backend::kMujoco;
  vl::PatchLabels mj;
  const voxtrav::Status st = vl::LabelGrid(g, c, &mj);
  EXPECT_EQ(st.code(), voxtrav::StatusCode::kUnsupported);
  EXPECT_NE(std::string(st.message()).find("analytic scene"), std::string::npos) << st.message();
  vl::VoxelGrid broken = g;
  broken.occupancy.pop_back();
  c.backend = vl::Backend::kKinematic;
  EXPECT_EQ(vl::LabelGrid(broken, c, &mj).code(), voxtrav::StatusCode::kInvalidArgument);
}

TEST(sim_pipeline_labels_grid, FileLayoutMatchesSceneLabels) {
  vl::TerrainConfig tc;
  tc.size_x = tc.size_y = 6.0;
  tc.perlin_amplitude = 0.2;
  vl::TerrainScene t;
  ASSERT_TRUE(vl::GenerateTerrain(tc, 4, &t).ok());
  vl::LabelConfig c = GridConfig();
  c.poses.stride = 4;
  vl::PatchLabels from_scene, from_grid, back;
  ASSERT_TRUE(vl::LabelPatch(t, c, &from_scene).ok());
  c.source = "octomap:test.bt";
  ASSERT_TRUE(vl::LabelGrid(from_scene.grid, c, &from_grid).ok());
  // Same grid, same support voxels; start poses from the columns instead of the scene.
  ASSERT_EQ(from_grid.support.size(), from_scene.support.size());
  EXPECT_EQ(from_grid.grid.occupancy, from_scene.grid.occupancy);
  std::size_t same = 0;
  for (std::size_t i = 0; i < from_grid.pose_status.size(); ++i) {
    same += (from_grid.pose_status[i] == 0) == (from_scene.pose_status[i] == 0);
  }
  const vl::Aggregates as = vl::Aggregate(from_scene), ag = vl::Aggregate(from_grid);
  double mean_s = 0, mean_g = 0;
  for (std::size_t v = 0; v < as.c1.size(); ++v) {
    mean_s += as.c1[v];
    mean_g += ag.c1[v];
  }
  mean_s /= static_cast<double>(as.c1.size());
  mean_g /= static_cast<double>(ag.c1.size());
  std::printf("placed agreement %.4f over %zu poses; mean c1 scene %.3f, grid %.3f\n",
              static_cast<double>(same) / from_grid.pose_status.size(), from_grid.pose_status.size(), mean_s, mean_g);
  EXPECT_GE(static_cast<double>(same) / from_grid.pose_status.size(), 0.85);
  EXPECT_NEAR(mean_g, mean_s, 0.1);

  const std::string ps = voxtrav::test::TempPath("grid_labels_scene.h5"), pg = voxtrav::test::TempPath("grid_labels_grid.h5");
  ASSERT_TRUE(vl::WriteLabels(from_scene, ps).ok());
  ASSERT_TRUE(vl::WriteLabels(from_grid, pg).ok());
  const std::set<std::string> ls = Layout(ps), lg = Layout(pg);
  EXPECT_EQ(ls, lg);
  EXPECT_EQ(ls.count("attr source string"), 1u);
  EXPECT_EQ(ls.count("dataset occupancy 3/0/1"), 1u);  // uint8 [nz, ny, nx]
  EXPECT_EQ(ls.size(), 9u + 15u);  // the 9 datasets and 15 attributes of docs/sim_pipeline.md
  const voxtrav::Status st = vl::ReadLabels(pg, &back);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(back.source, "octomap:test.bt");
  EXPECT_EQ(back.successes, from_grid.successes);
  EXPECT_EQ(from_scene.source, "scene");
  EXPECT_NE(back.config_json.find("\"source\":\"octomap:test.bt\""), std::string::npos) << back.config_json;
}

// voxtrav-sim: the offline labelling pipeline on the command line.
//
//   voxtrav-sim terrain  --seed S --out scene.txt [--size 32] [--mode smooth|stepped] ...
//   voxtrav-sim voxelize (--scene scene.txt | --seed S | --mesh file.obj | --octomap map.bt) --out grid.h5
//   voxtrav-sim label    (--scene scene.txt | --seed S) --out labels.h5 [--backend mujoco|kinematic]
//                        [--trials 10] [--threads N] [--shard i/N] [--resume] [--stride k] ...
//   voxtrav-sim label    (--octomap map.bt | --grid grid.h5) --backend kinematic --out labels.h5 ...
//   voxtrav-sim label    ... --backend kinematic [--kinematic-limits limits.json] [--limit-sets sets.json]
//   voxtrav-sim merge    --out patch.h5 shard0.h5 shard1.h5 ...
//   voxtrav-sim info     labels.h5
//   voxtrav-sim compare  kinematic.h5 mujoco.h5
//   voxtrav-sim calibrate [--probes 5] [--trials-mujoco 4] [--threads N]
//   voxtrav-sim trial    [--scene scene.txt] --x X --y Y --yaw DEG [--backend ...] [--trials N]
//
// Every subcommand answers --help. Exit status 0 on success, 1 on a failed step (the reason is
// printed), 2 on bad arguments. `label` stops cleanly on SIGINT / SIGTERM after the current block
// of voxels; with a checkpoint (always written next to --out) `--resume` continues from there.

#include <CLI/CLI.hpp>

#include <atomic>
#include <cmath>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "voxtrav/sim/labels/calibration.hpp"
#include "voxtrav/sim/labels/labels.hpp"

namespace vl = voxtrav::sim::labels;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

int Fail(const voxtrav::Status& s, const char* what) {
  std::fprintf(stderr, "voxtrav-sim %s: %s (%s)\n", what, s.message(), voxtrav::StatusCodeName(s.code()));
  return 1;
}

struct TerrainArgs {
  std::uint64_t seed = 0;
  bool have_seed = false;
  std::string scene;
  vl::TerrainConfig config;
  std::string mode = "smooth";
  std::string library = "all";
};

void AddTerrainOptions(CLI::App* app, TerrainArgs* a, bool scene_option) {
  if (scene_option) app->add_option("--scene", a->scene, "scene file written by `voxtrav-sim terrain`");
  app->add_option("--seed", a->seed, "terrain seed (generates the patch when no --scene is given)");
  app->add_option("--size", a->config.size_x, "patch edge, metres (square)")->check(CLI::Range(1.0, 1000.0));
  app->add_option("--mode", a->mode, "ground: smooth or stepped")->check(CLI::IsMember({"smooth", "stepped"}));
  app->add_option("--amplitude", a->config.perlin_amplitude, "Perlin ground amplitude, metres");
  app->add_option("--wavelength", a->config.perlin_wavelength, "Perlin base wavelength, metres");
  app->add_option("--step-height", a->config.step_height, "stepped ground: step height, metres");
  app->add_option("--min-objects", a->config.min_objects, "objects per 32 x 32 m, lower bound");
  app->add_option("--max-objects", a->config.max_objects, "objects per 32 x 32 m, upper bound");
  app->add_option("--floating", a->config.floating_fraction, "fraction of floating objects");
  app->add_option("--clear-radius", a->config.clear_radius, "keep objects this far from the origin, metres");
  app->add_option("--library", a->library,
                  "object library: all, train (no capsule/arch/tunnel, even parameter bands) or heldout "
                  "(every type, odd bands; for validation)")
      ->check(CLI::IsMember({"all", "train", "heldout"}));
}

// Provenance of a scene-based run, for the label file's `source` attribute.
std::string TerrainSource(const TerrainArgs& a) {
  if (!a.scene.empty()) return "scene:" + a.scene;
  std::string s = "generated:seed=" + std::to_string(a.seed);
  if (a.mode != "smooth") s += ",mode=" + a.mode;
  if (a.library != "all") s += ",library=" + a.library;
  return s;
}

voxtrav::Status GetTerrain(TerrainArgs& a, vl::TerrainScene* out) {
  if (!a.scene.empty()) return vl::LoadScene(a.scene, out);
  a.config.size_y = a.config.size_x;
  a.config.ground_mode = a.mode == "stepped" ? vl::GroundMode::kStepped : vl::GroundMode::kSmooth;
  a.config.library = a.library == "train"     ? vl::ObjectLibrary::kTrain
                     : a.library == "heldout" ? vl::ObjectLibrary::kHeldOut
                                              : vl::ObjectLibrary::kAll;
  return vl::GenerateTerrain(a.config, a.seed, out);
}

bool ParseShard(const std::string& s, int* index, int* count) {
  const auto slash = s.find('/');
  if (slash == std::string::npos) return false;
  try {
    *index = std::stoi(s.substr(0, slash));
    *count = std::stoi(s.substr(slash + 1));
  } catch (const std::exception&) {
    return false;
  }
  return *count >= 1 && *index >= 0 && *index < *count;
}

// A --voxels file: "ix iy iz" per line (non-negative integers); blank lines and '#' comments are
// skipped. Refuses anything else naming the line.
voxtrav::Status ReadVoxelList(const std::string& path, std::vector<vl::SupportVoxel>* out) {
  std::ifstream in(path);
  if (!in) return voxtrav::Status::Error(voxtrav::StatusCode::kNotFound, "--voxels: cannot open {}", path);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    long long x = 0, y = 0, z = 0;
    std::string rest;
    if (!(ls >> x)) continue;
    if (!(ls >> y >> z) || (ls >> rest) || x < 0 || y < 0 || z < 0 || x >= (1 << 21) || y >= (1 << 21) || z >= (1 << 21)) {
      return voxtrav::Status::Error(voxtrav::StatusCode::kInvalidArgument,
                                    "--voxels: {} line {}: want three grid indices 'ix iy iz' in [0, 2^21)", path, n);
    }
    out->push_back({static_cast<int>(x), static_cast<int>(y), static_cast<int>(z)});
  }
  if (out->empty()) return voxtrav::Status::Error(voxtrav::StatusCode::kInvalidArgument, "--voxels: {} lists no voxel", path);
  return voxtrav::Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-sim: terrain generation, voxelization and policy-guided traversability labels"};
  app.require_subcommand(1);

  // terrain
  TerrainArgs terrain_args;
  std::string terrain_out;
  CLI::App* terrain = app.add_subcommand("terrain", "generate a random patch and save it as a scene file");
  AddTerrainOptions(terrain, &terrain_args, false);
  terrain->add_option("--out", terrain_out, "scene file to write")->required();

  // voxelize
  TerrainArgs vox_args;
  std::string vox_out, vox_mesh, vox_octomap;
  double vox_res = 0.1, vox_mesh_scale = 1.0;
  int vox_threads = 1;
  CLI::App* voxelize = app.add_subcommand("voxelize", "voxelize a scene (or a mesh file or OctoMap .bt) into an HDF5 occupancy grid");
  AddTerrainOptions(voxelize, &vox_args, true);
  voxelize->add_option("--mesh", vox_mesh, "mesh file (OBJ, PLY, STL, DAE) to voxelize instead of a scene");
  voxelize->add_option("--mesh-scale", vox_mesh_scale, "scale applied to the mesh coordinates");
  voxelize->add_option("--octomap", vox_octomap, "OctoMap binary tree (.bt) to voxelize instead of a scene");
  voxelize->add_option("--resolution", vox_res, "voxel edge, metres")->check(CLI::Range(0.01, 2.0));
  voxelize->add_option("--threads", vox_threads, "threads")->check(CLI::Range(1, 256));
  voxelize->add_option("--out", vox_out, "HDF5 file (dataset occupancy)");

  // label
  TerrainArgs label_args;
  vl::LabelConfig lc;
  std::string label_out, backend = "mujoco", shard, calib, label_voxels;
  CLI::App* label = app.add_subcommand("label", "label a patch: start poses x headings x commands x trials");
  AddTerrainOptions(label, &label_args, true);
  std::string label_octomap, label_grid;
  label->add_option("--octomap", label_octomap,
                    "OctoMap binary tree (.bt) to label on its voxel grid instead of a scene (kinematic backend only)")
      ->excludes("--scene")
      ->excludes("--seed");
  label->add_option("--grid", label_grid,
                    "occupancy grid (HDF5 written by `voxtrav-sim voxelize`) to label instead of a scene (kinematic only)")
      ->excludes("--scene")
      ->excludes("--seed")
      ->excludes("--octomap");
  label->add_option("--resolution", lc.voxelize.resolution, "voxel edge, metres (scenes and --octomap; a --grid keeps its own)")
      ->check(CLI::Range(0.01, 2.0));
  label->add_option("--out", label_out, "HDF5 label file")->required();
  label->add_option("--backend", backend, "mujoco (physics, default) or kinematic (fast)")
      ->check(CLI::IsMember({"mujoco", "kinematic"}));
  label->add_option("--trials", lc.trials, "trials per command and pose")->check(CLI::Range(1, 255));
  label->add_option("--threads", lc.threads, "worker threads")->check(CLI::Range(1, 256));
  label->add_option("--label-seed", lc.seed, "seed of the trials' randomization (default: the terrain seed)");
  label->add_option("--shard", shard, "i/N: label only shard i of N (voxel index % N == i)");
  label->add_flag("--resume", lc.resume, "continue from the checkpoint next to --out");
  label->add_option("--headings", lc.poses.headings, "headings per support voxel")->check(CLI::Range(1, 360));
  label->add_option("--stride", lc.poses.stride, "keep every k-th support voxel in x and y")->check(CLI::Range(1, 1000));
  label->add_option("--fraction", lc.poses.fraction, "then keep this random fraction")->check(CLI::Range(0.0, 1.0));
  label->add_option("--max-voxels", lc.max_voxels, "cap on support voxels (evenly thinned)");
  label->add_option("--voxels", label_voxels,
                    "text file of grid indices 'ix iy iz', one voxel a line: label only these support voxels")
      ->check(CLI::ExistingFile);
  label->add_option("--z-min", lc.poses.z_min, "support voxels with centres above this height only, metres");
  label->add_option("--z-max", lc.poses.z_max,
                    "support voxels with centres below this height only, metres (e.g. below a scanned ceiling)");
  label->add_flag("--prescreen", lc.prescreen, "mujoco: skip physics where the kinematic check fails every command");
  label->add_option("--policy-spec", lc.policy_spec_path, "policy spec JSON (default: the bundled ANYmal C policy)");
  label->add_option("--urdf", lc.urdf_path, "robot URDF for the spawn check (default: bundled ANYmal C)");
  label->add_option("--time-limit", lc.trial.time_limit, "seconds per trial");
  label->add_option("--friction-min", lc.trial.friction_min, "randomized friction, lower bound");
  label->add_option("--friction-max", lc.trial.friction_max, "randomized friction, upper bound");
  label->add_option("--mass-delta", lc.trial.mass_delta, "randomized base mass, +- kg");
  label->add_option("--step-up", lc.kinematic.step_up, "kinematic: step height limit, metres");
  label->add_option("--body-height", lc.kinematic.body_height, "kinematic: robot top above ground, metres");
  label->add_option("--body-bottom", lc.kinematic.body_bottom, "kinematic: base underside above ground, metres");
  label->add_option("--max-slope", lc.kinematic.max_slope, "kinematic: slope limit, rad");
  label->add_option("--max-drop", lc.kinematic.max_drop, "kinematic: step-down limit, metres");
  label->add_option("--leg-length", lc.kinematic.leg_length, "kinematic: length of the legs' zone along the heading, metres");
  label->add_option("--footprint-length", lc.kinematic.footprint_length, "kinematic: length of the body's zone, metres");
  label->add_option("--footprint-width", lc.kinematic.footprint_width, "kinematic: width of both zones, metres");
  label->add_option("--limit-randomize", lc.kinematic.randomize,
                    "kinematic: relative spread of every limit per trial (0.1 = +-10 %)");
  std::string label_limits, label_limit_sets;
  label->add_option("--kinematic-limits", label_limits,
                    "kinematic: JSON object of KinematicLimits fields (e.g. written by voxtrav_train.calibrate); "
                    "the limit flags above override it")
      ->check(CLI::ExistingFile);
  label->add_option("--limit-sets", label_limit_sets,
                    "kinematic, no --shard / --resume: JSON list of limit objects (fields left out keep the limits "
                    "above), each evaluated on the same poses and trial seeds; success counts in dataset "
                    "limit_set_successes [set, voxel, heading, command]")
      ->check(CLI::ExistingFile);
  bool quiet = false;
  label->add_flag("--quiet", quiet, "no progress output");

  // merge
  std::string merge_out;
  std::vector<std::string> merge_in;
  CLI::App* merge = app.add_subcommand("merge", "merge shard label files of one patch");
  merge->add_option("--out", merge_out, "merged HDF5 file")->required();
  merge->add_option("inputs", merge_in, "shard files")->required()->check(CLI::ExistingFile);

  // calibrate
  vl::CalibrationOptions copt;
  int cprobes = 5;
  CLI::App* calibrate = app.add_subcommand("calibrate", "fit the kinematic limits to the mujoco backend on probe scenes");
  calibrate->add_option("--probes", cprobes, "values per probe family (steps, bars, ceilings)")->check(CLI::Range(2, 50));
  calibrate->add_option("--trials-mujoco", copt.trials_mujoco, "mujoco trials per probe")->check(CLI::Range(1, 1000));
  calibrate->add_option("--trials-kinematic", copt.trials_kinematic, "kinematic trials per probe")->check(CLI::Range(1, 10000));
  calibrate->add_option("--threads", copt.threads, "threads")->check(CLI::Range(1, 256));
  calibrate->add_option("--seed", copt.seed, "seed");

  // compare
  std::string cmp_a, cmp_b;
  CLI::App* compare = app.add_subcommand("compare", "agreement of two label files of one patch (e.g. kinematic vs mujoco)");
  compare->add_option("a", cmp_a, "first label file")->required()->check(CLI::ExistingFile);
  compare->add_option("b", cmp_b, "second label file")->required()->check(CLI::ExistingFile);

  // info
  std::string info_in;
  CLI::App* info = app.add_subcommand("info", "summarise a label file (counts, rates, a digest of the labels)");
  info->add_option("file", info_in, "HDF5 label file")->required()->check(CLI::ExistingFile);

  // trial
  TerrainArgs trial_args;
  double tx = 0.0, ty = 0.0, tyaw = 0.0;
  int ttrials = 3;
  std::string tbackend = "mujoco";
  CLI::App* trial = app.add_subcommand("trial", "run the six commands from one start pose and print the outcomes");
  AddTerrainOptions(trial, &trial_args, true);
  trial->add_option("--x", tx, "start x, metres");
  trial->add_option("--y", ty, "start y, metres");
  trial->add_option("--yaw", tyaw, "heading, degrees");
  trial->add_option("--trials", ttrials, "trials per command")->check(CLI::Range(1, 1000));
  trial->add_option("--backend", tbackend, "mujoco or kinematic")->check(CLI::IsMember({"mujoco", "kinematic"}));

  CLI11_PARSE(app, argc, argv);

  if (terrain->parsed()) {
    vl::TerrainScene s;
    const voxtrav::Status st = GetTerrain(terrain_args, &s);
    if (!st.ok()) return Fail(st, "terrain");
    const voxtrav::Status w = vl::SaveScene(s, terrain_out);
    if (!w.ok()) return Fail(w, "terrain");
    std::printf("{\"seed\":%llu,\"objects\":%zu,\"primitives\":%zu,\"ground\":[%d,%d],\"out\":\"%s\"}\n",
                static_cast<unsigned long long>(s.seed), s.objects.size(), s.primitives.size(), s.ground.nx(),
                s.ground.ny(), terrain_out.c_str());
    return 0;
  }

  if (voxelize->parsed()) {
    vl::PatchLabels L;
    vl::VoxelizeOptions vo;
    vo.resolution = vox_res;
    vo.threads = vox_threads;
    const auto t0 = std::chrono::steady_clock::now();
    if (!vox_octomap.empty()) {
      std::vector<vl::OctoLeaf> leaves;
      double tree_res = 0.0;
      voxtrav::Status st = vl::ReadOctomapBinary(vox_octomap, &leaves, &tree_res);
      if (st.ok()) st = vl::VoxelizeOctomap(leaves, vox_res, &L.grid);
      if (!st.ok()) return Fail(st, "voxelize");
      L.source = "octomap:" + vox_octomap;
      std::fprintf(stderr, "voxtrav-sim voxelize: %zu occupied leaves at %g m\n", leaves.size(), tree_res);
    } else if (!vox_mesh.empty()) {
      std::vector<Eigen::Vector3d> v;
      std::vector<std::array<std::uint32_t, 3>> tris;
      const voxtrav::Status st = vl::LoadMeshTriangles(vox_mesh, Eigen::Isometry3d::Identity(), vox_mesh_scale, &v, &tris);
      if (!st.ok()) return Fail(st, "voxelize");
      Eigen::AlignedBox3d box;
      for (const auto& p : v) box.extend(p);
      vl::VoxelGrid& g = L.grid;
      g.resolution = vox_res;
      g.origin = box.min() - Eigen::Vector3d::Constant(vox_res);
      const Eigen::Vector3d ext = box.max() - g.origin + Eigen::Vector3d::Constant(vox_res);
      g.nx = static_cast<int>(std::ceil(ext.x() / vox_res));
      g.ny = static_cast<int>(std::ceil(ext.y() / vox_res));
      g.nz = static_cast<int>(std::ceil(ext.z() / vox_res));
      if (static_cast<double>(g.nx) * g.ny * g.nz > 2e9) return Fail(voxtrav::Status::Error(voxtrav::StatusCode::kBudgetExceeded, "mesh grid too large"), "voxelize");
      g.occupancy.assign(static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) * static_cast<std::size_t>(g.nz), 0);
      vl::VoxelizeTriangles(v, tris, &g);
      L.source = "mesh:" + vox_mesh;
    } else {
      vl::TerrainScene s;
      const voxtrav::Status st = GetTerrain(vox_args, &s);
      if (!st.ok()) return Fail(st, "voxelize");
      const voxtrav::Status v = vl::Voxelize(s, vo, &L.grid);
      if (!v.ok()) return Fail(v, "voxelize");
      L.seed = s.seed;
      L.source = TerrainSource(vox_args);
    }
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!vox_out.empty()) {
      const voxtrav::Status w = vl::WriteLabels(L, vox_out);
      if (!w.ok()) return Fail(w, "voxelize");
    }
    std::printf("{\"grid\":[%d,%d,%d],\"resolution\":%g,\"occupied\":%zu,\"seconds\":%.3f}\n", L.grid.nx, L.grid.ny,
                L.grid.nz, L.grid.resolution, L.grid.CountOccupied(), sec);
    return 0;
  }

  if (label->parsed()) {
    lc.backend = backend == "kinematic" ? vl::Backend::kKinematic : vl::Backend::kMujoco;
    const bool on_grid = !label_octomap.empty() || !label_grid.empty();
    if (on_grid && lc.backend == vl::Backend::kMujoco) {
      std::fprintf(stderr,
                   "voxtrav-sim label: --octomap / --grid need --backend kinematic (the mujoco backend simulates "
                   "analytic primitives and a heightfield, which an occupancy grid does not have)\n");
      return 2;
    }
    vl::TerrainScene s;
    vl::VoxelGrid grid;
    if (!label_octomap.empty()) {
      std::vector<vl::OctoLeaf> leaves;
      double tree_res = 0.0;
      voxtrav::Status st = vl::ReadOctomapBinary(label_octomap, &leaves, &tree_res);
      if (st.ok()) st = vl::VoxelizeOctomap(leaves, lc.voxelize.resolution, &grid);
      if (!st.ok()) return Fail(st, "label");
      lc.source = "octomap:" + label_octomap;
    } else if (!label_grid.empty()) {
      vl::PatchLabels file;
      const voxtrav::Status st = vl::ReadLabels(label_grid, &file);
      if (!st.ok()) return Fail(st, "label");
      grid = std::move(file.grid);
      lc.source = "grid:" + label_grid;
    } else {
      const voxtrav::Status st = GetTerrain(label_args, &s);
      if (!st.ok()) return Fail(st, "label");
      if (label->count("--label-seed") == 0) lc.seed = s.seed;
      lc.source = TerrainSource(label_args);
    }
    if (!label_limits.empty() || !label_limit_sets.empty()) {
      // --kinematic-limits first, then the explicit flags on top; --limit-sets are relative to that.
      const vl::KinematicLimits flags = lc.kinematic;
      auto read = [](const std::string& path, std::string* text) {
        std::ifstream in(path);
        std::stringstream ss;
        ss << in.rdbuf();
        *text = ss.str();
        return static_cast<bool>(in);
      };
      std::string text;
      std::vector<vl::KinematicLimits> sets;
      if (!label_limits.empty()) {
        if (!read(label_limits, &text)) return Fail(voxtrav::Status::Error(voxtrav::StatusCode::kIoError, "cannot read {}", label_limits), "label");
        voxtrav::Status st = vl::ParseKinematicLimits(text, vl::KinematicLimits(), "--kinematic-limits " + label_limits, &sets);
        if (st.ok() && sets.size() != 1) {
          st = voxtrav::Status::Error(voxtrav::StatusCode::kInvalidArgument, "--kinematic-limits {}: want one object", label_limits);
        }
        if (!st.ok()) return Fail(st, "label");
        lc.kinematic = sets[0];
        const std::pair<const char*, double vl::KinematicLimits::*> flag_fields[] = {
            {"--step-up", &vl::KinematicLimits::step_up},           {"--body-height", &vl::KinematicLimits::body_height},
            {"--body-bottom", &vl::KinematicLimits::body_bottom},   {"--max-slope", &vl::KinematicLimits::max_slope},
            {"--max-drop", &vl::KinematicLimits::max_drop},         {"--leg-length", &vl::KinematicLimits::leg_length},
            {"--footprint-length", &vl::KinematicLimits::footprint_length},
            {"--footprint-width", &vl::KinematicLimits::footprint_width},
            {"--limit-randomize", &vl::KinematicLimits::randomize}};
        for (const auto& [flag, field] : flag_fields) {
          if (label->count(flag) > 0) lc.kinematic.*field = flags.*field;
        }
      }
      if (!label_limit_sets.empty()) {
        if (lc.backend != vl::Backend::kKinematic || !shard.empty() || lc.resume) {
          std::fprintf(stderr, "voxtrav-sim label: --limit-sets needs --backend kinematic, no --shard and no --resume\n");
          return 2;
        }
        if (!read(label_limit_sets, &text)) return Fail(voxtrav::Status::Error(voxtrav::StatusCode::kIoError, "cannot read {}", label_limit_sets), "label");
        const voxtrav::Status st = vl::ParseKinematicLimits(text, lc.kinematic, "--limit-sets " + label_limit_sets, &lc.limit_sets);
        if (!st.ok()) return Fail(st, "label");
      }
    }
    if (!label_voxels.empty()) {
      const voxtrav::Status st = ReadVoxelList(label_voxels, &lc.only_voxels);
      if (!st.ok()) return Fail(st, "label");
    }
    if (!shard.empty() && !ParseShard(shard, &lc.shard_index, &lc.shard_count)) {
      std::fprintf(stderr, "voxtrav-sim label: --shard must be i/N with 0 <= i < N\n");
      return 2;
    }
    if (lc.limit_sets.empty()) lc.checkpoint_path = label_out + ".ckpt";  // limit-set results are not checkpointed
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    vl::PatchLabels L;
    auto last = std::chrono::steady_clock::now();
    const vl::ProgressFn report = [&](std::size_t done, std::size_t total) {
      const auto now = std::chrono::steady_clock::now();
      if (!quiet && (std::chrono::duration<double>(now - last).count() > 5.0 || done == total)) {
        last = now;
        std::fprintf(stderr, "voxtrav-sim label: %zu / %zu voxels\n", done, total);
      }
    };
    const voxtrav::Status r =
        on_grid ? vl::LabelGrid(grid, lc, &L, report, &g_stop) : vl::LabelPatch(s, lc, &L, report, &g_stop);
    if (!r.ok()) return Fail(r, "label");
    if (g_stop) {
      std::fprintf(stderr, "voxtrav-sim label: interrupted; rerun with --resume to continue from %s\n",
                   lc.checkpoint_path.c_str());
      return 1;
    }
    const voxtrav::Status w = vl::WriteLabels(L, label_out);
    if (!w.ok()) return Fail(w, "label");
    std::remove(lc.checkpoint_path.c_str());
    std::size_t evaluated = 0, placed = 0;
    const std::size_t H = static_cast<std::size_t>(L.headings);
    for (std::size_t v = 0; v < L.support.size(); ++v) {
      if (!L.evaluated[v]) continue;
      ++evaluated;
      for (std::size_t h = 0; h < H; ++h) placed += L.pose_status[v * H + h] == 0;
    }
    std::printf("{\"backend\":\"%s\",\"support_voxels\":%zu,\"evaluated\":%zu,\"poses_placed\":%zu,\"trials\":%llu,"
                "\"seconds\":%.2f,\"trials_per_s\":%.1f,\"shard\":\"%d/%d\",\"source\":\"%s\",\"out\":\"%s\"}\n",
                vl::BackendName(L.backend), L.support.size(), evaluated, placed,
                static_cast<unsigned long long>(L.trials_run), L.seconds, L.trials_run / std::max(1e-9, L.seconds),
                L.shard_index, L.shard_count, L.source.c_str(), label_out.c_str());
    return 0;
  }

  if (merge->parsed()) {
    std::vector<vl::PatchLabels> parts(merge_in.size());
    for (std::size_t i = 0; i < merge_in.size(); ++i) {
      const voxtrav::Status st = vl::ReadLabels(merge_in[i], &parts[i]);
      if (!st.ok()) return Fail(st, "merge");
    }
    vl::PatchLabels m;
    const voxtrav::Status st = vl::MergeLabels(parts, &m);
    if (!st.ok()) return Fail(st, "merge");
    const voxtrav::Status w = vl::WriteLabels(m, merge_out);
    if (!w.ok()) return Fail(w, "merge");
    std::size_t evaluated = 0;
    for (std::uint8_t e : m.evaluated) evaluated += e;
    std::printf("{\"parts\":%zu,\"support_voxels\":%zu,\"evaluated\":%zu,\"out\":\"%s\"}\n", parts.size(), m.support.size(),
                evaluated, merge_out.c_str());
    return 0;
  }

  if (calibrate->parsed()) {
    const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
    std::unique_ptr<vl::MujocoEvaluator> mj;
    voxtrav::Status st = vl::MujocoEvaluator::Load(spec, vl::TrialConfig(), &mj);
    if (!st.ok()) return Fail(st, "calibrate");
    vl::RobotBodies robot;
    st = vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &robot);
    if (!st.ok()) return Fail(st, "calibrate");
    vl::CalibrationReport r;
    st = vl::Calibrate(vl::DefaultProbes(cprobes), *mj, robot, vl::KinematicLimits(), copt, &r);
    if (!st.ok()) return Fail(st, "calibrate");
    std::printf("%s\n", vl::CalibrationJson(r).c_str());
    return 0;
  }

  if (compare->parsed()) {
    vl::PatchLabels a, b;
    voxtrav::Status st = vl::ReadLabels(cmp_a, &a);
    if (st.ok()) st = vl::ReadLabels(cmp_b, &b);
    if (!st.ok()) return Fail(st, "compare");
    if (a.support.size() != b.support.size() || a.headings != b.headings) {
      return Fail(voxtrav::Status::Error(voxtrav::StatusCode::kInvalidArgument, "the files hold different support voxels"), "compare");
    }
    // Over (voxel, heading, command) evaluated and placed in both (a failed standing check counts
    // as rate 0): mean |rate difference| and agreement of rate >= 0.5.
    const std::size_t H = static_cast<std::size_t>(a.headings);
    auto placed = [](std::uint8_t s) { return s == 0 || s == vl::kStatusStandFailed || s == vl::kStatusPrescreened; };
    double mad = 0.0;
    std::size_t n = 0, agree = 0, pass_a = 0, pass_b = 0;
    for (std::size_t v = 0; v < a.support.size(); ++v) {
      if (!a.evaluated[v] || !b.evaluated[v]) continue;
      for (std::size_t h = 0; h < H; ++h) {
        if (!placed(a.pose_status[v * H + h]) || !placed(b.pose_status[v * H + h])) continue;
        for (int c = 0; c < vl::kNumCommands; ++c) {
          const double ra = a.successes[a.SuccessIndex(v, static_cast<int>(h), c)] / static_cast<double>(a.trials);
          const double rb = b.successes[b.SuccessIndex(v, static_cast<int>(h), c)] / static_cast<double>(b.trials);
          mad += std::fabs(ra - rb);
          agree += (ra >= 0.5) == (rb >= 0.5);
          pass_a += ra >= 0.5;
          pass_b += rb >= 0.5;
          ++n;
        }
      }
    }
    std::printf("{\"a\":\"%s\",\"b\":\"%s\",\"cases\":%zu,\"mean_abs_difference\":%.4f,\"binary_agreement\":%.4f,"
                "\"pass_a\":%zu,\"pass_b\":%zu}\n",
                vl::BackendName(a.backend), vl::BackendName(b.backend), n, n ? mad / static_cast<double>(n) : 0.0,
                n ? static_cast<double>(agree) / static_cast<double>(n) : 0.0, pass_a, pass_b);
    return 0;
  }

  if (info->parsed()) {
    vl::PatchLabels L;
    const voxtrav::Status st = vl::ReadLabels(info_in, &L);
    if (!st.ok()) return Fail(st, "info");
    // FNV-1a over support, evaluated, pose status and successes: equal digests = equal labels.
    std::uint64_t h = 1469598103934665603ull;
    auto mix = [&h](const void* p, std::size_t n) {
      const auto* b = static_cast<const unsigned char*>(p);
      for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
    };
    mix(L.support.data(), L.support.size() * sizeof(vl::SupportVoxel));
    mix(L.evaluated.data(), L.evaluated.size());
    mix(L.pose_status.data(), L.pose_status.size());
    mix(L.successes.data(), L.successes.size());
    const vl::Aggregates a = vl::Aggregate(L);
    double sum = 0.0;
    std::size_t evaluated = 0;
    for (std::size_t v = 0; v < L.support.size(); ++v) {
      if (!L.evaluated[v]) continue;
      ++evaluated;
      sum += a.c1[v];
    }
    std::printf("{\"backend\":\"%s\",\"grid\":[%d,%d,%d],\"support_voxels\":%zu,\"evaluated\":%zu,\"trials\":%d,"
                "\"headings\":%d,\"seed\":%llu,\"policy_hash\":\"%016llx\",\"mean_c1\":%.4f,\"digest\":\"%016llx\","
                "\"source\":\"%s\"}\n",
                vl::BackendName(L.backend), L.grid.nx, L.grid.ny, L.grid.nz, L.support.size(), evaluated, L.trials,
                L.headings, static_cast<unsigned long long>(L.seed), static_cast<unsigned long long>(L.policy_hash),
                evaluated ? sum / static_cast<double>(evaluated) : 0.0, static_cast<unsigned long long>(h),
                L.source.c_str());
    return 0;
  }

  if (trial->parsed()) {
    vl::TerrainScene s;
    if (!trial_args.scene.empty() || trial->count("--seed") > 0) {
      const voxtrav::Status st = GetTerrain(trial_args, &s);
      if (!st.ok()) return Fail(st, "trial");
    } else {
      s.size_x = s.size_y = 12.0;  // flat plane
    }
    const vl::PolicySpec spec = vl::PolicySpec::AnymalCFlat();
    vl::RobotBodies robot;
    voxtrav::Status st = vl::LoadRobotBodies(vl::DefaultAssetDir() + "/anymal_c/anymal_c.urdf", spec.joints, spec.default_angles, &robot);
    if (!st.ok()) return Fail(st, "trial");
    vl::StartPose pose;
    pose.yaw = tyaw * M_PI / 180.0;
    pose.position = Eigen::Vector3d(tx, ty, s.GroundHeight(tx, ty) + robot.base_height);
    if (tbackend == "kinematic") {
      vl::VoxelGrid g;
      st = vl::Voxelize(s, vl::VoxelizeOptions(), &g);
      if (!st.ok()) return Fail(st, "trial");
      const vl::KinematicEvaluator kin(g, robot, vl::KinematicLimits(), vl::TrialConfig());
      for (int c = 0; c < vl::kNumCommands; ++c) {
        for (int k = 0; k < ttrials; ++k) {
          const vl::TrialResult r = kin.Run(pose, static_cast<vl::Command>(c), static_cast<std::uint64_t>(k));
          std::printf("{\"command\":\"%s\",\"trial\":%d,\"outcome\":\"%s\"}\n", vl::CommandName(static_cast<vl::Command>(c)), k,
                      vl::OutcomeName(r.outcome));
        }
      }
      return 0;
    }
    std::unique_ptr<vl::MujocoEvaluator> ev;
    st = vl::MujocoEvaluator::Load(spec, vl::TrialConfig(), &ev);
    if (!st.ok()) return Fail(st, "trial");
    std::unique_ptr<vl::MujocoWorker> w;
    st = ev->MakeWorker(&w);
    if (st.ok()) st = w->Prepare(s, pose.position);
    if (!st.ok()) return Fail(st, "trial");
    pose.position.z() += 0.02;
    const vl::Outcome stood = w->Stand(pose);
    if (stood != vl::Outcome::kSuccess) {
      std::printf("{\"stand\":\"%s\"}\n", vl::OutcomeName(stood));
      return 0;
    }
    for (int c = 0; c < vl::kNumCommands; ++c) {
      for (int k = 0; k < ttrials; ++k) {
        const vl::TrialResult r = w->RunTrial(static_cast<vl::Command>(c), static_cast<std::uint64_t>(k));
        std::printf("{\"command\":\"%s\",\"trial\":%d,\"outcome\":\"%s\",\"time\":%.2f,\"position_error\":%.3f,"
                    "\"yaw_error\":%.3f,\"contact\":\"%s\"}\n",
                    vl::CommandName(static_cast<vl::Command>(c)), k, vl::OutcomeName(r.outcome), r.time, r.position_error,
                    r.yaw_error, w->BodyName(r.contact_body));
      }
    }
    return 0;
  }
  return 2;
}

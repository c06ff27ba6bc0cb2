// Labelling a patch (analytic terrain, or an occupancy grid alone): start poses on every support voxel x 36 headings, N trials of each of the six
// commands with either backend, success counts, the evaluated mask, the c = 1 / 18 / 4
// aggregations, and the HDF5 label file. Shards and resume for cluster runs.
//
// Theory of operation
//   The patch's support voxels are listed in a fixed order (FindSupportVoxels). Shard i of N owns
//   the voxels whose list index j satisfies j % N == i. Every random draw of a trial is seeded by
//   MixSeed(seed, j, heading, command, trial) and the MuJoCo scene crop depends only on the start
//   position, so a voxel's result is the same whichever shard, thread or resume evaluates it, and
//   merging shard files gives the unsharded result bit for bit.
//   Worker threads take blocks of 16 voxels from an atomic counter; each has its own backend state
//   (MujocoWorker, or the const KinematicEvaluator). After each block the results are appended to
//   the checkpoint file (if configured) under a mutex; --resume reads it back and skips the
//   voxels it holds (a torn last record is ignored).
//
// Pose status per (voxel, heading): PoseReject values 0..4 (0 = placed), kStatusStandFailed (the
// standing check failed: evaluated, 0 successes), kStatusPrescreened (mujoco with pre-screen: the
// kinematic check with generous limits fails every command, so physics was skipped; 0
// successes). Trials run for a pose = trials if it was placed, else 0.
//
// Aggregation (per support voxel, success rate in [0, 1], NaN where no trial was run):
//   c1  - all headings and commands;
//   c18 - orientation bin k in 0..17 = headings k and k + 18 (front / back symmetry: forward at
//         heading h is backward at h + 180 deg), all commands;
//   c4  - world motion direction of the linear commands, bin b covers the direction
//         b * 90 deg +- 45 deg (0: +x, 1: +y, 2: -x, 3: -y), from heading + command direction.
//   A voxel that was evaluated but where no pose could be placed gets 0 (the robot cannot stand
//   there); a voxel never evaluated is NaN in every aggregation and 0 in the evaluated mask.
//
// Allocation: everything allocates; this is the offline batch driver.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/labels/kinematic_backend.hpp"
#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "voxtrav/sim/labels/start_poses.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim::labels {

enum class Backend : std::uint8_t { kMujoco = 0, kKinematic = 1 };
const char* BackendName(Backend b) noexcept;

inline constexpr std::uint8_t kStatusStandFailed = 5;
inline constexpr std::uint8_t kStatusPrescreened = 6;

struct LabelConfig {
  Backend backend = Backend::kMujoco;
  int trials = 10;  // per command and pose
  int threads = 1;
  std::uint64_t seed = 0;
  VoxelizeOptions voxelize;
  StartPoseOptions poses;
  TrialConfig trial;
  KinematicLimits kinematic;
  bool prescreen = false;  // mujoco only
  int shard_index = 0;
  int shard_count = 1;
  std::string checkpoint_path;  // "" = no checkpoint
  bool resume = false;
  std::string policy_spec_path;  // "" = the bundled ANYmal C policy
  std::string urdf_path;         // "" = the bundled ANYmal C URDF
  std::size_t max_voxels = std::numeric_limits<std::size_t>::max();  // cap after subsampling
  // When not empty: only these support voxels (grid indices) are labelled, after subsampling and
  // the cap; a listed voxel that is not a support voxel is skipped (counted in the config JSON as
  // `voxels_listed`). For physics evaluation sets chosen from a kinematic label file.
  std::vector<SupportVoxel> only_voxels;
  // Where the patch came from, recorded in the config JSON and as the label file's attribute
  // `source` (e.g. "scene:patch7.txt", "generated:seed=7", "octomap:data/octomap/geb079.bt");
  // "" = "scene" for LabelPatch, "grid" for LabelGrid.
  std::string source;
  // Kinematic backend only, no shards or resume: further limit sets evaluated on exactly the same
  // start poses and trial seeds as `kinematic` (the grid is voxelized and the poses placed once),
  // their success counts kept in PatchLabels::limit_set_successes. For calibrating the limits
  // against physics labels of the same voxels (voxtrav_train.calibrate).
  std::vector<KinematicLimits> limit_sets;
};

struct PatchLabels {
  VoxelGrid grid;
  std::vector<SupportVoxel> support;       // every support voxel of the patch (all shards)
  std::vector<std::uint8_t> evaluated;     // per support voxel: 1 if this result holds it
  std::vector<std::uint8_t> pose_status;   // support x headings
  std::vector<std::uint8_t> successes;     // support x headings x 6
  int headings = 36;
  int trials = 10;
  std::uint64_t seed = 0;
  std::uint64_t policy_hash = 0;
  Backend backend = Backend::kMujoco;
  int shard_index = 0;
  int shard_count = 1;
  std::string config_json;  // the configuration that produced it
  std::string source;       // LabelConfig::source (attribute `source`; "" in files before it existed)
  std::uint64_t trials_run = 0;
  double seconds = 0.0;
  // LabelConfig::limit_sets results: limit set x support x headings x 6 success counts (empty
  // without limit sets), and the sets as KinematicLimitsJson (file attribute `limit_sets`).
  std::vector<std::uint8_t> limit_set_successes;
  std::string limit_sets_json;

  std::size_t SuccessIndex(std::size_t voxel, int heading, int command) const noexcept {
    return (voxel * static_cast<std::size_t>(headings) + static_cast<std::size_t>(heading)) * kNumCommands +
           static_cast<std::size_t>(command);
  }
};

struct Aggregates {
  std::vector<float> c1;   // support
  std::vector<float> c18;  // support x 18
  std::vector<float> c4;   // support x 4
};

// Optional progress callback: (voxels done, voxels owned by this shard).
using ProgressFn = std::function<void(std::size_t, std::size_t)>;

// Labels `terrain` (voxelizes it, finds poses, runs trials). `stop` (optional) ends the run early
// at a block boundary (the checkpoint then holds everything finished).
Status LabelPatch(const TerrainScene& terrain, const LabelConfig& config, PatchLabels* out,
                  const ProgressFn& progress = nullptr, const std::atomic<bool>* stop = nullptr);

// Labels an occupancy grid alone (an OctoMap, a mesh or a saved grid): support voxels as in
// LabelPatch, start poses by GridPlacer (foot heights from the voxel columns, spawn check against
// the occupied voxels), trials by the kinematic backend on the same grid. The result has the
// layout of LabelPatch's (config.voxelize is unused; the grid's resolution is recorded) and is
// deterministic per seed in the same way. The mujoco backend needs the analytic primitives and
// the heightfield, so it is refused (kUnsupported).
Status LabelGrid(const VoxelGrid& grid, const LabelConfig& config, PatchLabels* out,
                 const ProgressFn& progress = nullptr, const std::atomic<bool>* stop = nullptr);

Aggregates Aggregate(const PatchLabels& labels);

// Merges shard results of one patch (same support list, seed and configuration); fails on
// mismatches or when a voxel is held twice.
Status MergeLabels(const std::vector<PatchLabels>& parts, PatchLabels* out);

// HDF5 file (layout in docs/sim_pipeline.md), written to path.tmp and renamed.
Status WriteLabels(const PatchLabels& labels, const std::string& path);
Status ReadLabels(const std::string& path, PatchLabels* out);

std::string ConfigJson(const LabelConfig& c);

// Kinematic limits as JSON: one object with every field of KinematicLimits, or a list of them.
std::string KinematicLimitsJson(const KinematicLimits& k);
std::string KinematicLimitsJson(const std::vector<KinematicLimits>& sets);
// Parses a JSON object (one set) or a list of objects (several) of KinematicLimits fields; a
// field left out keeps its value in `base`; an unknown field, a non-number or a negative value is
// refused (kInvalidArgument). `what` names the source in messages.
Status ParseKinematicLimits(const std::string& json_text, const KinematicLimits& base, const std::string& what,
                            std::vector<KinematicLimits>* out);

}  // namespace voxtrav::sim::labels

// The physics evaluator: Debian's MuJoCo 2.2.2 with the ANYmal C model, the bundled locomotion
// policy and the ANYdrive actuator network run in C++.
//
// Theory of operation
//   One MujocoEvaluator holds what every thread shares read-only: the robot MJCF text, the policy
//   (Mlp), the actuator network (LstmNet) and the policy spec. Each worker thread owns one
//   MujocoWorker: its own compiled scenes (mjModel + mjData each: the full crop and the near model,
//   below), network state and scratch. Nothing is shared between workers, so they run without locks (model compilation,
//   which MuJoCo 2.2.2 does not promise to be re-entrant, is serialised by a global mutex).
//
//   Terrain: the reference scene of a start position is the robot together with the terrain
//   cropped to crop_radius around a crop centre snapped to a crop_cell grid (heightfield ground as
//   an mjHField filled after compilation, objects touching the crop square as primitive geoms), so
//   it is a pure function of the start position. The worker compiles it (the "full crop") once per
//   crop cell. Most of its primitives are metres away from the robot, yet MuJoCo 2.2.2 tests every
//   world geom against every robot geom at every physics step (it pairs the world body, and any
//   body welded to it, with every robot body without a broad-phase test), which made those tests
//   the largest cost after the constraint solver. So the worker also
//   compiles a "near model": the same ground and only the primitives touching a near square of
//   +-1.5 m around a start position, reused for every start within 0.25 m (per axis) of that
//   centre in the same crop cell. Stand() and RunTrial() run on the near model and check after every physics step
//   that every robot geom's bounding sphere lay inside the near square (minus the contact margin
//   and 1 mm). While that holds, no omitted primitive can have touched the robot, and the contacts
//   MuJoCo found are those of the full crop in the same order with the same parameters, so the run
//   is bit for bit the run on the full crop. When it fails the run is repeated from its start on
//   the full crop (reruns()). Either way the result is the full crop's, whatever near models a
//   worker happened to compile: deterministic whatever the order of poses on a thread.
//
//   Trial: Stand() resets the state, places the robot at the start pose in its default joint pose
//   and runs the policy with a zero command for stand_time (nominal mass and friction); it fails
//   if any failure criterion fires. The resulting state (qpos, qvel, act, warm start, time, the
//   actuator network's LSTM state, the previous action; the policy MLP has no state) is the
//   snapshot every RunTrial() of that pose starts from: one stand serves all commands and trials of
//   a pose. The snapshot does not depend on which scene model produced it (the robot's state is
//   the same in both). RunTrial() restores the snapshot,
//   draws base mass and friction from the trial seed, and runs the policy at 50 Hz (4 physics steps
//   of 5 ms, the actuator network at every step) with a velocity command that follows the remaining
//   offset to the goal:
//     e_b = R_z(yaw)^T (goal_xy - base_xy), v = e_b / |e_b| * clamp(speed_gain |e_b|, min, max)
//     (zero once |e_b| < tolerance / 2), and likewise for the yaw rate.
//   After every physics step it checks, in this order: the near square (above), diverged physics,
//   collision of a base / thigh / shank geom (not the feet) with a terrain geom, tilt, fall; after
//   every policy step the goal (within position and yaw tolerance) - the trial stops as soon as one
//   of them decides.
//
// Allocation and real time: Load() and MakeWorker() allocate and validate. Prepare() allocates only
// when it compiles (the full crop for a new crop cell, a near model for a start outside the
// current one). Stand() and RunTrial() never allocate (MuJoCo steps in its preallocated arenas;
// both scene models and the network state exist before the first Stand()).
// Thread-safety: the evaluator is immutable after Load(); a worker is used by one thread at a time.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/labels/nn.hpp"
#include "voxtrav/sim/labels/trial.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim::labels {

// Everything needed to run a user's MLP policy without code changes (a JSON file, see
// docs/sim_pipeline.md; the defaults are the bundled ANYmal C flat-ground policy).
struct PolicySpec {
  std::string mjcf_path;      // robot model
  std::string policy_path;    // MLP JSON
  std::string actuator_path;  // LSTM JSON (actuator "network"); unused for "pd"
  enum class Actuator : std::uint8_t { kNetwork, kPd } actuator = Actuator::kNetwork;
  double kp = 80.0;  // N m / rad, for kPd
  double kd = 2.0;   // N m s / rad, for kPd
  // Joint names in the policy's order (observation and action), and their default angles (rad).
  std::vector<std::string> joints;
  std::vector<double> default_angles;
  std::string base_body = "base";
  // Bodies whose contact with the terrain fails a trial, and foot geoms that are allowed to touch.
  std::vector<std::string> collision_bodies;
  std::vector<std::string> foot_geoms;
  double action_scale = 0.5;
  double policy_dt = 0.02;  // s
  double sim_dt = 0.005;    // s
  // Observation scales (legged_gym): lin vel, ang vel, command (vx, vy, yaw rate), joint vel.
  double scale_lin_vel = 2.0;
  double scale_ang_vel = 0.25;
  std::array<double, 3> scale_command{2.0, 2.0, 0.25};
  double scale_joint_pos = 1.0;
  double scale_joint_vel = 0.05;
  double clip_observation = 100.0;
  double clip_action = 100.0;
  double nominal_friction = 0.8;

  // The bundled policy with assets under `asset_dir` (DefaultAssetDir() when empty).
  static PolicySpec AnymalCFlat(const std::string& asset_dir = "");
  // Reads a JSON policy spec; relative paths in it are relative to the file's folder.
  static Status LoadJson(const std::string& path, PolicySpec* out);
};

class MujocoWorker;

class MujocoEvaluator {
 public:
  ~MujocoEvaluator();
  // Loads and validates the robot (names of joints, bodies, feet), the policy and actuator
  // networks (sizes must match the spec: 48 inputs for 12 joints), and measures the nominal base
  // height over the feet.
  static Status Load(const PolicySpec& spec, const TrialConfig& config,
                     std::unique_ptr<MujocoEvaluator>* out);

  Status MakeWorker(std::unique_ptr<MujocoWorker>* out) const;

  const PolicySpec& spec() const noexcept { return spec_; }
  const TrialConfig& config() const noexcept { return config_; }
  const Mlp& policy() const noexcept { return policy_; }
  const LstmNet& actuator() const noexcept { return actuator_; }
  // Height of the base origin above the foot soles in the default joint pose on flat ground, m.
  double nominal_base_height() const noexcept { return nominal_base_height_; }
  // Hash of policy, actuator network and spec values (for label files).
  std::uint64_t policy_hash() const noexcept;

 private:
  friend class MujocoWorker;
  MujocoEvaluator() = default;
  PolicySpec spec_;
  TrialConfig config_;
  Mlp policy_;
  LstmNet actuator_;
  std::string robot_xml_;
  double nominal_base_height_ = 0.0;
};

class MujocoWorker {
 public:
  ~MujocoWorker();
  MujocoWorker(const MujocoWorker&) = delete;
  MujocoWorker& operator=(const MujocoWorker&) = delete;

  // Makes the compiled scenes cover `start` (world frame, m): compiles the full crop when its crop
  // cell differs from the current one or `scene` is a different object than last time, and a near
  // model when `start` is more than 0.25 m (per axis) from the current near centre or the full
  // crop was recompiled (none when the near square would hold every primitive of the crop).
  // `scene` must outlive the worker's use of it. Allocates only when compiling; a compilation
  // invalidates the last Stand().
  Status Prepare(const TerrainScene& scene, const Eigen::Vector3d& start);
  // Standing check at `pose` (nominal mass and friction). On success keeps the snapshot for
  // RunTrial() and returns kSuccess; otherwise the failure outcome. Requires Prepare(). The result
  // is the full crop's (see Terrain above), whichever scene model ran it.
  Outcome Stand(const StartPose& pose) noexcept;
  // One trial of `command` from the last successful Stand(); randomization drawn from `seed`. The
  // result depends only on that snapshot, `command` and `seed` (not on earlier trials).
  TrialResult RunTrial(Command command, std::uint64_t seed) noexcept;
  // Number of physics steps run so far, those of repeated runs included (for throughput
  // measurements).
  std::uint64_t physics_steps() const noexcept { return steps_; }
  // Name of a body of the compiled model (e.g. TrialResult::contact_body); "" if out of range.
  const char* BodyName(int body) const noexcept;
  // Model compilations so far (full crops and near models).
  int compiles() const noexcept { return compiles_; }
  // Stand() / RunTrial() runs repeated on the full crop because a robot geom left the near square.
  std::uint64_t reruns() const noexcept { return reruns_; }

  struct Impl;  // opaque: MuJoCo models, data and network state

 private:
  friend class MujocoEvaluator;
  explicit MujocoWorker(const MujocoEvaluator* ev);
  const MujocoEvaluator* ev_;
  std::unique_ptr<Impl> impl_;
  std::uint64_t steps_ = 0;
  std::uint64_t reruns_ = 0;
  int compiles_ = 0;
};

}  // namespace voxtrav::sim::labels

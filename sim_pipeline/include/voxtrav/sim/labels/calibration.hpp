// Calibration of the kinematic backend against the mujoco backend.
//
// Theory of operation
//   Dense labels at the paper's density are out of reach for physics on CPUs, so the kinematic
//   backend's limits are fitted to what the policy actually does. A probe is a small scene (flat
//   ground plus one parametric obstacle: a step of height h, a bar across the path at height b, a
//   ceiling at height c, a gap of width w) and one command from a start pose at the origin. Each
//   probe's mujoco success rate is measured once (trials_mujoco randomized trials); then a grid
//   search over step_up x body_bottom x body_height (the limits the probes constrain) picks the
//   limits whose kinematic success rates (trials_kinematic randomized trials each) are closest to
//   the mujoco rates in mean absolute difference; ties keep the smaller change from the initial
//   limits. The report gives, per probe, both rates before and after, the mean absolute
//   difference and the binary agreement (both above or both below 0.5).
//
// Allocation: offline; allocates freely.
#pragma once

#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/labels/kinematic_backend.hpp"
#include "voxtrav/sim/labels/mujoco_backend.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim::labels {

struct Probe {
  std::string name;
  TerrainScene scene;  // start at the origin, heading 0, on the ground
  Command command = Command::kForward;
};

// Flat ground (aligned and offset from the voxel grid), a slope, Perlin bumps, steps (5-30 cm),
// bars (10-50 cm), ceilings (0.6-1.0 m) and a gap. `count` values per step / bar / ceiling
// family (>= 2).
std::vector<Probe> DefaultProbes(int count = 5);

struct ProbeResult {
  std::string name;
  double mujoco = 0.0;
  double kinematic_before = 0.0;
  double kinematic_after = 0.0;
};

struct CalibrationReport {
  KinematicLimits initial;
  KinematicLimits fitted;
  std::vector<ProbeResult> probes;
  double mean_abs_before = 0.0;
  double mean_abs_after = 0.0;
  double binary_agreement_before = 0.0;  // fraction of probes
  double binary_agreement_after = 0.0;
  int mujoco_trials = 0;
};

struct CalibrationOptions {
  int trials_mujoco = 4;
  int trials_kinematic = 20;
  int threads = 1;
  std::uint64_t seed = 1;
};

Status Calibrate(const std::vector<Probe>& probes, const MujocoEvaluator& mujoco, const RobotBodies& robot,
                 const KinematicLimits& initial, const CalibrationOptions& options, CalibrationReport* out);

// The report as one JSON object.
std::string CalibrationJson(const CalibrationReport& r);

}  // namespace voxtrav::sim::labels

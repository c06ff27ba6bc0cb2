// The fast evaluator: geometric traversal checks on the voxel grid, with randomized limits.
//
// Theory of operation
//   A trial moves the base from the start pose to the command's goal (same goals as the mujoco
//   backend) in steps of at most path_step metres / path_yaw_step radians. At every step:
//     1. footholds: for each foot (nominal stance position under its hip, rotated with the base)
//        the support height is the top of the highest occupied voxel with a free voxel above it in
//        the column, within [z_ref - max_drop, z_ref + step_up] of the current ground reference
//        z_ref; none found = a gap = failure;
//     2. slope: the height difference between any two footholds over their horizontal distance
//        must stay below tan(max_slope);
//     3. z_ref becomes the mean foothold height (terrain following), and the least-squares plane
//        through the footholds is the local ground under the zones of step 4 (so a slope is not
//        mistaken for an obstacle);
//     4. legs, body and ceiling: no occupied voxel in the legs' zone (a rectangle of leg_length x
//        footprint_width around the base, from step_up to body_bottom above the local ground) nor
//        in the body's zone (footprint_length x footprint_width, from body_bottom to body_height
//        above it): anything higher than a step the legs can clear and lower than the
//        top of the robot blocks it (walls, boxes, bars at leg height, low ceilings), while the
//        base may overhang an obstacle lower than its underside.
//   Each trial draws its limits uniformly within +-randomize (relative) of the nominal values from
//   its seed. The nominal values are fitted to the mujoco backend by Calibrate() (calibration.hpp).
//
// Allocation and real time: the evaluator holds references to the grid (must outlive it); Run
// allocates nothing, is const and thread-safe.
#pragma once

#include <cstdint>
#include <vector>

#include "voxtrav/sim/labels/start_poses.hpp"
#include "voxtrav/sim/labels/trial.hpp"
#include "voxtrav/sim/labels/voxelize.hpp"

namespace voxtrav::sim::labels {

// Defaults: every limit as fitted by `python -m voxtrav_train.calibrate` (docs/training.md,
// "Calibration") on the training-side physics set: 348 support voxels of the 20 training patches,
// 12 headings x 6 commands x 3 MuJoCo trials each with the bundled policy. Scored on the 1,105
// held-out voxels of the validation patches, kinematic-vs-physics success-rate RMSE 0.330 (the
// previous defaults) -> 0.250, per-voxel binary agreement 0.65 -> 0.75. They are effective values
// on 0.1 m voxels (quantization absorbed): the fitted slope limit is low because 0.1 m voxels
// render a 5-15 cm step (which this blind policy often fails) and a slope alike.
struct KinematicLimits {
  double step_up = 0.105;          // m, tallest obstacle the legs clear
  double max_drop = 0.2625;        // m, deepest step down
  double max_slope = 0.15;         // rad
  double body_height = 0.55;       // m above the foothold estimate: top of the robot (ceilings)
  double body_bottom = 0.43;       // m above ground: underside of the base
  double leg_length = 0.575;       // m, along the heading, the legs' zone
  double footprint_length = 0.65;  // m, along the heading, the base
  double footprint_width = 0.3125; // m
  double randomize = 0.275;        // relative spread of every limit per trial
  double path_step = 0.1;         // m
  double path_yaw_step = 0.17;    // rad
};

class KinematicEvaluator {
 public:
  // `robot` supplies the foot positions (base frame) and base height; `grid` the occupancy.
  KinematicEvaluator(const VoxelGrid& grid, const RobotBodies& robot, const KinematicLimits& limits,
                     const TrialConfig& config);
  // One trial; outcome kSuccess or kCollision (body / ceiling), kFall (gap), kTilt (slope).
  TrialResult Run(const StartPose& start, Command command, std::uint64_t seed) const noexcept;
  // Same with explicit limits (no randomization), for calibration and pre-screening.
  TrialResult RunWith(const StartPose& start, Command command, const KinematicLimits& limits) const noexcept;
  const KinematicLimits& limits() const noexcept { return limits_; }

 private:
  const VoxelGrid& grid_;
  KinematicLimits limits_;
  TrialConfig config_;
  double base_height_ = 0.0;
  std::vector<Eigen::Vector2d> feet_;  // base frame x, y
};

}  // namespace voxtrav::sim::labels

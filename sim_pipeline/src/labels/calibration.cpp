#include "voxtrav/sim/labels/calibration.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

namespace voxtrav::sim::labels {
namespace {

Primitive Box(const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
  Primitive p;
  p.shape = Shape::kBox;
  p.T_world_prim.translation() = c;
  p.size = size;
  return p;
}

// The probe builders below call Heightfield::Sample / GenerateTerrain with constant, valid
// arguments, which cannot fail; their Status is dropped explicitly.
TerrainScene FlatGround() {
  TerrainScene s;
  (void)Heightfield::Sample(-4, -4, 4, 4, 0.1, [](double, double) { return 0.0; }, &s.ground);
  s.size_x = s.size_y = 8.0;
  return s;
}

double Lerp(double a, double b, int i, int n) { return a + (b - a) * i / (n - 1); }

}  // namespace

std::vector<Probe> DefaultProbes(int count) {
  const int n = std::max(2, count);
  std::vector<Probe> out;
  out.push_back({"flat", FlatGround(), Command::kForward});
  // Open ground that is not aligned with the voxel grid: offsets, a slope, Perlin bumps (the
  // kinematic backend must not mistake voxelized ground for obstacles).
  for (double off : {0.03, 0.07}) {
    Probe p{fmt::format("flat_{:+.2f}", off), TerrainScene(), Command::kForward};
    (void)Heightfield::Sample(-4, -4, 4, 4, 0.1, [off](double, double) { return off; }, &p.scene.ground);
    p.scene.size_x = p.scene.size_y = 8.0;
    out.push_back(std::move(p));
  }
  for (Command c : {Command::kForward, Command::kLeft}) {
    Probe p{fmt::format("slope_0.15_{}", CommandName(c)), TerrainScene(), c};
    (void)Heightfield::Sample(-4, -4, 4, 4, 0.1, [](double x, double y) { return 0.15 * x + 0.05 * y; }, &p.scene.ground);
    p.scene.size_x = p.scene.size_y = 8.0;
    out.push_back(std::move(p));
  }
  for (int i = 0; i < 3; ++i) {
    TerrainConfig tc;
    tc.size_x = tc.size_y = 8.0;
    tc.min_objects = tc.max_objects = 0;
    tc.perlin_amplitude = 0.1 + 0.05 * i;
    tc.perlin_wavelength = 4.0;
    Probe p{fmt::format("bumps_{:.2f}", tc.perlin_amplitude), TerrainScene(), static_cast<Command>(i % 4)};
    (void)GenerateTerrain(tc, 100 + static_cast<std::uint64_t>(i), &p.scene);
    out.push_back(std::move(p));
  }
  for (int i = 0; i < n; ++i) {
    const double h = Lerp(0.05, 0.30, i, n);
    Probe p{fmt::format("step_{:.2f}", h), FlatGround(), Command::kForward};
    p.scene.primitives.push_back(Box({0.5 + 1.25, 0.0, 0.5 * h}, {2.5, 3.0, h}));  // face 0.5 m ahead
    out.push_back(std::move(p));
  }
  for (int i = 0; i < n; ++i) {
    const double b = Lerp(0.10, 0.50, i, n);
    Probe p{fmt::format("bar_{:.2f}", b), FlatGround(), Command::kForward};
    Primitive bar;
    bar.shape = Shape::kCylinder;
    bar.T_world_prim.translation() = Eigen::Vector3d(0.55, 0.0, b);
    bar.T_world_prim.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    bar.size = Eigen::Vector3d(0.03, 3.0, 0.0);
    p.scene.primitives.push_back(bar);
    out.push_back(std::move(p));
  }
  for (int i = 0; i < n; ++i) {
    const double c = Lerp(0.60, 1.00, i, n);
    Probe p{fmt::format("ceiling_{:.2f}", c), FlatGround(), Command::kForward};
    p.scene.primitives.push_back(Box({0.6 + 1.0, 0.0, c + 0.05}, {2.0, 3.0, 0.1}));  // starts 0.6 m ahead
    out.push_back(std::move(p));
  }
  {
    // A 0.3 m wide, 1 m deep trench 0.45 m ahead: raise the ground everywhere else.
    Probe p{"gap_0.30", TerrainScene(), Command::kForward};
    (void)Heightfield::Sample(-4, -4, 4, 4, 0.05, [](double x, double) { return (x > 0.45 && x < 0.75) ? -1.0 : 0.0; },
                              &p.scene.ground);
    p.scene.size_x = p.scene.size_y = 8.0;
    out.push_back(std::move(p));
  }
  return out;
}

Status Calibrate(const std::vector<Probe>& probes, const MujocoEvaluator& mj, const RobotBodies& robot,
                 const KinematicLimits& initial, const CalibrationOptions& o, CalibrationReport* out) {
  if (probes.empty() || o.trials_mujoco < 1 || o.trials_kinematic < 1 || o.threads < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "calibrate: need probes and trial counts >= 1");
  }
  CalibrationReport r;
  r.initial = initial;
  const std::size_t np = probes.size();
  std::vector<double> mj_rate(np, 0.0);
  std::vector<VoxelGrid> grids(np);
  for (std::size_t i = 0; i < np; ++i) VOXTRAV_RETURN_IF_ERROR(Voxelize(probes[i].scene, VoxelizeOptions(), &grids[i]));

  // MuJoCo rates, probes spread over threads (one worker each).
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  Status err;
  auto work = [&] {
    std::unique_ptr<MujocoWorker> w;
    Status st = mj.MakeWorker(&w);
    for (;;) {
      if (!st.ok()) break;
      const std::size_t i = next.fetch_add(1);
      if (i >= np) break;
      // Base aligned to the ground at the origin (pitch / roll from the slope), as PlacePose does.
      const Heightfield& g = probes[i].scene.ground;
      const Eigen::Vector2d grad = g.empty() ? Eigen::Vector2d::Zero() : g.GradientAt(0.0, 0.0);
      StartPose p;
      p.pitch = -std::atan(grad.x());
      p.roll = std::atan(grad.y());
      const double tilt = std::atan(grad.norm());
      p.position = Eigen::Vector3d(0, 0, probes[i].scene.GroundHeight(0, 0) + mj.nominal_base_height() / std::cos(tilt) + 0.02);
      st = w->Prepare(probes[i].scene, p.position);
      if (!st.ok()) break;
      if (w->Stand(p) != Outcome::kSuccess) continue;
      int ok = 0;
      for (int k = 0; k < o.trials_mujoco; ++k) {
        ok += w->RunTrial(probes[i].command, MixSeed(o.seed, i * 1000 + static_cast<std::size_t>(k))).outcome == Outcome::kSuccess;
      }
      mj_rate[i] = static_cast<double>(ok) / o.trials_mujoco;
    }
    if (!st.ok()) {
      std::lock_guard<std::mutex> lock(mu);
      err = st;
    }
  };
  {
    std::vector<std::thread> pool;
    for (int t = 0; t < o.threads; ++t) pool.emplace_back(work);
    for (auto& th : pool) th.join();
  }
  VOXTRAV_RETURN_IF_ERROR(err);
  r.mujoco_trials = static_cast<int>(np) * o.trials_mujoco;

  auto rates = [&](const KinematicLimits& l, std::vector<double>* out_rates) {
    double mad = 0.0;
    int agree = 0;
    for (std::size_t i = 0; i < np; ++i) {
      const KinematicEvaluator kin(grids[i], robot, l, mj.config());
      const Heightfield& g = probes[i].scene.ground;
      const Eigen::Vector2d grad = g.empty() ? Eigen::Vector2d::Zero() : g.GradientAt(0.0, 0.0);
      StartPose p;
      p.pitch = -std::atan(grad.x());
      p.roll = std::atan(grad.y());
      p.position = Eigen::Vector3d(0, 0, probes[i].scene.GroundHeight(0, 0) + robot.base_height / std::cos(std::atan(grad.norm())));
      int ok = 0;
      for (int k = 0; k < o.trials_kinematic; ++k) {
        ok += kin.Run(p, probes[i].command, MixSeed(o.seed + 1, i * 1000 + static_cast<std::size_t>(k))).outcome == Outcome::kSuccess;
      }
      const double rate = static_cast<double>(ok) / o.trials_kinematic;
      if (out_rates) (*out_rates)[i] = rate;
      mad += std::fabs(rate - mj_rate[i]);
      agree += (rate >= 0.5) == (mj_rate[i] >= 0.5);
    }
    return std::make_pair(mad / static_cast<double>(np), static_cast<double>(agree) / static_cast<double>(np));
  };
  std::vector<double> before(np), after(np);
  const auto b = rates(initial, &before);
  r.mean_abs_before = b.first;
  r.binary_agreement_before = b.second;

  KinematicLimits best = initial;
  double best_mad = b.first, best_change = 0.0;
  for (double step_up = 0.0; step_up <= 0.301; step_up += 0.02) {
    for (double bottom = 0.26; bottom <= 0.501; bottom += 0.04) {
      for (double top = 0.45; top <= 0.951; top += 0.05) {
        if (bottom <= step_up || top <= bottom) continue;
        KinematicLimits l = initial;
        l.step_up = step_up;
        l.body_bottom = bottom;
        l.body_height = top;
        const double mad = rates(l, nullptr).first;
        const double change = std::fabs(step_up - initial.step_up) + std::fabs(bottom - initial.body_bottom) +
                              std::fabs(top - initial.body_height);
        if (mad < best_mad - 1e-12 || (std::fabs(mad - best_mad) <= 1e-12 && change < best_change)) {
          best = l;
          best_mad = mad;
          best_change = change;
        }
      }
    }
  }
  const auto a = rates(best, &after);
  r.fitted = best;
  r.mean_abs_after = a.first;
  r.binary_agreement_after = a.second;
  for (std::size_t i = 0; i < np; ++i) r.probes.push_back({probes[i].name, mj_rate[i], before[i], after[i]});
  *out = std::move(r);
  return Status::Ok();
}

std::string CalibrationJson(const CalibrationReport& r) {
  nlohmann::json j;
  auto lim = [](const KinematicLimits& l) {
    return nlohmann::json{{"step_up", l.step_up}, {"body_bottom", l.body_bottom}, {"body_height", l.body_height},
                          {"max_drop", l.max_drop}, {"max_slope", l.max_slope}};
  };
  j["initial"] = lim(r.initial);
  j["fitted"] = lim(r.fitted);
  j["mean_abs_difference"] = {{"before", r.mean_abs_before}, {"after", r.mean_abs_after}};
  j["binary_agreement"] = {{"before", r.binary_agreement_before}, {"after", r.binary_agreement_after}};
  j["mujoco_trials"] = r.mujoco_trials;
  for (const ProbeResult& p : r.probes) {
    j["probes"].push_back({{"name", p.name}, {"mujoco", p.mujoco}, {"kinematic_before", p.kinematic_before},
                           {"kinematic_after", p.kinematic_after}});
  }
  return j.dump();
}

}  // namespace voxtrav::sim::labels

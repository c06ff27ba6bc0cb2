#include "voxtrav/sim/labels/labels.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

namespace voxtrav::sim::labels {

const char* BackendName(Backend b) noexcept { return b == Backend::kMujoco ? "mujoco" : "kinematic"; }

std::string ConfigJson(const LabelConfig& c) {
  nlohmann::json j;
  j["backend"] = BackendName(c.backend);
  j["trials"] = c.trials;
  j["seed"] = c.seed;
  j["resolution"] = c.voxelize.resolution;
  j["headings"] = c.poses.headings;
  j["stride"] = c.poses.stride;
  j["fraction"] = c.poses.fraction;
  if (c.poses.z_min > -1e300) j["z_min"] = c.poses.z_min;
  if (c.poses.z_max < 1e300) j["z_max"] = c.poses.z_max;
  j["max_voxels"] = c.max_voxels == std::numeric_limits<std::size_t>::max() ? -1 : static_cast<long long>(c.max_voxels);
  if (!c.only_voxels.empty()) j["voxels_listed"] = c.only_voxels.size();
  j["prescreen"] = c.prescreen;
  const TrialConfig& t = c.trial;
  j["trial"] = {{"stand_time", t.stand_time}, {"time_limit", t.time_limit}, {"linear_offset", t.linear_offset},
                {"yaw_offset", t.yaw_offset}, {"position_tolerance", t.position_tolerance},
                {"yaw_tolerance", t.yaw_tolerance}, {"tilt_limit", t.tilt_limit}, {"mass_delta", t.mass_delta},
                {"friction_min", t.friction_min}, {"friction_max", t.friction_max}, {"crop_radius", t.crop_radius}};
  const KinematicLimits& k = c.kinematic;
  j["kinematic"] = {{"step_up", k.step_up}, {"max_drop", k.max_drop}, {"max_slope", k.max_slope},
                    {"body_height", k.body_height}, {"footprint_length", k.footprint_length},
                    {"footprint_width", k.footprint_width}, {"randomize", k.randomize}};
  // Fields added later are recorded only when they differ from the defaults, so the configuration
  // (and the checkpoint fingerprint) of a run with default limits is what it always was.
  const KinematicLimits d;
  if (k.body_bottom != d.body_bottom) j["kinematic"]["body_bottom"] = k.body_bottom;
  if (k.leg_length != d.leg_length) j["kinematic"]["leg_length"] = k.leg_length;
  if (k.path_step != d.path_step) j["kinematic"]["path_step"] = k.path_step;
  if (k.path_yaw_step != d.path_yaw_step) j["kinematic"]["path_yaw_step"] = k.path_yaw_step;
  if (!c.limit_sets.empty()) j["limit_sets"] = c.limit_sets.size();
  j["policy_spec"] = c.policy_spec_path.empty() ? std::string("bundled:anymal_c_flat") : c.policy_spec_path;
  if (!c.source.empty()) j["source"] = c.source;
  return j.dump();
}

namespace {

// Every field of KinematicLimits, by its JSON name.
struct LimitField {
  const char* name;
  double KinematicLimits::*field;
};
constexpr LimitField kLimitFields[] = {
    {"step_up", &KinematicLimits::step_up},
    {"max_drop", &KinematicLimits::max_drop},
    {"max_slope", &KinematicLimits::max_slope},
    {"body_height", &KinematicLimits::body_height},
    {"body_bottom", &KinematicLimits::body_bottom},
    {"leg_length", &KinematicLimits::leg_length},
    {"footprint_length", &KinematicLimits::footprint_length},
    {"footprint_width", &KinematicLimits::footprint_width},
    {"randomize", &KinematicLimits::randomize},
    {"path_step", &KinematicLimits::path_step},
    {"path_yaw_step", &KinematicLimits::path_yaw_step},
};

nlohmann::json LimitsObject(const KinematicLimits& k) {
  nlohmann::json j = nlohmann::json::object();
  for (const LimitField& f : kLimitFields) j[f.name] = k.*(f.field);
  return j;
}

Status LimitsFromObject(const nlohmann::json& j, const KinematicLimits& base, const std::string& what,
                        KinematicLimits* out) {
  if (!j.is_object()) return Status::Error(StatusCode::kInvalidArgument, "{}: want an object of kinematic limits", what);
  *out = base;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const LimitField* f = nullptr;
    for (const LimitField& g : kLimitFields) {
      if (it.key() == g.name) f = &g;
    }
    if (f == nullptr) return Status::Error(StatusCode::kInvalidArgument, "{}: unknown kinematic limit '{}'", what, it.key());
    if (!it.value().is_number() || !(it.value().get<double>() >= 0.0)) {
      return Status::Error(StatusCode::kInvalidArgument, "{}: '{}' must be a number >= 0", what, it.key());
    }
    out->*(f->field) = it.value().get<double>();
  }
  if (!(out->path_step > 0.0) || !(out->path_yaw_step > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "{}: path_step and path_yaw_step must be > 0", what);
  }
  return Status::Ok();
}

}  // namespace

std::string KinematicLimitsJson(const KinematicLimits& k) { return LimitsObject(k).dump(); }

std::string KinematicLimitsJson(const std::vector<KinematicLimits>& sets) {
  nlohmann::json j = nlohmann::json::array();
  for (const KinematicLimits& k : sets) j.push_back(LimitsObject(k));
  return j.dump();
}

Status ParseKinematicLimits(const std::string& json_text, const KinematicLimits& base, const std::string& what,
                            std::vector<KinematicLimits>* out) {
  out->clear();
  nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
  if (j.is_discarded()) return Status::Error(StatusCode::kInvalidArgument, "{}: not valid JSON", what);
  if (j.is_object()) j = nlohmann::json::array({j});
  if (!j.is_array() || j.empty()) {
    return Status::Error(StatusCode::kInvalidArgument, "{}: want an object or a non-empty list of objects", what);
  }
  for (std::size_t i = 0; i < j.size(); ++i) {
    KinematicLimits k;
    VOXTRAV_RETURN_IF_ERROR(LimitsFromObject(j[i], base, fmt::format("{} [{}]", what, i), &k));
    out->push_back(k);
  }
  return Status::Ok();
}

namespace {

constexpr int kBlock = 16;
constexpr char kCheckpointMagic[8] = {'V', 'T', 'C', 'K', 'P', 'T', '1', '\0'};

std::uint64_t TrialSeed(std::uint64_t seed, std::size_t voxel, int heading, int command, int trial) {
  std::uint64_t s = MixSeed(seed, static_cast<std::uint64_t>(voxel));
  s = MixSeed(s, static_cast<std::uint64_t>(heading));
  return MixSeed(s, static_cast<std::uint64_t>(command) * 65536u + static_cast<std::uint64_t>(trial));
}

// Checkpoint: magic, u64 fingerprint, u64 support count, then records of u32 voxel index,
// headings status bytes, headings x 6 success bytes.
struct Checkpoint {
  std::FILE* f = nullptr;
  std::mutex mu;
  ~Checkpoint() {
    if (f) std::fclose(f);
  }
};

std::uint64_t Fingerprint(const LabelConfig& c, std::size_t support) {
  std::uint64_t h = 1469598103934665603ull;
  for (char ch : ConfigJson(c)) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ull;
  h = MixSeed(h, support);
  return MixSeed(h, static_cast<std::uint64_t>(c.shard_index) * 1000003u + static_cast<std::uint64_t>(c.shard_count));
}

Status ReadCheckpoint(const std::string& path, std::uint64_t fp, std::size_t n, PatchLabels* L, std::size_t* done) {
  *done = 0;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::Ok();  // nothing to resume
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> guard(f, &std::fclose);
  char magic[8];
  std::uint64_t got_fp = 0, got_n = 0;
  if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kCheckpointMagic, 8) != 0 ||
      std::fread(&got_fp, sizeof(got_fp), 1, f) != 1 || std::fread(&got_n, sizeof(got_n), 1, f) != 1) {
    return Status::Error(StatusCode::kCorrupt, "checkpoint {}: bad header", path);
  }
  if (got_fp != fp || got_n != n) {
    return Status::Error(StatusCode::kInvalidArgument, "checkpoint {} was written with another configuration", path);
  }
  const std::size_t H = static_cast<std::size_t>(L->headings);
  std::vector<std::uint8_t> rec(4 + H + H * kNumCommands);
  while (std::fread(rec.data(), 1, rec.size(), f) == rec.size()) {
    std::uint32_t v = 0;
    std::memcpy(&v, rec.data(), 4);
    if (v >= n) return Status::Error(StatusCode::kCorrupt, "checkpoint {}: voxel {} out of range", path, v);
    if (!L->evaluated[v]) ++*done;
    L->evaluated[v] = 1;
    std::memcpy(&L->pose_status[v * H], rec.data() + 4, H);
    std::memcpy(&L->successes[v * H * kNumCommands], rec.data() + 4 + H, H * kNumCommands);
  }
  return Status::Ok();
}

}  // namespace

namespace {

// Places the robot for one (support top, yaw); a PoseReject as PlacePose. Thread-safe.
using PlaceFn = std::function<PoseReject(const Eigen::Vector3d& top, double yaw, StartPose* out)>;

Status CheckConfig(const LabelConfig& c) {
  if (c.trials < 1 || c.trials > 255 || c.threads < 1 || c.threads > 256 || c.shard_count < 1 ||
      c.shard_index < 0 || c.shard_index >= c.shard_count || c.poses.headings < 1 || c.poses.headings > 360) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "label config: trials 1..255, threads 1..256, 0 <= shard < count, headings 1..360");
  }
  if (!c.limit_sets.empty() && (c.backend != Backend::kKinematic || c.shard_count != 1 || c.resume)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "label config: limit sets need the kinematic backend, no shards and no resume");
  }
  return Status::Ok();
}

Status LoadRobot(const LabelConfig& c, PolicySpec* spec, RobotBodies* robot) {
  *spec = PolicySpec::AnymalCFlat();
  if (!c.policy_spec_path.empty()) VOXTRAV_RETURN_IF_ERROR(PolicySpec::LoadJson(c.policy_spec_path, spec));
  const std::string urdf = c.urdf_path.empty() ? DefaultAssetDir() + "/anymal_c/anymal_c.urdf" : c.urdf_path;
  return LoadRobotBodies(urdf, spec->joints, spec->default_angles, robot);
}

// The labelling run shared by LabelPatch and LabelGrid, on L->grid (already set): support voxels,
// shards, checkpoint and resume, the worker pool. `terrain` is the analytic scene for the mujoco
// backend (nullptr for grids: kinematic only). `po` are the start-pose options as placed (seeded).
Status RunLabelling(const LabelConfig& c, const TerrainScene* terrain, const PolicySpec& spec, const RobotBodies& robot,
                    const StartPoseOptions& po, const PlaceFn& place, PatchLabels* out, const ProgressFn& progress,
                    const std::atomic<bool>* stop, std::chrono::steady_clock::time_point t0) {
  PatchLabels& L = *out;
  L.headings = c.poses.headings;
  L.trials = c.trials;
  L.seed = c.seed;
  L.backend = c.backend;
  L.shard_index = c.shard_index;
  L.shard_count = c.shard_count;
  L.config_json = ConfigJson(c);
  L.source = c.source;
  L.support = FindSupportVoxels(L.grid, po);
  if (L.support.size() > c.max_voxels) {
    // Deterministic thinning to max_voxels, evenly over the list.
    std::vector<SupportVoxel> kept;
    kept.reserve(c.max_voxels);
    for (std::size_t i = 0; i < c.max_voxels; ++i) kept.push_back(L.support[i * L.support.size() / c.max_voxels]);
    L.support = std::move(kept);
  }
  if (!c.only_voxels.empty()) {
    auto key = [](const SupportVoxel& v) {
      return (static_cast<std::uint64_t>(v.ix) << 42) | (static_cast<std::uint64_t>(v.iy) << 21) |
             static_cast<std::uint64_t>(v.iz);
    };
    std::vector<std::uint64_t> want;
    want.reserve(c.only_voxels.size());
    for (const SupportVoxel& v : c.only_voxels) want.push_back(key(v));
    std::sort(want.begin(), want.end());
    std::vector<SupportVoxel> kept;
    for (const SupportVoxel& v : L.support) {
      if (std::binary_search(want.begin(), want.end(), key(v))) kept.push_back(v);
    }
    L.support = std::move(kept);
  }
  const std::size_t n = L.support.size();
  const std::size_t H = static_cast<std::size_t>(L.headings);
  L.evaluated.assign(n, 0);
  L.pose_status.assign(n * H, 0);
  L.successes.assign(n * H * kNumCommands, 0);
  const std::size_t S = c.limit_sets.size();
  if (S > 0) {
    if (static_cast<double>(S) * static_cast<double>(n * H * kNumCommands) > 2e9) {
      return Status::Error(StatusCode::kBudgetExceeded, "label: {} limit sets x {} voxels x {} headings is too large", S, n, H);
    }
    L.limit_set_successes.assign(S * n * H * kNumCommands, 0);
    L.limit_sets_json = KinematicLimitsJson(c.limit_sets);
  }

  std::unique_ptr<MujocoEvaluator> mj;
  if (c.backend == Backend::kMujoco) {
    if (terrain == nullptr) return Status::Error(StatusCode::kInternal, "label: mujoco backend without a scene");
    VOXTRAV_RETURN_IF_ERROR(MujocoEvaluator::Load(spec, c.trial, &mj));
    L.policy_hash = mj->policy_hash();
  } else {
    Mlp policy;
    VOXTRAV_RETURN_IF_ERROR(Mlp::LoadJson(spec.policy_path, &policy));
    L.policy_hash = MixSeed(policy.hash(), 0x6B696Eu);  // the limits were calibrated against this policy
  }
  const KinematicEvaluator kin(L.grid, robot, c.kinematic, c.trial);
  std::vector<KinematicEvaluator> sweep;
  sweep.reserve(S);
  for (const KinematicLimits& k : c.limit_sets) sweep.emplace_back(L.grid, robot, k, c.trial);
  KinematicLimits generous = c.kinematic;
  generous.step_up *= 1.5;
  generous.max_drop *= 1.5;
  generous.max_slope *= 1.3;
  generous.body_height *= 0.8;
  generous.footprint_length *= 0.8;
  generous.footprint_width *= 0.8;

  // Owned voxels; resume.
  std::vector<std::uint32_t> owned;
  for (std::size_t j = 0; j < n; ++j) {
    if (static_cast<int>(j % static_cast<std::size_t>(c.shard_count)) == c.shard_index) owned.push_back(static_cast<std::uint32_t>(j));
  }
  Checkpoint ckpt;
  std::size_t resumed = 0;
  const std::uint64_t fp = Fingerprint(c, n);
  if (!c.checkpoint_path.empty()) {
    if (c.resume) VOXTRAV_RETURN_IF_ERROR(ReadCheckpoint(c.checkpoint_path, fp, n, &L, &resumed));
    const bool fresh = !c.resume || resumed == 0;
    if (fresh) {
      ckpt.f = std::fopen(c.checkpoint_path.c_str(), "wb");
      if (!ckpt.f) return Status::Error(StatusCode::kIoError, "cannot write checkpoint {}", c.checkpoint_path);
      const std::uint64_t nn = n;
      std::fwrite(kCheckpointMagic, 1, 8, ckpt.f);
      std::fwrite(&fp, sizeof(fp), 1, ckpt.f);
      std::fwrite(&nn, sizeof(nn), 1, ckpt.f);
      std::fflush(ckpt.f);
    } else {
      ckpt.f = std::fopen(c.checkpoint_path.c_str(), "ab");
      if (!ckpt.f) return Status::Error(StatusCode::kIoError, "cannot append to checkpoint {}", c.checkpoint_path);
    }
  }
  std::vector<std::uint32_t> todo;
  for (std::uint32_t j : owned) {
    if (!L.evaluated[j]) todo.push_back(j);
  }

  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{resumed};
  std::atomic<std::uint64_t> trials_run{0};
  std::mutex err_mu;
  Status first_error;
  auto worker = [&]() {
    std::unique_ptr<MujocoWorker> w;
    if (mj) {
      const Status st = mj->MakeWorker(&w);
      if (!st.ok()) {
        std::lock_guard<std::mutex> lock(err_mu);
        first_error = st;
        return;
      }
    }
    std::vector<std::uint8_t> rec(4 + H + H * kNumCommands);
    std::uint64_t local_trials = 0;
    for (;;) {
      if (stop && stop->load()) break;
      const std::size_t b = next.fetch_add(kBlock);
      if (b >= todo.size()) break;
      const std::size_t e = std::min(todo.size(), b + kBlock);
      for (std::size_t t = b; t < e; ++t) {
        const std::size_t j = todo[t];
        const SupportVoxel& sv = L.support[j];
        const Eigen::Vector3d top = L.grid.Center(sv.ix, sv.iy, sv.iz) + Eigen::Vector3d(0, 0, 0.5 * L.grid.resolution);
        for (int h = 0; h < L.headings; ++h) {
          const double yaw = 2.0 * M_PI * h / L.headings;
          StartPose pose;
          const PoseReject rj = place(top, yaw, &pose);
          std::uint8_t& status = L.pose_status[j * H + static_cast<std::size_t>(h)];
          status = static_cast<std::uint8_t>(rj);
          if (rj != PoseReject::kNone) continue;
          std::uint8_t* succ = &L.successes[L.SuccessIndex(j, h, 0)];
          if (c.backend == Backend::kKinematic) {
            for (int cmd = 0; cmd < kNumCommands; ++cmd) {
              int ok = 0;
              for (int k = 0; k < c.trials; ++k) {
                ok += kin.Run(pose, static_cast<Command>(cmd), TrialSeed(c.seed, j, h, cmd, k)).outcome == Outcome::kSuccess;
              }
              succ[cmd] = static_cast<std::uint8_t>(ok);
              local_trials += static_cast<std::uint64_t>(c.trials);
            }
            // The same poses and trial seeds with each further limit set.
            for (std::size_t si = 0; si < S; ++si) {
              std::uint8_t* ss = &L.limit_set_successes[si * n * H * kNumCommands + L.SuccessIndex(j, h, 0)];
              for (int cmd = 0; cmd < kNumCommands; ++cmd) {
                int ok = 0;
                for (int k = 0; k < c.trials; ++k) {
                  ok += sweep[si].Run(pose, static_cast<Command>(cmd), TrialSeed(c.seed, j, h, cmd, k)).outcome ==
                        Outcome::kSuccess;
                }
                ss[cmd] = static_cast<std::uint8_t>(ok);
              }
              local_trials += static_cast<std::uint64_t>(c.trials) * kNumCommands;
            }
            continue;
          }
          if (c.prescreen) {
            bool any = false;
            for (int cmd = 0; cmd < kNumCommands && !any; ++cmd) {
              any = kin.RunWith(pose, static_cast<Command>(cmd), generous).outcome == Outcome::kSuccess;
            }
            if (!any) {
              status = kStatusPrescreened;
              continue;
            }
          }
          const Status st = w->Prepare(*terrain, pose.position);
          if (!st.ok()) {
            std::lock_guard<std::mutex> lock(err_mu);
            if (first_error.ok()) first_error = st;
            return;
          }
          if (w->Stand(pose) != Outcome::kSuccess) {
            status = kStatusStandFailed;
            continue;
          }
          for (int cmd = 0; cmd < kNumCommands; ++cmd) {
            int ok = 0;
            for (int k = 0; k < c.trials; ++k) {
              ok += w->RunTrial(static_cast<Command>(cmd), TrialSeed(c.seed, j, h, cmd, k)).outcome == Outcome::kSuccess;
            }
            succ[cmd] = static_cast<std::uint8_t>(ok);
            local_trials += static_cast<std::uint64_t>(c.trials);
          }
        }
        L.evaluated[j] = 1;
        if (ckpt.f) {
          const std::uint32_t v = static_cast<std::uint32_t>(j);
          std::memcpy(rec.data(), &v, 4);
          std::memcpy(rec.data() + 4, &L.pose_status[j * H], H);
          std::memcpy(rec.data() + 4 + H, &L.successes[j * H * kNumCommands], H * kNumCommands);
          std::lock_guard<std::mutex> lock(ckpt.mu);
          std::fwrite(rec.data(), 1, rec.size(), ckpt.f);
        }
      }
      if (ckpt.f) {
        std::lock_guard<std::mutex> lock(ckpt.mu);
        std::fflush(ckpt.f);
      }
      const std::size_t d = done.fetch_add(e - b) + (e - b);
      if (progress) progress(d, owned.size());
    }
    trials_run.fetch_add(local_trials);
  };
  const int threads = std::max(1, std::min<int>(c.threads, static_cast<int>((todo.size() + kBlock - 1) / kBlock)));
  if (threads == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  VOXTRAV_RETURN_IF_ERROR(first_error);
  L.trials_run = trials_run.load();
  L.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return Status::Ok();
}

}  // namespace

Status LabelPatch(const TerrainScene& terrain, const LabelConfig& config, PatchLabels* out, const ProgressFn& progress,
                  const std::atomic<bool>* stop) {
  const auto t0 = std::chrono::steady_clock::now();
  VOXTRAV_RETURN_IF_ERROR(CheckConfig(config));
  LabelConfig c = config;
  if (c.source.empty()) c.source = "scene";
  PolicySpec spec;
  RobotBodies robot;
  VOXTRAV_RETURN_IF_ERROR(LoadRobot(c, &spec, &robot));
  PatchLabels L;
  VOXTRAV_RETURN_IF_ERROR(Voxelize(terrain, c.voxelize, &L.grid));
  StartPoseOptions po = c.poses;
  po.seed = MixSeed(c.seed, 77);
  if (po.ground_gradient < 0.0) po.ground_gradient = GroundMaxGradient(terrain.ground);
  Scene scene;
  VOXTRAV_RETURN_IF_ERROR(terrain.BuildRaycastScene(&scene));
  const PlaceFn place = [&](const Eigen::Vector3d& top, double yaw, StartPose* pose) {
    return PlacePose(terrain, scene, robot, top, yaw, po, pose);
  };
  VOXTRAV_RETURN_IF_ERROR(RunLabelling(c, &terrain, spec, robot, po, place, &L, progress, stop, t0));
  *out = std::move(L);
  return Status::Ok();
}

Status LabelGrid(const VoxelGrid& grid, const LabelConfig& config, PatchLabels* out, const ProgressFn& progress,
                 const std::atomic<bool>* stop) {
  const auto t0 = std::chrono::steady_clock::now();
  VOXTRAV_RETURN_IF_ERROR(CheckConfig(config));
  if (config.backend == Backend::kMujoco) {
    return Status::Error(StatusCode::kUnsupported,
                         "label: the mujoco backend needs an analytic scene (primitives and a heightfield), not an "
                         "occupancy grid; use the kinematic backend for OctoMaps, meshes and grids");
  }
  if (grid.nx < 1 || grid.ny < 1 || grid.nz < 1 || !(grid.resolution > 0.0) ||
      grid.occupancy.size() != static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny) *
                                   static_cast<std::size_t>(grid.nz)) {
    return Status::Error(StatusCode::kInvalidArgument, "label: grid {} x {} x {} at {} m with {} cells is malformed",
                         grid.nx, grid.ny, grid.nz, grid.resolution, grid.occupancy.size());
  }
  LabelConfig c = config;
  if (c.source.empty()) c.source = "grid";
  c.voxelize.resolution = grid.resolution;
  PolicySpec spec;
  RobotBodies robot;
  VOXTRAV_RETURN_IF_ERROR(LoadRobot(c, &spec, &robot));
  PatchLabels L;
  L.grid = grid;
  StartPoseOptions po = c.poses;
  po.seed = MixSeed(c.seed, 77);
  const GridPlacer placer(L.grid);
  const PlaceFn place = [&](const Eigen::Vector3d& top, double yaw, StartPose* pose) {
    return placer.Place(robot, top, yaw, po, pose);
  };
  VOXTRAV_RETURN_IF_ERROR(RunLabelling(c, nullptr, spec, robot, po, place, &L, progress, stop, t0));
  *out = std::move(L);
  return Status::Ok();
}


Aggregates Aggregate(const PatchLabels& L) {
  const std::size_t n = L.support.size();
  const std::size_t H = static_cast<std::size_t>(L.headings);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Aggregates a;
  a.c1.assign(n, nan);
  a.c18.assign(n * 18, nan);
  a.c4.assign(n * 4, nan);
  const double cmd_dir[4] = {0.0, M_PI, 0.5 * M_PI, -0.5 * M_PI};  // forward, backward, left, right
  for (std::size_t v = 0; v < n; ++v) {
    if (!L.evaluated[v]) continue;
    double s1 = 0, t1 = 0;
    double s18[18] = {}, t18[18] = {};
    double s4[4] = {}, t4[4] = {};
    for (std::size_t h = 0; h < H; ++h) {
      const std::uint8_t st = L.pose_status[v * H + h];
      if (st != 0 && st != kStatusStandFailed && st != kStatusPrescreened) continue;
      const std::size_t bin18 = (h * 36 / H) % 18;  // 10-degree steps, heading and heading + 180 deg folded
      const double yaw = 2.0 * M_PI * static_cast<double>(h) / static_cast<double>(H);
      for (int cmd = 0; cmd < kNumCommands; ++cmd) {
        const double s = L.successes[L.SuccessIndex(v, static_cast<int>(h), cmd)];
        s1 += s; t1 += L.trials;
        s18[bin18] += s; t18[bin18] += L.trials;
        if (cmd < 4) {
          const double dir = WrapAngle(yaw + cmd_dir[cmd]);
          const int b = static_cast<int>(std::lround(dir / (0.5 * M_PI))) & 3;
          s4[b] += s; t4[b] += L.trials;
        }
      }
    }
    a.c1[v] = t1 > 0 ? static_cast<float>(s1 / t1) : 0.0f;
    for (int k = 0; k < 18; ++k) a.c18[v * 18 + static_cast<std::size_t>(k)] = t18[k] > 0 ? static_cast<float>(s18[k] / t18[k]) : (t1 > 0 ? nan : 0.0f);
    for (int k = 0; k < 4; ++k) a.c4[v * 4 + static_cast<std::size_t>(k)] = t4[k] > 0 ? static_cast<float>(s4[k] / t4[k]) : (t1 > 0 ? nan : 0.0f);
  }
  return a;
}

Status MergeLabels(const std::vector<PatchLabels>& parts, PatchLabels* out) {
  if (parts.empty()) return Status::Error(StatusCode::kInvalidArgument, "merge: no inputs");
  PatchLabels m = parts[0];
  for (std::size_t p = 1; p < parts.size(); ++p) {
    const PatchLabels& q = parts[p];
    if (q.support.size() != m.support.size() || q.headings != m.headings || q.trials != m.trials || q.seed != m.seed ||
        q.backend != m.backend || q.policy_hash != m.policy_hash || q.grid.nx != m.grid.nx || q.grid.ny != m.grid.ny ||
        q.grid.nz != m.grid.nz || q.source != m.source) {
      return Status::Error(StatusCode::kInvalidArgument, "merge: part {} belongs to another patch or configuration", p);
    }
    const std::size_t H = static_cast<std::size_t>(m.headings);
    for (std::size_t v = 0; v < m.support.size(); ++v) {
      if (!q.evaluated[v]) continue;
      if (m.evaluated[v]) return Status::Error(StatusCode::kInvalidArgument, "merge: voxel {} is in two parts", v);
      m.evaluated[v] = 1;
      std::memcpy(&m.pose_status[v * H], &q.pose_status[v * H], H);
      std::memcpy(&m.successes[v * H * kNumCommands], &q.successes[v * H * kNumCommands], H * kNumCommands);
    }
    m.trials_run += q.trials_run;
    m.seconds += q.seconds;
  }
  m.shard_index = 0;
  m.shard_count = 1;
  *out = std::move(m);
  return Status::Ok();
}

}  // namespace voxtrav::sim::labels

#include "voxtrav/sim/labels/mujoco_backend.hpp"

#include <fmt/format.h>
#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

namespace voxtrav::sim::labels {
namespace {

std::mutex& CompileMutex() {
  static std::mutex m;
  return m;
}

void QuietWarning(const char*) {}

std::string Dirname(const std::string& p) {
  const auto pos = p.find_last_of('/');
  return pos == std::string::npos ? std::string(".") : p.substr(0, pos);
}

// Compiles MJCF text from memory (MuJoCo 2.2.2: through a one-file virtual file system).
// Serialised: MuJoCo 2.2.2's XML compiler is not documented as re-entrant.
Status CompileXml(const std::string& xml, mjModel** out) {
  std::lock_guard<std::mutex> lock(CompileMutex());
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "voxtrav_model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    return Status::Error(StatusCode::kInternal, "mujoco: cannot create VFS file");
  }
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char err[1000] = {};
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (m == nullptr) return Status::Error(StatusCode::kCorrupt, "mujoco: {}", err);
  *out = m;
  return Status::Ok();
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Indices resolved by name in a compiled model.
struct RobotIndex {
  std::vector<int> qpos;      // per policy joint
  std::vector<int> dof;       // per policy joint
  std::vector<int> actuator;  // per policy joint
  int base_body = -1;
  std::vector<int> foot_geoms;
};

Status Resolve(const mjModel* m, const PolicySpec& spec, RobotIndex* ix) {
  ix->qpos.clear();
  ix->dof.clear();
  ix->actuator.clear();
  for (const std::string& jn : spec.joints) {
    const int j = mj_name2id(m, mjOBJ_JOINT, jn.c_str());
    if (j < 0) return Status::Error(StatusCode::kNotFound, "joint '{}' not in the robot model", jn);
    if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE) {
      return Status::Error(StatusCode::kInvalidArgument, "joint '{}' is not 1-dof", jn);
    }
    int act = -1;
    for (int a = 0; a < m->nu; ++a) {
      if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == j) act = a;
    }
    if (act < 0) return Status::Error(StatusCode::kNotFound, "joint '{}' has no actuator", jn);
    ix->qpos.push_back(m->jnt_qposadr[j]);
    ix->dof.push_back(m->jnt_dofadr[j]);
    ix->actuator.push_back(act);
  }
  ix->base_body = mj_name2id(m, mjOBJ_BODY, spec.base_body.c_str());
  if (ix->base_body < 0) return Status::Error(StatusCode::kNotFound, "base body '{}' missing", spec.base_body);
  const int bj = m->body_jntadr[ix->base_body];
  if (m->body_jntnum[ix->base_body] != 1 || m->jnt_type[bj] != mjJNT_FREE || m->jnt_qposadr[bj] != 0) {
    return Status::Error(StatusCode::kInvalidArgument, "base body must carry the model's first, free joint");
  }
  ix->foot_geoms.clear();
  for (const std::string& g : spec.foot_geoms) {
    const int id = mj_name2id(m, mjOBJ_GEOM, g.c_str());
    if (id < 0) return Status::Error(StatusCode::kNotFound, "foot geom '{}' missing", g);
    ix->foot_geoms.push_back(id);
  }
  for (const std::string& b : spec.collision_bodies) {
    if (mj_name2id(m, mjOBJ_BODY, b.c_str()) < 0) {
      return Status::Error(StatusCode::kNotFound, "collision body '{}' missing", b);
    }
  }
  return Status::Ok();
}

// Turns every position actuator into a plain torque motor (gain 1, no bias, no control limit; the
// force range stays) and sets the time step.
void ToTorqueMotors(mjModel* m, const PolicySpec& spec) {
  m->opt.timestep = spec.sim_dt;
  for (int a = 0; a < m->nu; ++a) {
    m->actuator_gaintype[a] = mjGAIN_FIXED;
    m->actuator_biastype[a] = mjBIAS_NONE;
    for (int k = 0; k < mjNGAIN; ++k) m->actuator_gainprm[a * mjNGAIN + k] = 0.0;
    for (int k = 0; k < mjNBIAS; ++k) m->actuator_biasprm[a * mjNBIAS + k] = 0.0;
    m->actuator_gainprm[a * mjNGAIN] = 1.0;
    m->actuator_ctrllimited[a] = 0;
  }
}

std::string G(double v) { return fmt::format("{:.9g}", v); }

}  // namespace

const char* CommandName(Command c) noexcept {
  switch (c) {
    case Command::kForward: return "forward";
    case Command::kBackward: return "backward";
    case Command::kLeft: return "left";
    case Command::kRight: return "right";
    case Command::kYawLeft: return "yaw_left";
    case Command::kYawRight: return "yaw_right";
  }
  return "?";
}

const char* OutcomeName(Outcome o) noexcept {
  switch (o) {
    case Outcome::kSuccess: return "success";
    case Outcome::kTimeout: return "timeout";
    case Outcome::kCollision: return "collision";
    case Outcome::kTilt: return "tilt";
    case Outcome::kFall: return "fall";
    case Outcome::kUnstable: return "unstable";
    case Outcome::kStandFailed: return "stand_failed";
  }
  return "?";
}

PolicySpec PolicySpec::AnymalCFlat(const std::string& asset_dir) {
  const std::string dir = asset_dir.empty() ? DefaultAssetDir() : asset_dir;
  PolicySpec s;
  s.mjcf_path = dir + "/anymal_c/anymal_c.mjcf.xml";
  s.policy_path = dir + "/policies/anymal_c_flat/policy_mlp.json";
  s.actuator_path = dir + "/policies/anymal_c_flat/actuator_lstm.json";
  for (const char* leg : {"LF", "LH", "RF", "RH"}) {
    const bool front = leg[1] == 'F';
    for (const char* j : {"HAA", "HFE", "KFE"}) {
      s.joints.push_back(std::string(leg) + "_" + j);
      double a = 0.0;
      if (j[0] == 'H' && j[1] == 'F') a = front ? 0.4 : -0.4;
      if (j[0] == 'K') a = front ? -0.8 : 0.8;
      s.default_angles.push_back(a);
    }
    s.collision_bodies.push_back(std::string(leg) + "_THIGH");
    s.collision_bodies.push_back(std::string(leg) + "_SHANK");
    s.foot_geoms.push_back(std::string(leg) + "_FOOT");
  }
  s.collision_bodies.push_back("base");
  return s;
}

Status PolicySpec::LoadJson(const std::string& path, PolicySpec* out) {
  std::ifstream in(path);
  if (!in) return Status::Error(StatusCode::kNotFound, "cannot open policy spec {}", path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kCorrupt, "{}: {}", path, e.what());
  }
  const std::string dir = Dirname(path);
  auto rel = [&](const std::string& p) { return (!p.empty() && p[0] == '/') ? p : dir + "/" + p; };
  PolicySpec s;
  try {
    s.mjcf_path = rel(j.at("mjcf").get<std::string>());
    s.policy_path = rel(j.at("policy").get<std::string>());
    const std::string act = j.value("actuator", std::string("network"));
    if (act == "network") {
      s.actuator = Actuator::kNetwork;
      s.actuator_path = rel(j.at("actuator_network").get<std::string>());
    } else if (act == "pd") {
      s.actuator = Actuator::kPd;
      s.kp = j.value("kp", s.kp);
      s.kd = j.value("kd", s.kd);
    } else {
      return Status::Error(StatusCode::kInvalidArgument, "{}: actuator must be network or pd", path);
    }
    s.joints = j.at("joints").get<std::vector<std::string>>();
    s.default_angles = j.at("default_angles").get<std::vector<double>>();
    s.base_body = j.value("base_body", s.base_body);
    s.collision_bodies = j.at("collision_bodies").get<std::vector<std::string>>();
    s.foot_geoms = j.at("foot_geoms").get<std::vector<std::string>>();
    s.action_scale = j.value("action_scale", s.action_scale);
    s.policy_dt = j.value("policy_dt", s.policy_dt);
    s.sim_dt = j.value("sim_dt", s.sim_dt);
    if (j.contains("observation_scales")) {
      const auto& o = j["observation_scales"];
      s.scale_lin_vel = o.value("lin_vel", s.scale_lin_vel);
      s.scale_ang_vel = o.value("ang_vel", s.scale_ang_vel);
      if (o.contains("command")) s.scale_command = o["command"].get<std::array<double, 3>>();
      s.scale_joint_pos = o.value("joint_pos", s.scale_joint_pos);
      s.scale_joint_vel = o.value("joint_vel", s.scale_joint_vel);
    }
    s.clip_observation = j.value("clip_observation", s.clip_observation);
    s.clip_action = j.value("clip_action", s.clip_action);
    s.nominal_friction = j.value("nominal_friction", s.nominal_friction);
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kCorrupt, "{}: {}", path, e.what());
  }
  *out = std::move(s);
  return Status::Ok();
}

MujocoEvaluator::~MujocoEvaluator() = default;

std::uint64_t MujocoEvaluator::policy_hash() const noexcept {
  std::uint64_t h = MixSeed(policy_.hash(), actuator_.hash());
  h = MixSeed(h, static_cast<std::uint64_t>(spec_.action_scale * 1e6));
  h = MixSeed(h, static_cast<std::uint64_t>(spec_.actuator));
  return h;
}

Status MujocoEvaluator::Load(const PolicySpec& spec, const TrialConfig& config,
                             std::unique_ptr<MujocoEvaluator>* out) {
  if (spec.joints.empty() || spec.joints.size() != spec.default_angles.size()) {
    return Status::Error(StatusCode::kInvalidArgument, "policy spec: {} joints but {} default angles",
                         spec.joints.size(), spec.default_angles.size());
  }
  if (!(spec.sim_dt > 0.0) || !(spec.policy_dt >= spec.sim_dt)) {
    return Status::Error(StatusCode::kInvalidArgument, "policy spec: need 0 < sim_dt <= policy_dt");
  }
  const double ratio = spec.policy_dt / spec.sim_dt;
  if (std::fabs(ratio - std::round(ratio)) > 1e-6) {
    return Status::Error(StatusCode::kInvalidArgument, "policy spec: policy_dt must be a multiple of sim_dt");
  }
  if (spec.foot_geoms.empty()) return Status::Error(StatusCode::kInvalidArgument, "policy spec: no foot geoms");
  if (!(config.time_limit > 0.0) || !(config.stand_time >= 0.0) || !(config.crop_radius > 1.0) ||
      !(config.crop_cell > 0.0) || config.crop_cell > config.crop_radius ||
      !(config.friction_min > 0.0) || config.friction_max < config.friction_min ||
      !(config.position_tolerance > 0.0) || !(config.yaw_tolerance > 0.0) ||
      !(config.max_speed >= config.min_speed) || !(config.max_yaw_rate >= config.min_yaw_rate)) {
    return Status::Error(StatusCode::kInvalidArgument, "trial config: inconsistent values");
  }
  std::unique_ptr<MujocoEvaluator> ev(new MujocoEvaluator());
  ev->spec_ = spec;
  ev->config_ = config;
  mju_user_warning = QuietWarning;
  {
    std::ifstream in(spec.mjcf_path);
    if (!in) return Status::Error(StatusCode::kNotFound, "cannot open robot model {}", spec.mjcf_path);
    std::stringstream ss;
    ss << in.rdbuf();
    ev->robot_xml_ = ss.str();
  }
  if (ev->robot_xml_.find("<worldbody>") == std::string::npos) {
    return Status::Error(StatusCode::kCorrupt, "{}: no <worldbody>", spec.mjcf_path);
  }
  VOXTRAV_RETURN_IF_ERROR(Mlp::LoadJson(spec.policy_path, &ev->policy_));
  const int nj = static_cast<int>(spec.joints.size());
  if (ev->policy_.input_size() != 12 + 3 * nj || ev->policy_.output_size() != nj) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "policy {} has {} inputs / {} outputs; {} joints need {} / {}",
                         spec.policy_path, ev->policy_.input_size(), ev->policy_.output_size(), nj,
                         12 + 3 * nj, nj);
  }
  if (spec.actuator == PolicySpec::Actuator::kNetwork) {
    VOXTRAV_RETURN_IF_ERROR(LstmNet::LoadJson(spec.actuator_path, &ev->actuator_));
    if (ev->actuator_.input_size() != 2 || ev->actuator_.output_size() != 1) {
      return Status::Error(StatusCode::kInvalidArgument, "actuator network must map 2 -> 1");
    }
  }
  mjModel* raw = nullptr;
  VOXTRAV_RETURN_IF_ERROR(CompileXml(ev->robot_xml_, &raw).WithContext(spec.mjcf_path));
  ModelPtr m(raw);
  RobotIndex ix;
  VOXTRAV_RETURN_IF_ERROR(Resolve(m.get(), spec, &ix).WithContext(spec.mjcf_path));
  DataPtr d(mj_makeData(m.get()));
  d->qpos[0] = d->qpos[1] = d->qpos[2] = 0.0;
  d->qpos[3] = 1.0;
  d->qpos[4] = d->qpos[5] = d->qpos[6] = 0.0;
  for (int p = 0; p < nj; ++p) d->qpos[ix.qpos[static_cast<std::size_t>(p)]] = spec.default_angles[static_cast<std::size_t>(p)];
  mj_kinematics(m.get(), d.get());
  double lowest = 1e9;
  for (int g : ix.foot_geoms) lowest = std::min(lowest, d->geom_xpos[3 * g + 2] - m->geom_size[3 * g]);
  ev->nominal_base_height_ = -lowest;
  *out = std::move(ev);
  return Status::Ok();
}

namespace {

// Near model (see mujoco_backend.hpp). Performance knobs only: no result depends on them.
// Half-size of the near square around its centre, m. ANYmal's geoms reach about 0.63 m from the
// base origin (bounding spheres included), so a robot that started within kNearReuse of the
// centre leaves the square only after its base moved more than about 0.6 m (the goals are 0.4 m
// or 45 deg away); then the run is repeated on the full crop (bench_sim_throughput on its
// generated 32 m patch: 1 repeated run in 60 poses x 6 commands). Smaller squares hold fewer
// primitives (cheaper steps) but make repeats more frequent.
constexpr double kNearHalfSize = 1.5;
// How far a start position may lie from the near centre (per axis, m) for the near model to be
// reused for it (the headings of a voxel share a start position).
constexpr double kNearReuse = 0.25;
// Gap kept between a robot geom's bounding sphere and the near square's edge, on top of the
// largest contact margin of the model, m (covers the 9-digit rounding of the MJCF text).
constexpr double kGuardClearance = 1e-3;

// The terrain of one crop cell as the full crop compiles it: the heightfield vertex window and its
// height normalisation (a plane when the window is smaller than 2 x 2 vertices) and the
// primitives whose world bounds touch the crop square, in scene order.
struct Crop {
  double ccx = 0.0, ccy = 0.0;  // crop centre, world frame, m
  int hx0 = 0, hy0 = 0, hnx = 0, hny = 0;
  double zmin = 0.0, zrange = 1.0;  // m
  std::vector<std::size_t> prims;   // indices into TerrainScene::primitives
};

bool HasHfield(const Crop& c) { return c.hnx >= 2 && c.hny >= 2; }

// True if the xy extent of `b` meets the square [x_lo, x_hi] x [y_lo, y_hi] (closed).
bool MeetsSquare(const Eigen::AlignedBox3d& b, double x_lo, double x_hi, double y_lo, double y_hi) {
  return !(b.min().x() > x_hi || b.max().x() < x_lo || b.min().y() > y_hi || b.max().y() < y_lo);
}

// The crop of `scene` centred at (ccx, ccy) with half-size R (world frame, m).
Crop MakeCrop(const TerrainScene& scene, double ccx, double ccy, double R) {
  Crop c;
  c.ccx = ccx;
  c.ccy = ccy;
  const Heightfield& g = scene.ground;
  if (!g.empty()) {
    const double sp = g.spacing();
    c.hx0 = std::max(0, static_cast<int>(std::floor((ccx - R - g.x0()) / sp)));
    c.hy0 = std::max(0, static_cast<int>(std::floor((ccy - R - g.y0()) / sp)));
    const int hx1 = std::min(g.nx() - 1, static_cast<int>(std::ceil((ccx + R - g.x0()) / sp)));
    const int hy1 = std::min(g.ny() - 1, static_cast<int>(std::ceil((ccy + R - g.y0()) / sp)));
    c.hnx = hx1 - c.hx0 + 1;
    c.hny = hy1 - c.hy0 + 1;
  }
  if (HasHfield(c)) {
    double zmax = -1e300;
    c.zmin = 1e300;
    for (int iy = c.hy0; iy < c.hy0 + c.hny; ++iy) {
      for (int ix = c.hx0; ix < c.hx0 + c.hnx; ++ix) {
        c.zmin = std::min(c.zmin, g.vertex(ix, iy));
        zmax = std::max(zmax, g.vertex(ix, iy));
      }
    }
    c.zrange = std::max(zmax - c.zmin, 1e-3);
  }
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    if (MeetsSquare(scene.primitives[i].WorldBounds(), ccx - R, ccx + R, ccy - R, ccy + R)) c.prims.push_back(i);
  }
  return c;
}

// The robot MJCF with the crop's ground (hfield heights filled in after compilation) and the
// primitives `prims` (a subsequence of crop.prims) as world-body geoms (group 0, robot geoms are
// group 3). A geom's text does not depend on which other primitives are listed.
std::string CropXml(const std::string& robot_xml, const TerrainScene& scene, const Crop& crop, double R,
                    const std::vector<std::size_t>& prims) {
  std::string assets;
  std::string geoms;
  const Heightfield& g = scene.ground;
  if (HasHfield(crop)) {
    const double sp = g.spacing();
    const double rx = 0.5 * sp * (crop.hnx - 1), ry = 0.5 * sp * (crop.hny - 1);
    assets = fmt::format("<asset><hfield name=\"vt_ground\" nrow=\"{}\" ncol=\"{}\" size=\"{} {} {} {}\"/></asset>\n",
                         crop.hny, crop.hnx, G(rx), G(ry), G(crop.zrange), G(1.0));
    geoms += fmt::format("<geom name=\"vt_ground\" type=\"hfield\" hfield=\"vt_ground\" pos=\"{} {} {}\"/>\n",
                         G(g.x0() + sp * crop.hx0 + rx), G(g.y0() + sp * crop.hy0 + ry), G(crop.zmin));
  } else {
    const double z = scene.GroundHeight(crop.ccx, crop.ccy);
    geoms += fmt::format("<geom name=\"vt_ground\" type=\"plane\" size=\"{} {} 0.1\" pos=\"{} {} {}\"/>\n",
                         G(R + 2.0), G(R + 2.0), G(crop.ccx), G(crop.ccy), G(z));
  }
  for (std::size_t i : prims) {
    const Primitive& p = scene.primitives[i];
    const Eigen::Vector3d t = p.T_world_prim.translation();
    const Eigen::Quaterniond q(p.T_world_prim.rotation());
    std::string type, size;
    switch (p.shape) {
      case Shape::kBox: type = "box"; size = fmt::format("{} {} {}", G(p.size.x() / 2), G(p.size.y() / 2), G(p.size.z() / 2)); break;
      case Shape::kCylinder: type = "cylinder"; size = fmt::format("{} {}", G(p.size.x()), G(p.size.y() / 2)); break;
      case Shape::kSphere: type = "sphere"; size = G(p.size.x()); break;
      case Shape::kCapsule: type = "capsule"; size = fmt::format("{} {}", G(p.size.x()), G(p.size.y() / 2)); break;
    }
    geoms += fmt::format("<geom type=\"{}\" size=\"{}\" pos=\"{} {} {}\" quat=\"{} {} {} {}\"/>\n", type, size,
                         G(t.x()), G(t.y()), G(t.z()), G(q.w()), G(q.x()), G(q.y()), G(q.z()));
  }
  std::string xml = robot_xml;
  const std::size_t wb = xml.find("<worldbody>");
  xml.insert(wb + std::strlen("<worldbody>"), "\n" + geoms);
  xml.insert(wb, assets);
  return xml;
}

// One compiled scene (robot + terrain) with its data and what the trial loop reads from it. The
// robot's body ids are the same in every scene of a worker (terrain geoms belong to the world
// body); its geom ids are not.
struct SceneModel {
  ModelPtr m;
  DataPtr d;
  RobotIndex ix;
  std::vector<std::uint8_t> checked_geom;  // 1: base/thigh/shank geom (not a foot)
  std::vector<std::uint8_t> terrain_geom;  // 1: world-body geom
  std::vector<int> friction_geoms;         // feet and terrain: randomized friction
  std::vector<int> robot_geoms;            // every geom not on the world body
  double nominal_base_mass = 0.0;          // kg
  // Near square shrunk by the guard clearance (world xy, m): while every robot geom's bounding
  // sphere lies inside it, no primitive left out of this scene can touch the robot. Unguarded
  // for the full crop.
  bool guarded = false;
  double x_lo = 0.0, x_hi = 0.0, y_lo = 0.0, y_hi = 0.0;
};

// Compiles `xml`, turns the actuators into torque motors, fills the heightfield from `crop` and
// resolves the robot into *out. `square`: the near square (x_lo, x_hi, y_lo, y_hi; m) this
// scene's primitives were selected by, or nullptr for the full crop. Allocates.
Status CompileScene(const std::string& xml, const PolicySpec& spec, const TerrainScene& scene, const Crop& crop,
                    const std::array<double, 4>* square, SceneModel* out) {
  // Debug aid: VOXTRAV_DUMP_MJCF=<path> writes the composed model of every compilation there.
  if (const char* dump = std::getenv("VOXTRAV_DUMP_MJCF"); dump != nullptr && dump[0] != '\0') {
    std::ofstream(dump) << xml;
  }
  mjModel* raw = nullptr;
  VOXTRAV_RETURN_IF_ERROR(CompileXml(xml, &raw).WithContext("terrain crop"));
  ModelPtr m(raw);
  ToTorqueMotors(m.get(), spec);
  if (HasHfield(crop)) {
    const Heightfield& g = scene.ground;
    const int h = mj_name2id(m.get(), mjOBJ_HFIELD, "vt_ground");
    float* data = m->hfield_data + m->hfield_adr[h];
    for (int r = 0; r < crop.hny; ++r) {
      for (int c = 0; c < crop.hnx; ++c) {
        data[r * crop.hnx + c] = static_cast<float>((g.vertex(crop.hx0 + c, crop.hy0 + r) - crop.zmin) / crop.zrange);
      }
    }
  }
  SceneModel sm;
  VOXTRAV_RETURN_IF_ERROR(Resolve(m.get(), spec, &sm.ix));
  sm.checked_geom.assign(static_cast<std::size_t>(m->ngeom), 0);
  sm.terrain_geom.assign(static_cast<std::size_t>(m->ngeom), 0);
  std::vector<int> bodies;
  for (const std::string& b : spec.collision_bodies) bodies.push_back(mj_name2id(m.get(), mjOBJ_BODY, b.c_str()));
  double margin = 0.0;
  for (int gi = 0; gi < m->ngeom; ++gi) {
    margin = std::max(margin, m->geom_margin[gi]);
    const int b = m->geom_bodyid[gi];
    if (b == 0) {
      sm.terrain_geom[static_cast<std::size_t>(gi)] = 1;
      sm.friction_geoms.push_back(gi);
    } else {
      sm.robot_geoms.push_back(gi);
    }
    if (std::find(bodies.begin(), bodies.end(), b) != bodies.end() &&
        std::find(sm.ix.foot_geoms.begin(), sm.ix.foot_geoms.end(), gi) == sm.ix.foot_geoms.end()) {
      sm.checked_geom[static_cast<std::size_t>(gi)] = 1;
    }
  }
  for (int f : sm.ix.foot_geoms) sm.friction_geoms.push_back(f);
  if (square != nullptr) {
    const double c = margin + kGuardClearance;
    sm.guarded = true;
    sm.x_lo = (*square)[0] + c;
    sm.x_hi = (*square)[1] - c;
    sm.y_lo = (*square)[2] + c;
    sm.y_hi = (*square)[3] - c;
  }
  sm.nominal_base_mass = m->body_mass[sm.ix.base_body];
  sm.d.reset(mj_makeData(m.get()));
  sm.m = std::move(m);
  *out = std::move(sm);
  return Status::Ok();
}

}  // namespace

struct MujocoWorker::Impl {
  // The full crop of the current crop cell (the reference every result is defined on) and the
  // near model (same ground, only the primitives near `near_x, near_y`); near_is_full: there is no
  // separate near model (it would hold every primitive of the crop), `full` serves as both.
  SceneModel full, near;
  Crop crop;  // of the current crop cell
  bool near_is_full = true;
  double near_x = 0.0, near_y = 0.0;  // near centre, world frame, m
  const TerrainScene* scene = nullptr;
  long long cell_x = 0, cell_y = 0;
  bool compiled = false;

  int nj = 0;
  int substeps = 4;
  Mlp::Workspace mlp_ws;
  std::vector<LstmNet::State> lstm;       // per policy joint
  std::vector<LstmNet::State> lstm_snap;
  std::vector<float> obs;
  std::vector<float> action;
  std::vector<float> prev_action;
  std::vector<float> prev_action_snap;
  std::vector<double> target;
  std::vector<double> qpos_snap, qvel_snap, act_snap, warm_snap;
  double time_snap = 0.0;
  bool have_snapshot = false;

  SceneModel& Near() { return near_is_full ? full : near; }
};

MujocoWorker::MujocoWorker(const MujocoEvaluator* ev) : ev_(ev), impl_(std::make_unique<Impl>()) {}
MujocoWorker::~MujocoWorker() = default;

Status MujocoEvaluator::MakeWorker(std::unique_ptr<MujocoWorker>* out) const {
  std::unique_ptr<MujocoWorker> w(new MujocoWorker(this));
  MujocoWorker::Impl& s = *w->impl_;
  s.nj = static_cast<int>(spec_.joints.size());
  s.substeps = static_cast<int>(std::lround(spec_.policy_dt / spec_.sim_dt));
  s.mlp_ws = policy_.MakeWorkspace();
  if (spec_.actuator == PolicySpec::Actuator::kNetwork) {
    s.lstm.assign(static_cast<std::size_t>(s.nj), actuator_.MakeState());
    s.lstm_snap = s.lstm;
  }
  s.obs.assign(static_cast<std::size_t>(policy_.input_size()), 0.0f);
  s.action.assign(static_cast<std::size_t>(s.nj), 0.0f);
  s.prev_action = s.action;
  s.prev_action_snap = s.action;
  s.target.assign(static_cast<std::size_t>(s.nj), 0.0);
  *out = std::move(w);
  return Status::Ok();
}

Status MujocoWorker::Prepare(const TerrainScene& scene, const Eigen::Vector3d& start) {
  Impl& s = *impl_;
  const TrialConfig& cfg = ev_->config_;
  const long long cx = std::llround(start.x() / cfg.crop_cell);
  const long long cy = std::llround(start.y() / cfg.crop_cell);
  const bool same_cell = s.compiled && s.scene == &scene && cx == s.cell_x && cy == s.cell_y;
  if (same_cell && (s.near_is_full || (std::fabs(start.x() - s.near_x) <= kNearReuse &&
                                       std::fabs(start.y() - s.near_y) <= kNearReuse))) {
    return Status::Ok();
  }
  s.compiled = false;
  s.have_snapshot = false;
  const double R = cfg.crop_radius;
  if (!same_cell) {
    s.crop = MakeCrop(scene, static_cast<double>(cx) * cfg.crop_cell, static_cast<double>(cy) * cfg.crop_cell, R);
    VOXTRAV_RETURN_IF_ERROR(CompileScene(CropXml(ev_->robot_xml_, scene, s.crop, R, s.crop.prims), ev_->spec_, scene,
                                         s.crop, nullptr, &s.full));
    ++compiles_;
    s.qpos_snap.assign(static_cast<std::size_t>(s.full.m->nq), 0.0);
    s.qvel_snap.assign(static_cast<std::size_t>(s.full.m->nv), 0.0);
    s.warm_snap.assign(static_cast<std::size_t>(s.full.m->nv), 0.0);
    s.act_snap.assign(static_cast<std::size_t>(s.full.m->na), 0.0);
    s.scene = &scene;
    s.cell_x = cx;
    s.cell_y = cy;
  }
  const std::array<double, 4> square{start.x() - kNearHalfSize, start.x() + kNearHalfSize,
                                     start.y() - kNearHalfSize, start.y() + kNearHalfSize};
  std::vector<std::size_t> near_prims;
  for (std::size_t i : s.crop.prims) {
    if (MeetsSquare(scene.primitives[i].WorldBounds(), square[0], square[1], square[2], square[3])) near_prims.push_back(i);
  }
  s.near_is_full = near_prims.size() == s.crop.prims.size();
  if (!s.near_is_full) {
    VOXTRAV_RETURN_IF_ERROR(CompileScene(CropXml(ev_->robot_xml_, scene, s.crop, R, near_prims), ev_->spec_, scene,
                                         s.crop, &square, &s.near));
    ++compiles_;
    s.near_x = start.x();
    s.near_y = start.y();
  }
  s.compiled = true;
  return Status::Ok();
}

// Implementation helpers on the worker's state (kept out of the header).
namespace detail_mj {

using Impl = MujocoWorker::Impl;

inline Eigen::Matrix3d BaseRotation(const mjData* d) {
  const Eigen::Quaterniond q(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6]);
  return q.normalized().toRotationMatrix();
}

// Fills obs from sm's state, runs the policy, sets targets.
void PolicyStep(Impl* s, const SceneModel& sm, const PolicySpec& spec, const Mlp& policy, const double cmd[3]) {
  const mjData* d = sm.d.get();
  const Eigen::Matrix3d R = BaseRotation(d);
  const Eigen::Vector3d v_b = R.transpose() * Eigen::Vector3d(d->qvel[0], d->qvel[1], d->qvel[2]);
  const Eigen::Vector3d g_b = R.transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
  float* o = s->obs.data();
  int k = 0;
  for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(v_b[i] * spec.scale_lin_vel);
  for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(d->qvel[3 + i] * spec.scale_ang_vel);
  for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(g_b[i]);
  for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(cmd[i] * spec.scale_command[static_cast<std::size_t>(i)]);
  for (int p = 0; p < s->nj; ++p) {
    const std::size_t up = static_cast<std::size_t>(p);
    o[k++] = static_cast<float>((d->qpos[sm.ix.qpos[up]] - spec.default_angles[up]) * spec.scale_joint_pos);
  }
  for (int p = 0; p < s->nj; ++p) o[k++] = static_cast<float>(d->qvel[sm.ix.dof[static_cast<std::size_t>(p)]] * spec.scale_joint_vel);
  for (int p = 0; p < s->nj; ++p) o[k++] = s->prev_action[static_cast<std::size_t>(p)];
  const float clip_o = static_cast<float>(spec.clip_observation);
  for (int i = 0; i < k; ++i) o[i] = std::clamp(o[i], -clip_o, clip_o);
  policy.Run(o, s->action.data(), &s->mlp_ws);
  const float clip_a = static_cast<float>(spec.clip_action);
  for (int p = 0; p < s->nj; ++p) {
    const std::size_t up = static_cast<std::size_t>(p);
    s->action[up] = std::clamp(s->action[up], -clip_a, clip_a);
    s->prev_action[up] = s->action[up];
    s->target[up] = spec.action_scale * s->action[up] + spec.default_angles[up];
  }
}

// Torques for the current targets into sm's ctrl.
void ActuatorStep(Impl* s, SceneModel* sm, const PolicySpec& spec, const LstmNet& net) {
  mjData* d = sm->d.get();
  for (int p = 0; p < s->nj; ++p) {
    const std::size_t up = static_cast<std::size_t>(p);
    const double q = d->qpos[sm->ix.qpos[up]];
    const double qd = d->qvel[sm->ix.dof[up]];
    double tau = 0.0;
    if (spec.actuator == PolicySpec::Actuator::kNetwork) {
      const float in[2] = {static_cast<float>(s->target[up] - q), static_cast<float>(qd)};
      float out = 0.0f;
      net.Step(in, &out, &s->lstm[up]);
      tau = out;
    } else {
      tau = spec.kp * (s->target[up] - q) - spec.kd * qd;
    }
    d->ctrl[sm->ix.actuator[up]] = tau;
  }
}

// After a physics step: true if every robot geom's bounding sphere, where the step's collision
// detection saw it (geom_xpos), lay inside sm's near square (always true for the full crop).
bool InsideNear(const SceneModel& sm) {
  if (!sm.guarded) return true;
  const mjModel* m = sm.m.get();
  const mjData* d = sm.d.get();
  for (int g : sm.robot_geoms) {
    const double x = d->geom_xpos[3 * g], y = d->geom_xpos[3 * g + 1], r = m->geom_rbound[g];
    if (x - r < sm.x_lo || x + r > sm.x_hi || y - r < sm.y_lo || y + r > sm.y_hi) return false;
  }
  return true;
}

// Failure criteria after a physics step; kSuccess when none fired. *body: the robot body of a
// terrain collision.
Outcome CheckFailure(const SceneModel& sm, const TrialConfig& cfg, int* body) {
  const mjData* d = sm.d.get();
  if (d->warning[mjWARN_BADQACC].number > 0) return Outcome::kUnstable;
  for (int i = 0; i < d->ncon; ++i) {
    const int g1 = d->contact[i].geom1, g2 = d->contact[i].geom2;
    if ((sm.terrain_geom[static_cast<std::size_t>(g1)] && sm.checked_geom[static_cast<std::size_t>(g2)]) ||
        (sm.terrain_geom[static_cast<std::size_t>(g2)] && sm.checked_geom[static_cast<std::size_t>(g1)])) {
      *body = sm.m->geom_bodyid[sm.terrain_geom[static_cast<std::size_t>(g1)] ? g2 : g1];
      return Outcome::kCollision;
    }
  }
  const Eigen::Matrix3d R = BaseRotation(d);
  if (R(2, 2) < std::cos(cfg.tilt_limit)) return Outcome::kTilt;
  double feet_z = 0.0;
  for (int g : sm.ix.foot_geoms) feet_z += d->geom_xpos[3 * g + 2];
  feet_z /= static_cast<double>(sm.ix.foot_geoms.size());
  if (d->qpos[2] - feet_z < cfg.min_base_height) return Outcome::kFall;
  return Outcome::kSuccess;
}

// Per-trial physical parameters of sm: base mass (kg) and sliding friction of feet and terrain.
void ApplyParams(SceneModel* sm, double mass, double friction) {
  sm->m->body_mass[sm->ix.base_body] = mass;
  for (int g : sm->friction_geoms) sm->m->geom_friction[3 * g] = friction;
}

// The standing check on sm (see MujocoWorker::Stand). Returns false, with *o unset, as soon as a
// robot geom leaves sm's near square; otherwise sets *o and, on success, the snapshot.
bool StandOn(Impl* s, SceneModel* sm, const MujocoEvaluator& ev, const StartPose& pose, std::uint64_t* steps,
             Outcome* o) {
  const PolicySpec& spec = ev.spec();
  const TrialConfig& cfg = ev.config();
  mjModel* m = sm->m.get();
  mjData* d = sm->d.get();
  ApplyParams(sm, sm->nominal_base_mass, spec.nominal_friction);
  mj_resetData(m, d);
  const Eigen::Quaterniond q = pose.Orientation();
  d->qpos[0] = pose.position.x();
  d->qpos[1] = pose.position.y();
  d->qpos[2] = pose.position.z();
  d->qpos[3] = q.w();
  d->qpos[4] = q.x();
  d->qpos[5] = q.y();
  d->qpos[6] = q.z();
  for (int p = 0; p < s->nj; ++p) {
    d->qpos[sm->ix.qpos[static_cast<std::size_t>(p)]] = spec.default_angles[static_cast<std::size_t>(p)];
  }
  for (auto& st : s->lstm) st.Reset();
  std::fill(s->prev_action.begin(), s->prev_action.end(), 0.0f);
  for (int p = 0; p < s->nj; ++p) s->target[static_cast<std::size_t>(p)] = spec.default_angles[static_cast<std::size_t>(p)];
  mj_forward(m, d);
  const double zero[3] = {0.0, 0.0, 0.0};
  const int policy_steps = static_cast<int>(std::lround(cfg.stand_time / spec.policy_dt));
  for (int k = 0; k < policy_steps; ++k) {
    PolicyStep(s, *sm, spec, ev.policy(), zero);
    for (int j = 0; j < s->substeps; ++j) {
      ActuatorStep(s, sm, spec, ev.actuator());
      mj_step(m, d);
      ++*steps;
      if (!InsideNear(*sm)) return false;
      int body = -1;
      *o = CheckFailure(*sm, cfg, &body);
      if (*o != Outcome::kSuccess) return true;
    }
  }
  std::copy(d->qpos, d->qpos + m->nq, s->qpos_snap.begin());
  std::copy(d->qvel, d->qvel + m->nv, s->qvel_snap.begin());
  std::copy(d->qacc_warmstart, d->qacc_warmstart + m->nv, s->warm_snap.begin());
  std::copy(d->act, d->act + m->na, s->act_snap.begin());
  for (std::size_t i = 0; i < s->lstm.size(); ++i) {
    s->lstm_snap[i].h = s->lstm[i].h;
    s->lstm_snap[i].c = s->lstm[i].c;
  }
  s->prev_action_snap = s->prev_action;
  s->time_snap = d->time;
  s->have_snapshot = true;
  *o = Outcome::kSuccess;
  return true;
}

// One trial from the snapshot on sm (see MujocoWorker::RunTrial). Returns false, with *r
// unspecified, as soon as a robot geom leaves sm's near square; otherwise fills *r.
bool TrialOn(Impl* s, SceneModel* sm, const MujocoEvaluator& ev, Command command, double mass, double friction,
             std::uint64_t* steps, TrialResult* r) {
  const PolicySpec& spec = ev.spec();
  const TrialConfig& cfg = ev.config();
  mjModel* m = sm->m.get();
  mjData* d = sm->d.get();
  *r = TrialResult();
  ApplyParams(sm, mass, friction);
  mj_resetData(m, d);
  std::copy(s->qpos_snap.begin(), s->qpos_snap.end(), d->qpos);
  std::copy(s->qvel_snap.begin(), s->qvel_snap.end(), d->qvel);
  std::copy(s->warm_snap.begin(), s->warm_snap.end(), d->qacc_warmstart);
  std::copy(s->act_snap.begin(), s->act_snap.end(), d->act);
  for (std::size_t i = 0; i < s->lstm.size(); ++i) {
    s->lstm[i].h = s->lstm_snap[i].h;
    s->lstm[i].c = s->lstm_snap[i].c;
  }
  s->prev_action = s->prev_action_snap;
  d->time = s->time_snap;
  mj_forward(m, d);

  const Eigen::Matrix3d R0 = BaseRotation(d);
  const Eigen::Vector3d start(d->qpos[0], d->qpos[1], std::atan2(R0(1, 0), R0(0, 0)));
  const Eigen::Vector3d goal = GoalFor(command, start, cfg);
  r->start_xy_yaw = start;
  const int policy_steps = static_cast<int>(std::lround(cfg.time_limit / spec.policy_dt));
  for (int k = 0; k <= policy_steps; ++k) {
    const Eigen::Matrix3d R = BaseRotation(d);
    const double yaw = std::atan2(R(1, 0), R(0, 0));
    const double ex = goal.x() - d->qpos[0], ey = goal.y() - d->qpos[1];
    const double dist = std::hypot(ex, ey);
    const double eyaw = WrapAngle(goal.z() - yaw);
    r->time = k * spec.policy_dt;
    r->position_error = dist;
    r->yaw_error = eyaw;
    r->final_xy_yaw = Eigen::Vector3d(d->qpos[0], d->qpos[1], yaw);
    if (dist < cfg.position_tolerance && std::fabs(eyaw) < cfg.yaw_tolerance) {
      r->outcome = Outcome::kSuccess;
      return true;
    }
    if (k == policy_steps) break;
    double cmd[3] = {0.0, 0.0, 0.0};
    if (dist > 0.5 * cfg.position_tolerance) {
      const double speed = std::clamp(cfg.speed_gain * dist, cfg.min_speed, cfg.max_speed);
      const double c = std::cos(yaw), sn = std::sin(yaw);
      cmd[0] = (c * ex + sn * ey) / dist * speed;
      cmd[1] = (-sn * ex + c * ey) / dist * speed;
    }
    if (std::fabs(eyaw) > 0.5 * cfg.yaw_tolerance) {
      cmd[2] = std::copysign(std::clamp(cfg.yaw_gain * std::fabs(eyaw), cfg.min_yaw_rate, cfg.max_yaw_rate), eyaw);
    }
    PolicyStep(s, *sm, spec, ev.policy(), cmd);
    for (int j = 0; j < s->substeps; ++j) {
      ActuatorStep(s, sm, spec, ev.actuator());
      mj_step(m, d);
      ++*steps;
      if (!InsideNear(*sm)) return false;
      const Outcome o = CheckFailure(*sm, cfg, &r->contact_body);
      if (o != Outcome::kSuccess) {
        r->outcome = o;
        r->time = k * spec.policy_dt + (j + 1) * spec.sim_dt;
        return true;
      }
    }
  }
  r->outcome = Outcome::kTimeout;
  return true;
}

}  // namespace detail_mj

const char* MujocoWorker::BodyName(int body) const noexcept {
  const mjModel* m = impl_->full.m.get();
  if (m == nullptr || body < 0 || body >= m->nbody) return "";
  const char* n = mj_id2name(m, mjOBJ_BODY, body);
  return n != nullptr ? n : "";
}

Outcome MujocoWorker::Stand(const StartPose& pose) noexcept {
  Impl& s = *impl_;
  s.have_snapshot = false;
  if (!s.compiled) return Outcome::kStandFailed;
  Outcome o = Outcome::kStandFailed;
  if (!detail_mj::StandOn(&s, &s.Near(), *ev_, pose, &steps_, &o)) {
    ++reruns_;
    detail_mj::StandOn(&s, &s.full, *ev_, pose, &steps_, &o);
  }
  return o;
}

TrialResult MujocoWorker::RunTrial(Command command, std::uint64_t seed) noexcept {
  Impl& s = *impl_;
  TrialResult r;
  if (!s.have_snapshot) {
    r.outcome = Outcome::kStandFailed;
    return r;
  }
  const TrialConfig& cfg = ev_->config_;
  std::uint64_t rng = seed;
  double mass = s.full.nominal_base_mass, friction = ev_->spec_.nominal_friction;
  if (cfg.randomize) {
    mass = s.full.nominal_base_mass + UniformRange(&rng, -cfg.mass_delta, cfg.mass_delta);
    friction = UniformRange(&rng, cfg.friction_min, cfg.friction_max);
  }
  if (!detail_mj::TrialOn(&s, &s.Near(), *ev_, command, mass, friction, &steps_, &r)) {
    ++reruns_;
    detail_mj::TrialOn(&s, &s.full, *ev_, command, mass, friction, &steps_, &r);
  }
  return r;
}

}  // namespace voxtrav::sim::labels

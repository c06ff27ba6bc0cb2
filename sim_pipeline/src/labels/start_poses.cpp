#include "voxtrav/sim/labels/start_poses.hpp"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>

#include "voxtrav/runtime/input/urdf_collision.hpp"

namespace voxtrav::sim::labels {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Points within `spacing` of the body's surface on a lattice of `spacing` over its local bounds,
// plus the centre: every point of the surface is within spacing * sqrt(3) / 2 of a sample.
std::vector<Eigen::Vector3d> SampleBody(const Primitive& body_base, double spacing) {
  Primitive local = body_base;
  local.T_world_prim = Eigen::Isometry3d::Identity();
  Eigen::Vector3d he = Eigen::Vector3d::Zero();  // half extents; every Shape sets it below
  switch (local.shape) {
    case Shape::kBox: he = 0.5 * local.size; break;
    case Shape::kCylinder: he = Eigen::Vector3d(local.size.x(), local.size.x(), 0.5 * local.size.y()); break;
    case Shape::kSphere: he = Eigen::Vector3d::Constant(local.size.x()); break;
    case Shape::kCapsule: he = Eigen::Vector3d(local.size.x(), local.size.x(), 0.5 * local.size.y() + local.size.x()); break;
  }
  std::vector<Eigen::Vector3d> pts{body_base.T_world_prim.translation()};
  const Eigen::Vector3i n = (2.0 * he / spacing).array().ceil().cast<int>().max(1);
  for (int i = 0; i <= n.x(); ++i) {
    for (int j = 0; j <= n.y(); ++j) {
      for (int k = 0; k <= n.z(); ++k) {
        const Eigen::Vector3d q = -he + Eigen::Vector3d(2.0 * he.x() * i / n.x(), 2.0 * he.y() * j / n.y(), 2.0 * he.z() * k / n.z());
        const double sd = local.SignedDistance(q);
        if (sd <= 0.0 && sd > -spacing) pts.push_back(body_base.T_world_prim * q);
      }
    }
  }
  return pts;
}

}  // namespace

const char* PoseRejectName(PoseReject r) noexcept {
  switch (r) {
    case PoseReject::kNone: return "none";
    case PoseReject::kNoGround: return "no_ground";
    case PoseReject::kTilt: return "tilt";
    case PoseReject::kUneven: return "uneven";
    case PoseReject::kSpawnCollision: return "spawn_collision";
  }
  return "?";
}

Status LoadRobotBodies(const std::string& urdf_path, const std::vector<std::string>& joints,
                       const std::vector<double>& angles, RobotBodies* out, const std::string& base_link,
                       const std::string& foot_suffix) {
  if (joints.size() != angles.size()) return Status::Error(StatusCode::kInvalidArgument, "joints / angles size mismatch");
  if (!std::ifstream(urdf_path)) return Status::Error(StatusCode::kNotFound, "cannot open URDF {}", urdf_path);
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDFFile(urdf_path);
  if (!model) return Status::Error(StatusCode::kCorrupt, "{}: urdfdom cannot parse it", urdf_path);
  const urdf::LinkConstSharedPtr base = model->getLink(base_link);
  if (!base) return Status::Error(StatusCode::kNotFound, "{}: no link '{}'", urdf_path, base_link);
  for (const std::string& j : joints) {
    if (!model->getJoint(j)) return Status::Error(StatusCode::kNotFound, "{}: no joint '{}'", urdf_path, j);
  }
  RobotBodies r;
  Status err;
  std::vector<input::UrdfCollision> collisions;
  std::function<void(const urdf::LinkConstSharedPtr&, const Eigen::Isometry3d&)> visit =
      [&](const urdf::LinkConstSharedPtr& link, const Eigen::Isometry3d& T_base_link) {
        if (!err.ok()) return;
        collisions.clear();
        err = input::ReadUrdfCollisions(*link, urdf_path, &collisions);
        for (const input::UrdfCollision& c : collisions) {
          Primitive p;  // sizes in the URDF convention, as Primitive takes them
          p.T_world_prim = T_base_link * c.T_link_collision;
          switch (c.kind) {
            case input::UrdfCollision::Kind::kBox: p.shape = Shape::kBox; break;
            case input::UrdfCollision::Kind::kCylinder: p.shape = Shape::kCylinder; break;
            case input::UrdfCollision::Kind::kSphere: p.shape = Shape::kSphere; break;
            case input::UrdfCollision::Kind::kMesh:
              err = Status::Error(StatusCode::kUnsupported, "{}: link {} has a mesh collision body", urdf_path, link->name);
              continue;
          }
          p.size = c.size;
          r.bodies.push_back(p);
          r.links.push_back(link->name);
          r.is_foot.push_back(EndsWith(link->name, foot_suffix) ? 1 : 0);
        }
        for (const urdf::JointSharedPtr& j : link->child_joints) {
          Eigen::Isometry3d T_parent_joint;
          if (!input::UrdfPoseToIsometry(j->parent_to_joint_origin_transform, &T_parent_joint)) {
            err = Status::Error(StatusCode::kInvalidArgument, "{}: joint '{}': non-finite origin", urdf_path, j->name);
            return;
          }
          Eigen::Isometry3d T = T_base_link * T_parent_joint;
          const auto it = std::find(joints.begin(), joints.end(), j->name);
          const double q = it == joints.end() ? 0.0 : angles[static_cast<std::size_t>(it - joints.begin())];
          const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
          if ((j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS) && axis.norm() > 0) {
            T = T * Eigen::AngleAxisd(q, axis.normalized());
          } else if (j->type == urdf::Joint::PRISMATIC) {
            T = T * Eigen::Translation3d(q * axis);
          }
          const urdf::LinkConstSharedPtr child = model->getLink(j->child_link_name);
          if (child) visit(child, T);
        }
      };
  visit(base, Eigen::Isometry3d::Identity());
  VOXTRAV_RETURN_IF_ERROR(err);
  double lowest = 1e300;
  for (std::size_t i = 0; i < r.bodies.size(); ++i) {
    if (!r.is_foot[i]) continue;
    const Primitive& f = r.bodies[i];
    const Eigen::Vector3d c = f.T_world_prim.translation();
    const double rad = f.shape == Shape::kSphere ? f.size.x() : 0.0;
    r.feet.push_back(c - Eigen::Vector3d(0, 0, rad));
    lowest = std::min(lowest, c.z() - rad);
  }
  if (r.feet.size() < 3) {
    return Status::Error(StatusCode::kInvalidArgument, "{}: {} foot bodies (links *{}), need >= 3", urdf_path,
                         r.feet.size(), foot_suffix);
  }
  r.base_height = -lowest;
  for (const Primitive& b : r.bodies) {
    r.samples.push_back(SampleBody(b, 0.03));
    const Eigen::Vector3d c = b.T_world_prim.translation();
    double rad = 0.0;
    for (const Eigen::Vector3d& q : r.samples.back()) rad = std::max(rad, (q - c).norm());
    r.centres.push_back(c);
    r.radii.push_back(rad);
  }
  *out = std::move(r);
  return Status::Ok();
}

std::vector<SupportVoxel> FindSupportVoxels(const VoxelGrid& g, const StartPoseOptions& o) {
  std::vector<SupportVoxel> out;
  std::uint64_t rng = MixSeed(o.seed, 0x5u);
  const int stride = std::max(1, o.stride);
  for (int iy = 0; iy < g.ny; iy += stride) {
    for (int ix = 0; ix < g.nx; ix += stride) {
      for (int iz = 0; iz < g.nz; ++iz) {
        if (!g.Occupied(ix, iy, iz)) continue;
        bool free = true;
        for (int k = 1; k <= o.free_above && free; ++k) free = iz + k < g.nz && !g.Occupied(ix, iy, iz + k);
        if (!free) continue;
        const double zc = g.Center(ix, iy, iz).z();
        if (zc < o.z_min || zc > o.z_max) continue;
        if (o.fraction < 1.0 && Uniform01(&rng) >= o.fraction) continue;
        out.push_back({ix, iy, iz});
      }
    }
  }
  return out;
}

double GroundMaxGradient(const Heightfield& g) noexcept {
  double m = 0.0;
  for (int iy = 0; iy < g.ny(); ++iy) {
    for (int ix = 0; ix < g.nx(); ++ix) {
      if (ix + 1 < g.nx()) m = std::max(m, std::fabs(g.vertex(ix + 1, iy) - g.vertex(ix, iy)) / g.spacing());
      if (iy + 1 < g.ny()) m = std::max(m, std::fabs(g.vertex(ix, iy + 1) - g.vertex(ix, iy)) / g.spacing());
    }
  }
  // The bilinear surface's gradient inside a cell is bounded by its edge slopes (per axis).
  return std::sqrt(2.0) * m;
}

bool SpawnCollides(const TerrainScene& t, const RobotBodies& robot, const Eigen::Isometry3d& T_world_base,
                   double margin, double ground_gradient) noexcept {
  const Eigen::Vector3d c = T_world_base.translation();
  const double reach = 1.0;
  for (std::size_t b = 0; b < robot.bodies.size(); ++b) {
    if (robot.is_foot[b]) continue;
    if (ground_gradient >= 0.0) {
      // Every point p within r of the centre q satisfies p.z - h(p) >= q.z - r - h(q) - G r.
      const Eigen::Vector3d q = T_world_base * robot.centres[b];
      const double r = robot.radii[b];
      if (q.z() - r - t.GroundHeight(q.x(), q.y()) - ground_gradient * r > margin) continue;
    }
    for (const Eigen::Vector3d& p_base : robot.samples[b]) {
      const Eigen::Vector3d p = T_world_base * p_base;
      if (p.z() < t.GroundHeight(p.x(), p.y()) + margin) return true;
    }
  }
  for (const Primitive& prim : t.primitives) {
    const Eigen::AlignedBox3d bb = prim.WorldBounds();
    if (bb.min().x() > c.x() + reach || bb.max().x() < c.x() - reach || bb.min().y() > c.y() + reach ||
        bb.max().y() < c.y() - reach || bb.min().z() > c.z() + reach || bb.max().z() < c.z() - reach) {
      continue;
    }
    for (std::size_t b = 0; b < robot.bodies.size(); ++b) {
      if (robot.is_foot[b]) continue;
      // The signed distance is 1-Lipschitz: a body whose bounding sphere is farther than margin
      // from the primitive has no sample within margin.
      if (prim.SignedDistance(T_world_base * robot.centres[b]) > robot.radii[b] + margin) continue;
      for (const Eigen::Vector3d& p_base : robot.samples[b]) {
        if (prim.SignedDistance(T_world_base * p_base) < margin) return true;
      }
    }
  }
  return false;
}

namespace {

// The terrain-aligned nominal stance shared by PlacePose and GridPlacer::Place: the feet's (x, y)
// around `top` rotated by yaw, their heights from `height(x, y, &z)` (false: no ground), the
// least-squares plane through them, the tilt / uneven checks and the base pose above the plane.
// The spawn check is left to the caller.
template <typename HeightFn>
PoseReject AlignToFeet(const RobotBodies& robot, const Eigen::Vector3d& top, double yaw, const StartPoseOptions& o,
                       const HeightFn& height, StartPose* out) noexcept {
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const std::size_t nf = robot.feet.size();
  if (nf > 8) return PoseReject::kNoGround;
  Eigen::Matrix<double, Eigen::Dynamic, 3, 0, 8, 3> A(static_cast<Eigen::Index>(nf), 3);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1> z(static_cast<Eigen::Index>(nf));
  for (std::size_t i = 0; i < nf; ++i) {
    const Eigen::Vector3d& f = robot.feet[i];
    const double x = top.x() + cy * f.x() - sy * f.y();
    const double y = top.y() + sy * f.x() + cy * f.y();
    double h = 0.0;
    if (!height(x, y, &h)) return PoseReject::kNoGround;
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    A(r, 0) = 1.0;
    A(r, 1) = x - top.x();
    A(r, 2) = y - top.y();
    z(r) = h;
  }
  const Eigen::Vector3d plane = (A.transpose() * A).ldlt().solve(A.transpose() * z);
  const double dev = (A * plane - z).cwiseAbs().maxCoeff();
  const double s_fwd = plane[1] * cy + plane[2] * sy;   // slope along the heading
  const double s_left = -plane[1] * sy + plane[2] * cy;  // slope to the left
  const double tilt = std::atan(std::hypot(plane[1], plane[2]));
  if (tilt > o.max_tilt) return PoseReject::kTilt;
  if (dev > o.max_foot_dev) return PoseReject::kUneven;
  out->yaw = yaw;
  out->pitch = -std::atan(s_fwd);
  out->roll = std::atan(s_left);
  out->position = Eigen::Vector3d(top.x(), top.y(), plane[0] + robot.base_height / std::cos(tilt));
  return PoseReject::kNone;
}

Eigen::Isometry3d BaseTransform(const StartPose& p) noexcept {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.Orientation().toRotationMatrix();
  T.translation() = p.position;
  return T;
}

}  // namespace

PoseReject PlacePose(const TerrainScene& terrain, const Scene& scene, const RobotBodies& robot,
                     const Eigen::Vector3d& top, double yaw, const StartPoseOptions& o, StartPose* out) noexcept {
  // The foot rays start below the lowest surface over the support top (in its own column), never
  // above it: under a slab lower than step_search the feet would otherwise land on the slab's top
  // and the pose be placed on the slab, instead of standing on the floor and colliding with it.
  constexpr double kAbove = 1e-3;  // m: the upward ray starts clear of the support surface
  double search = o.step_search;
  Hit up;
  if (scene.Raycast(top + Eigen::Vector3d(0, 0, kAbove), Eigen::Vector3d(0, 0, 1), 0.0, o.step_search, &up)) {
    search = std::min(search, up.point.z() - top.z() - kAbove);
  }
  auto ray = [&](double x, double y, double* h) {
    Hit hit;
    const Eigen::Vector3d origin(x, y, top.z() + search);
    if (!scene.Raycast(origin, Eigen::Vector3d(0, 0, -1), 0.0, search + o.max_drop, &hit)) return false;
    *h = hit.point.z();
    return true;
  };
  StartPose p;
  const PoseReject r = AlignToFeet(robot, top, yaw, o, ray, &p);
  if (r != PoseReject::kNone) return r;
  if (SpawnCollides(terrain, robot, BaseTransform(p), o.margin, o.ground_gradient)) return PoseReject::kSpawnCollision;
  *out = p;
  return PoseReject::kNone;
}

GridPlacer::GridPlacer(const VoxelGrid& grid) : grid_(grid) {
  const std::size_t nz1 = static_cast<std::size_t>(grid.nz) + 1;
  below_.assign(static_cast<std::size_t>(grid.nx) * static_cast<std::size_t>(grid.ny) * nz1, 0);
  for (int iy = 0; iy < grid.ny; ++iy) {
    for (int ix = 0; ix < grid.nx; ++ix) {
      std::uint32_t* col = &below_[(static_cast<std::size_t>(iy) * static_cast<std::size_t>(grid.nx) +
                                    static_cast<std::size_t>(ix)) * nz1];
      for (int iz = 0; iz < grid.nz; ++iz) col[iz + 1] = col[iz] + (grid.occupancy[grid.Index(ix, iy, iz)] != 0);
    }
  }
}

bool GridPlacer::FootHeight(double x, double y, double z_lo, double z_hi, double* z) const noexcept {
  const VoxelGrid& g = grid_;
  const double res = g.resolution;
  const double fx = std::floor((x - g.origin.x()) / res), fy = std::floor((y - g.origin.y()) / res);
  if (!(fx >= 0.0 && fy >= 0.0 && fx < g.nx && fy < g.ny)) return false;
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  // Voxel iz's top is origin.z + (iz + 1) * res; the window asks z_lo <= top <= z_hi (1e-9 voxel
  // of slack so tops exactly on a window bound count).
  const double hi = std::floor((z_hi - g.origin.z()) / res + 1e-9) - 1.0;
  const double lo = std::ceil((z_lo - g.origin.z()) / res - 1e-9) - 1.0;
  if (!(hi >= 0.0 && lo <= hi)) return false;  // the window misses the grid (or is NaN)
  const int iz_hi = static_cast<int>(std::min(hi, static_cast<double>(g.nz - 1)));
  const int iz_lo = static_cast<int>(std::clamp(lo, 0.0, static_cast<double>(g.nz)));
  for (int iz = iz_hi; iz >= iz_lo; --iz) {
    if (g.occupancy[g.Index(ix, iy, iz)]) {
      *z = g.origin.z() + (iz + 1) * res;
      return true;
    }
  }
  return false;
}

bool GridPlacer::AnyOccupied(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const noexcept {
  if (!lo.allFinite() || !hi.allFinite()) return true;  // no skip: the samples decide
  const VoxelGrid& g = grid_;
  const double res = g.resolution;
  auto index = [&](double v, double o, int n) {
    return static_cast<int>(std::clamp(std::floor((v - o) / res), -1.0, static_cast<double>(n)));
  };
  const int x0 = std::max(0, index(lo.x(), g.origin.x(), g.nx)), x1 = std::min(g.nx - 1, index(hi.x(), g.origin.x(), g.nx));
  const int y0 = std::max(0, index(lo.y(), g.origin.y(), g.ny)), y1 = std::min(g.ny - 1, index(hi.y(), g.origin.y(), g.ny));
  const int z0 = std::max(0, index(lo.z(), g.origin.z(), g.nz)), z1 = std::min(g.nz - 1, index(hi.z(), g.origin.z(), g.nz));
  if (x0 > x1 || y0 > y1 || z0 > z1) return false;
  const std::size_t nz1 = static_cast<std::size_t>(g.nz) + 1;
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const std::uint32_t* col = &below_[(static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.nx) +
                                          static_cast<std::size_t>(ix)) * nz1];
      if (col[z1 + 1] != col[z0]) return true;
    }
  }
  return false;
}

bool GridPlacer::NearOccupied(const Eigen::Vector3d& p, double margin, const Eigen::Isometry3d& T_base_world,
                              double sole_z) const noexcept {
  const VoxelGrid& g = grid_;
  const double res = g.resolution;
  // Voxels whose closed cube meets the box p +- margin (clamped before the integer conversion).
  auto range = [&](double v, double o, int n, int* i0, int* i1) {
    const double lo = std::floor((v - margin - o) / res), hi = std::floor((v + margin - o) / res);
    if (!(hi >= 0.0 && lo < n)) return false;
    *i0 = static_cast<int>(std::max(lo, 0.0));
    *i1 = static_cast<int>(std::min(hi, n - 1.0));
    return true;
  };
  int x0, x1, y0, y1, z0, z1;
  if (!range(p.x(), g.origin.x(), g.nx, &x0, &x1) || !range(p.y(), g.origin.y(), g.ny, &y0, &y1) ||
      !range(p.z(), g.origin.z(), g.nz, &z0, &z1)) {
    return false;
  }
  const double h = 0.5 * res;
  for (int iz = z0; iz <= z1; ++iz) {
    for (int iy = y0; iy <= y1; ++iy) {
      for (int ix = x0; ix <= x1; ++ix) {
        if (!g.occupancy[g.Index(ix, iy, iz)]) continue;
        const Eigen::Vector3d c = g.Center(ix, iy, iz);
        // Ground the feet stand on: the voxel's top within one voxel of the sole plane.
        if ((T_base_world * Eigen::Vector3d(c.x(), c.y(), c.z() + h)).z() - sole_z <= res * (1.0 + 1e-6)) continue;
        const Eigen::Vector3d d = ((p - c).cwiseAbs().array() - h).max(0.0);
        if (d.squaredNorm() < margin * margin) return true;
      }
    }
  }
  return false;
}

bool GridPlacer::SpawnCollides(const RobotBodies& robot, const Eigen::Isometry3d& T_world_base,
                               double margin) const noexcept {
  const Eigen::Isometry3d T_base_world = T_world_base.inverse();
  const double sole_z = -robot.base_height;  // the sole plane in the base frame
  for (std::size_t b = 0; b < robot.bodies.size(); ++b) {
    if (robot.is_foot[b]) continue;
    const Eigen::Vector3d q = T_world_base * robot.centres[b];
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(robot.radii[b] + std::max(margin, 0.0));
    if (!AnyOccupied(q - r, q + r)) continue;
    for (const Eigen::Vector3d& p_base : robot.samples[b]) {
      if (NearOccupied(T_world_base * p_base, margin, T_base_world, sole_z)) return true;
    }
  }
  return false;
}

PoseReject GridPlacer::Place(const RobotBodies& robot, const Eigen::Vector3d& top, double yaw,
                             const StartPoseOptions& o, StartPose* out) const noexcept {
  // The foot window ends at the bottom of the first occupied voxel over the support voxel (as
  // PlacePose's rays): under a low slab the feet stay on the floor and the spawn check decides.
  double z_hi = top.z() + o.step_search;
  const VoxelGrid& g = grid_;
  const double fx = std::floor((top.x() - g.origin.x()) / g.resolution);
  const double fy = std::floor((top.y() - g.origin.y()) / g.resolution);
  const double fz = std::round((top.z() - g.origin.z()) / g.resolution);  // support voxel + 1
  if (fx >= 0.0 && fy >= 0.0 && fx < g.nx && fy < g.ny && fz >= 0.0) {
    const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
    for (int iz = static_cast<int>(fz); iz < g.nz && g.origin.z() + iz * g.resolution < z_hi; ++iz) {
      if (g.occupancy[g.Index(ix, iy, iz)]) {
        z_hi = g.origin.z() + iz * g.resolution;
        break;
      }
    }
  }
  auto column = [&](double x, double y, double* h) {
    return FootHeight(x, y, top.z() - o.max_drop, z_hi, h);
  };
  StartPose p;
  const PoseReject r = AlignToFeet(robot, top, yaw, o, column, &p);
  if (r != PoseReject::kNone) return r;
  if (SpawnCollides(robot, BaseTransform(p), o.margin)) return PoseReject::kSpawnCollision;
  *out = p;
  return PoseReject::kNone;
}

}  // namespace voxtrav::sim::labels

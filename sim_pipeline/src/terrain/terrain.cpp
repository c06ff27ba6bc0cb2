#include "voxtrav/sim/terrain/terrain.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#ifndef VOXTRAV_SIM_ASSET_DIR
#define VOXTRAV_SIM_ASSET_DIR "sim_pipeline/assets"
#endif

namespace voxtrav::sim::labels {

std::string DefaultAssetDir() {
  const char* env = std::getenv("VOXTRAV_SIM_ASSETS");
  if (env != nullptr && env[0] != '\0') return env;
  return VOXTRAV_SIM_ASSET_DIR;
}

const char* ShapeName(Shape s) noexcept {
  switch (s) {
    case Shape::kBox: return "box";
    case Shape::kCylinder: return "cylinder";
    case Shape::kSphere: return "sphere";
    case Shape::kCapsule: return "capsule";
  }
  return "?";
}

const char* ObjectTypeName(ObjectType t) noexcept {
  switch (t) {
    case ObjectType::kBox: return "box";
    case ObjectType::kCylinder: return "cylinder";
    case ObjectType::kSphere: return "sphere";
    case ObjectType::kCapsule: return "capsule";
    case ObjectType::kRock: return "rock";
    case ObjectType::kTable: return "table";
    case ObjectType::kArch: return "arch";
    case ObjectType::kRamp: return "ramp";
    case ObjectType::kStairs: return "stairs";
    case ObjectType::kWallWithDoor: return "wall_with_door";
    case ObjectType::kPipe: return "pipe";
    case ObjectType::kBar: return "bar";
    case ObjectType::kLowCeiling: return "low_ceiling";
    case ObjectType::kTunnel: return "tunnel";
    case ObjectType::kCount: break;
  }
  return "?";
}

namespace {
// Half extents in the primitive frame of a box containing the primitive.
Eigen::Vector3d LocalHalfExtents(const Primitive& p) {
  switch (p.shape) {
    case Shape::kBox: return 0.5 * p.size;
    case Shape::kCylinder: return {p.size.x(), p.size.x(), 0.5 * p.size.y()};
    case Shape::kSphere: return Eigen::Vector3d::Constant(p.size.x());
    case Shape::kCapsule: return {p.size.x(), p.size.x(), 0.5 * p.size.y() + p.size.x()};
  }
  return Eigen::Vector3d::Zero();
}
}  // namespace

double Primitive::BoundingRadius() const noexcept {
  switch (shape) {
    case Shape::kBox: return 0.5 * size.norm();
    case Shape::kCylinder: return std::hypot(size.x(), 0.5 * size.y());
    case Shape::kSphere: return size.x();
    case Shape::kCapsule: return 0.5 * size.y() + size.x();
  }
  return 0.0;
}

Eigen::AlignedBox3d Primitive::WorldBounds() const noexcept {
  const Eigen::Vector3d he = LocalHalfExtents(*this);
  Eigen::Vector3d e = T_world_prim.rotation().cwiseAbs() * he;
  if (shape == Shape::kSphere) e = he;
  const Eigen::Vector3d c = T_world_prim.translation();
  return Eigen::AlignedBox3d(c - e, c + e);
}

double Primitive::SignedDistance(const Eigen::Vector3d& p_world) const noexcept {
  const Eigen::Vector3d p = T_world_prim.inverse(Eigen::Isometry) * p_world;
  switch (shape) {
    case Shape::kBox: {
      const Eigen::Vector3d q = p.cwiseAbs() - 0.5 * size;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case Shape::kSphere: return p.norm() - size.x();
    case Shape::kCapsule: {
      const double z = std::clamp(p.z(), -0.5 * size.y(), 0.5 * size.y());
      return (p - Eigen::Vector3d(0.0, 0.0, z)).norm() - size.x();
    }
    case Shape::kCylinder: {
      const double dr = std::hypot(p.x(), p.y()) - size.x();
      const double dz = std::fabs(p.z()) - 0.5 * size.y();
      return std::min(std::max(dr, dz), 0.0) + std::hypot(std::max(dr, 0.0), std::max(dz, 0.0));
    }
  }
  return 1e300;
}

Status TerrainScene::BuildRaycastScene(Scene* out) const {
  Scene s;
  if (!ground.empty()) {
    Heightfield copy = ground;
    VOXTRAV_RETURN_IF_ERROR(s.SetGround(std::move(copy)));
  }
  for (const Primitive& p : primitives) {
    switch (p.shape) {
      case Shape::kBox: VOXTRAV_RETURN_IF_ERROR(s.AddBox(p.T_world_prim, p.size)); break;
      case Shape::kCylinder: VOXTRAV_RETURN_IF_ERROR(s.AddCylinder(p.T_world_prim, p.size.x(), p.size.y())); break;
      case Shape::kSphere: VOXTRAV_RETURN_IF_ERROR(s.AddSphere(p.T_world_prim, p.size.x())); break;
      case Shape::kCapsule: VOXTRAV_RETURN_IF_ERROR(s.AddCapsule(p.T_world_prim, p.size.x(), p.size.y())); break;
    }
  }
  VOXTRAV_RETURN_IF_ERROR(s.Build());
  *out = std::move(s);
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Perlin ground.

namespace {

// Classic 2D gradient noise on the integer lattice; gradients from a hash of (ix, iy, seed).
double Gradient(long long ix, long long iy, std::uint64_t seed, double dx, double dy) {
  std::uint64_t h = MixSeed(MixSeed(seed, static_cast<std::uint64_t>(ix)), static_cast<std::uint64_t>(iy));
  const double a = static_cast<double>(h >> 11) * (2.0 * M_PI / 9007199254740992.0);
  return std::cos(a) * dx + std::sin(a) * dy;
}

double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

double Perlin2(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const long long ix = static_cast<long long>(fx), iy = static_cast<long long>(fy);
  const double dx = x - fx, dy = y - fy;
  const double n00 = Gradient(ix, iy, seed, dx, dy);
  const double n10 = Gradient(ix + 1, iy, seed, dx - 1.0, dy);
  const double n01 = Gradient(ix, iy + 1, seed, dx, dy - 1.0);
  const double n11 = Gradient(ix + 1, iy + 1, seed, dx - 1.0, dy - 1.0);
  const double u = Fade(dx), v = Fade(dy);
  const double a = n00 + u * (n10 - n00);
  const double b = n01 + u * (n11 - n01);
  return a + v * (b - a);  // about [-0.7, 0.7]
}

Eigen::Isometry3d Pose(const Eigen::Vector3d& t, double yaw, double pitch = 0.0, double roll = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

// Builds objects in a local frame (origin at the ground contact point, x along the object's
// yaw), then maps them to the world.
struct Builder {
  Eigen::Isometry3d T_world_obj;
  std::vector<Primitive>* out;
  void Add(Shape s, const Eigen::Isometry3d& T_obj_prim, const Eigen::Vector3d& size) {
    Primitive p;
    p.shape = s;
    p.T_world_prim = T_world_obj * T_obj_prim;
    p.size = size;
    out->push_back(p);
  }
  void Box(const Eigen::Vector3d& centre, const Eigen::Vector3d& size, double yaw = 0.0, double pitch = 0.0) {
    Add(Shape::kBox, Pose(centre, yaw, pitch), size);
  }
  // A cylinder / capsule whose axis is rotated from z by (pitch about y) then yaw.
  void Cyl(Shape s, const Eigen::Vector3d& centre, double r, double len, double yaw = 0.0, double pitch = 0.0) {
    Add(s, Pose(centre, yaw, pitch), {r, len, 0.0});
  }
};

}  // namespace

const char* ObjectLibraryName(ObjectLibrary l) noexcept {
  switch (l) {
    case ObjectLibrary::kAll: return "all";
    case ObjectLibrary::kTrain: return "train";
    case ObjectLibrary::kHeldOut: return "heldout";
  }
  return "?";
}

bool LibraryHas(ObjectLibrary library, ObjectType type) noexcept {
  if (library != ObjectLibrary::kTrain) return type != ObjectType::kCount;
  return type != ObjectType::kCapsule && type != ObjectType::kArch && type != ObjectType::kTunnel &&
         type != ObjectType::kCount;
}

double AppendObject(ObjectType type, double diameter, double scale, double yaw,
                    const Eigen::Vector3d& position, std::uint64_t* rng, std::vector<Primitive>* out,
                    ObjectLibrary library) {
  const std::size_t first = out->size();
  Builder b{Pose(position, yaw), out};
  const double d = std::max(0.05, diameter * scale);
  // A shape parameter in [lo, hi). kTrain / kHeldOut map the uniform draw u onto the even / odd
  // eighths of the range: quarter q = floor(4u) goes to eighth 2q (+1 held out), keeping its
  // position inside the quarter, so each library covers half of every range, spread over it.
  auto U = [rng, library](double lo, double hi) {
    double u = Uniform01(rng);
    if (library != ObjectLibrary::kAll) {
      const double q = std::floor(4.0 * u);
      u = (2.0 * q + (library == ObjectLibrary::kHeldOut ? 1.0 : 0.0) + (4.0 * u - q)) / 8.0;
    }
    return lo + (hi - lo) * u;
  };
  switch (type) {
    case ObjectType::kBox: {
      Eigen::Vector3d s(U(0.3, 1.0), U(0.3, 1.0), U(0.2, 1.0));
      s *= d / s.norm();
      b.Box({0, 0, 0.5 * s.z()}, s, U(-0.3, 0.3));
      break;
    }
    case ObjectType::kCylinder:
    case ObjectType::kCapsule: {
      const Shape sh = type == ObjectType::kCylinder ? Shape::kCylinder : Shape::kCapsule;
      const double r = d * U(0.1, 0.35);
      const double len = std::max(0.01, std::sqrt(std::max(0.0, d * d - 4.0 * r * r)) - (sh == Shape::kCapsule ? 2.0 * r : 0.0));
      if (U(0, 1) < 0.5) {
        const double half = 0.5 * len + (sh == Shape::kCapsule ? r : 0.0);
        b.Cyl(sh, {0, 0, half}, r, len);
      } else {
        b.Cyl(sh, {0, 0, r}, r, len, 0.0, M_PI / 2);
      }
      break;
    }
    case ObjectType::kSphere: {
      const double r = 0.5 * d;
      b.Add(Shape::kSphere, Pose({0, 0, r * U(0.3, 1.0)}, 0.0), {r, 0, 0});
      break;
    }
    case ObjectType::kRock: {
      const int n = 3 + static_cast<int>(U(0, 4));
      for (int i = 0; i < n; ++i) {
        const double r = d * U(0.12, 0.3);
        const Eigen::Vector3d c(U(-0.3, 0.3) * d, U(-0.3, 0.3) * d, r * U(0.0, 0.8));
        if (U(0, 1) < 0.5) {
          b.Add(Shape::kSphere, Pose(c, 0.0), {r, 0, 0});
        } else {
          b.Add(Shape::kBox, Pose(c, U(-M_PI, M_PI), U(-0.6, 0.6), U(-0.6, 0.6)), Eigen::Vector3d::Constant(1.4 * r));
        }
      }
      break;
    }
    case ObjectType::kTable: {
      const double h = U(0.45, 1.2) * std::max(1.0, scale);
      const double lx = std::max(0.4, d * 0.75), ly = std::max(0.4, d * U(0.35, 0.65));
      const double t = U(0.03, 0.08);
      b.Box({0, 0, h - 0.5 * t}, {lx, ly, t});
      const double r = U(0.02, 0.05);
      for (int sx = -1; sx <= 1; sx += 2) {
        for (int sy = -1; sy <= 1; sy += 2) {
          b.Cyl(Shape::kCylinder, {sx * (0.5 * lx - r), sy * (0.5 * ly - r), 0.5 * (h - t)}, r, h - t);
        }
      }
      break;
    }
    case ObjectType::kArch: {
      const double w = std::max(0.8, d * 0.7), h = U(0.6, 2.5), pw = U(0.1, 0.4), depth = U(0.1, 0.6);
      b.Box({0, -0.5 * w - 0.5 * pw, 0.5 * h}, {depth, pw, h});
      b.Box({0, 0.5 * w + 0.5 * pw, 0.5 * h}, {depth, pw, h});
      const double bt = U(0.1, 0.4);
      b.Box({0, 0, h + 0.5 * bt}, {depth, w + 2 * pw, bt});
      break;
    }
    case ObjectType::kRamp: {
      const double len = std::max(0.5, d * 0.8), w = std::max(0.5, d * U(0.3, 0.6));
      const double ang = U(5.0, 30.0) * M_PI / 180.0;
      const double t = 0.2;
      // A slab tilted about y, its lower edge at the origin.
      const double cx = 0.5 * len * std::cos(ang) + 0.5 * t * std::sin(ang);
      const double cz = 0.5 * len * std::sin(ang) - 0.5 * t * std::cos(ang);
      b.Box({cx, 0, cz}, {len, w, t}, 0.0, -ang);
      break;
    }
    case ObjectType::kStairs: {
      const double rise = U(0.08, 0.25), tread = U(0.25, 0.4), w = std::max(0.6, d * U(0.3, 0.5));
      const int n = std::max(1, std::min(12, static_cast<int>(d * 0.7 / tread)));
      for (int i = 0; i < n; ++i) {
        const double h = rise * (i + 1);
        b.Box({tread * (i + 0.5), 0, 0.5 * h}, {tread, w, h});
      }
      break;
    }
    case ObjectType::kWallWithDoor: {
      const double w = std::max(1.6, d * 0.9), h = U(1.2, 3.0), t = U(0.1, 0.3);
      const double door = U(0.7, 1.3), lintel = U(0.8, 2.2);
      const double side = 0.5 * (w - door);
      b.Box({0, -0.5 * door - 0.5 * side, 0.5 * h}, {t, side, h});
      b.Box({0, 0.5 * door + 0.5 * side, 0.5 * h}, {t, side, h});
      if (lintel < h) b.Box({0, 0, 0.5 * (lintel + h)}, {t, door, h - lintel});
      break;
    }
    case ObjectType::kPipe: {
      const double r = U(0.03, 0.3), len = std::max(0.3, d * 0.95);
      const double z = U(0, 1) < 0.5 ? r : r + U(0.0, 0.8);
      b.Cyl(Shape::kCylinder, {0, 0, z}, r, len, 0.0, M_PI / 2);
      break;
    }
    case ObjectType::kBar: {
      const double r = U(0.015, 0.05), len = std::max(0.5, d * 0.9), z = U(0.15, 1.2);
      b.Cyl(Shape::kCylinder, {0, 0, z}, r, len, M_PI / 2, M_PI / 2);
      b.Cyl(Shape::kCylinder, {0, -0.5 * len, 0.5 * z}, r, z);
      b.Cyl(Shape::kCylinder, {0, 0.5 * len, 0.5 * z}, r, z);
      break;
    }
    case ObjectType::kLowCeiling: {
      const double lx = std::max(0.8, d * 0.7), ly = std::max(0.8, d * 0.6), h = U(0.4, 1.1), t = U(0.05, 0.2);
      b.Box({0, 0, h + 0.5 * t}, {lx, ly, t});
      const double pr = 0.05;
      for (int sx = -1; sx <= 1; sx += 2) {
        for (int sy = -1; sy <= 1; sy += 2) b.Cyl(Shape::kCylinder, {sx * 0.5 * lx, sy * 0.5 * ly, 0.5 * h}, pr, h);
      }
      break;
    }
    case ObjectType::kTunnel: {
      const double len = std::max(1.0, d * 0.8), w = U(0.6, 1.4), h = U(0.5, 1.4), t = U(0.1, 0.25);
      b.Box({0, -0.5 * (w + t), 0.5 * h}, {len, t, h});
      b.Box({0, 0.5 * (w + t), 0.5 * h}, {len, t, h});
      b.Box({0, 0, h + 0.5 * t}, {len, w + 2 * t, t});
      break;
    }
    case ObjectType::kCount: break;
  }
  Eigen::AlignedBox3d box;
  for (std::size_t i = first; i < out->size(); ++i) box.extend((*out)[i].WorldBounds());
  return box.isEmpty() ? 0.0 : (box.max() - box.min()).head<2>().norm();
}

Status GenerateTerrain(const TerrainConfig& c, std::uint64_t seed, TerrainScene* out) {
  if (!(c.size_x >= 1.0 && c.size_x <= 1000.0 && c.size_y >= 1.0 && c.size_y <= 1000.0) ||
      !(c.ground_spacing >= 0.01 && c.ground_spacing <= 2.0) || c.perlin_octaves < 0 || c.perlin_octaves > 8 ||
      !(c.perlin_wavelength > 0.0) || !(c.perlin_amplitude >= 0.0) || c.min_objects < 0 ||
      c.max_objects < c.min_objects || !(c.min_diameter > 0.0) || c.max_diameter < c.min_diameter ||
      !(c.min_scale > 0.0) || c.max_scale < c.min_scale || c.floating_fraction < 0.0 || c.floating_fraction > 1.0 ||
      (c.ground_mode == GroundMode::kStepped && !(c.step_height > 0.0))) {
    return Status::Error(StatusCode::kInvalidArgument, "terrain config: a value is out of range");
  }
  TerrainScene s;
  s.seed = seed;
  s.size_x = c.size_x;
  s.size_y = c.size_y;
  const std::uint64_t ground_seed = MixSeed(seed, 1);
  auto height = [&](double x, double y) {
    double h = 0.0, amp = c.perlin_amplitude, wl = c.perlin_wavelength;
    for (int o = 0; o < c.perlin_octaves; ++o) {
      h += amp * 1.4 * Perlin2(x / wl, y / wl, MixSeed(ground_seed, static_cast<std::uint64_t>(o)));
      amp *= 0.5;
      wl *= 0.5;
    }
    if (c.ground_mode == GroundMode::kStepped) h = std::round(h / c.step_height) * c.step_height;
    return h;
  };
  VOXTRAV_RETURN_IF_ERROR(Heightfield::Sample(-0.5 * c.size_x, -0.5 * c.size_y, 0.5 * c.size_x, 0.5 * c.size_y,
                                              c.ground_spacing, height, &s.ground));
  std::uint64_t rng = MixSeed(seed, 2);
  const double area_scale = c.size_x * c.size_y / (32.0 * 32.0);
  const int lo = static_cast<int>(std::lround(c.min_objects * area_scale));
  const int hi = static_cast<int>(std::lround(c.max_objects * area_scale));
  const int n = lo + static_cast<int>(Uniform01(&rng) * (hi - lo + 1));
  const int kTypes = static_cast<int>(ObjectType::kCount);
  for (int i = 0; i < n; ++i) {
    // Diameter with density proportional to 1 / d (log-uniform): small objects are frequent.
    const double diam = c.min_diameter * std::pow(c.max_diameter / c.min_diameter, Uniform01(&rng));
    int t = std::min(kTypes - 1, static_cast<int>(Uniform01(&rng) * kTypes));
    // Structured objects need room; small ones become basic shapes.
    if (diam < 0.8 && t > static_cast<int>(ObjectType::kRock) && t != static_cast<int>(ObjectType::kPipe)) t = t % 5;
    // A type outside the library becomes the next type inside it (in kAll every type is inside,
    // so its scenes are those of the code before libraries existed).
    while (!LibraryHas(c.library, static_cast<ObjectType>(t))) t = (t + 1) % kTypes;
    const double scale = UniformRange(&rng, c.min_scale, c.max_scale);
    const double yaw = UniformRange(&rng, -M_PI, M_PI);
    const double x = UniformRange(&rng, -0.5 * c.size_x, 0.5 * c.size_x);
    const double y = UniformRange(&rng, -0.5 * c.size_y, 0.5 * c.size_y);
    const bool floating = Uniform01(&rng) < c.floating_fraction;
    const double fz = floating ? UniformRange(&rng, 0.0, c.max_float) : 0.0;
    std::uint64_t obj_rng = MixSeed(seed, 1000 + static_cast<std::uint64_t>(i));
    PlacedObject o;
    o.type = static_cast<ObjectType>(t);
    o.position = Eigen::Vector3d(x, y, s.ground.HeightAt(x, y) + fz);
    o.yaw = yaw;
    o.scale = scale;
    o.float_height = fz;
    o.first_primitive = static_cast<std::uint32_t>(s.primitives.size());
    std::vector<Primitive> prims;
    o.diameter = AppendObject(o.type, diam, scale, yaw, o.position, &obj_rng, &prims, c.library);
    if (c.clear_radius > 0.0) {
      bool clear = true;
      for (const Primitive& p : prims) {
        const Eigen::AlignedBox3d b = p.WorldBounds();
        const double ex = std::max(0.0, std::max(b.min().x(), -b.max().x()));
        const double ey = std::max(0.0, std::max(b.min().y(), -b.max().y()));
        if (std::hypot(ex, ey) < c.clear_radius) clear = false;
      }
      if (!clear) continue;
    }
    for (Primitive& p : prims) {
      p.object = static_cast<std::uint32_t>(s.objects.size());
      s.primitives.push_back(p);
    }
    o.primitive_count = static_cast<std::uint32_t>(prims.size());
    s.objects.push_back(o);
  }
  *out = std::move(s);
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Scene file.

namespace {
std::string Hex(double v) { return fmt::format("{:a}", v); }
}  // namespace

std::string FormatScene(const TerrainScene& s) {
  std::string text;
  text.reserve(64 + static_cast<std::size_t>(s.ground.nx()) * static_cast<std::size_t>(s.ground.ny()) * 24 +
               s.primitives.size() * 300);
  text += "voxtrav-scene 1\n";
  text += fmt::format("seed {}\nsize {} {}\n", s.seed, Hex(s.size_x), Hex(s.size_y));
  if (s.ground.empty()) {
    text += "ground none\n";
  } else {
    const Heightfield& g = s.ground;
    text += fmt::format("ground {} {} {} {} {}\n", Hex(g.x0()), Hex(g.y0()), Hex(g.spacing()), g.nx(), g.ny());
    for (int iy = 0; iy < g.ny(); ++iy) {
      for (int ix = 0; ix < g.nx(); ++ix) {
        text += Hex(g.vertex(ix, iy));
        text += ix + 1 < g.nx() ? ' ' : '\n';
      }
    }
  }
  text += fmt::format("objects {}\n", s.objects.size());
  for (const PlacedObject& o : s.objects) {
    text += fmt::format("{} {} {} {} {} {} {} {} {} {}\n", static_cast<int>(o.type), Hex(o.position.x()),
                        Hex(o.position.y()), Hex(o.position.z()), Hex(o.yaw), Hex(o.scale), Hex(o.diameter),
                        Hex(o.float_height), o.first_primitive, o.primitive_count);
  }
  text += fmt::format("primitives {}\n", s.primitives.size());
  for (const Primitive& p : s.primitives) {
    const Eigen::Matrix3d R = p.T_world_prim.rotation();
    const Eigen::Vector3d t = p.T_world_prim.translation();
    text += fmt::format("{} {}", static_cast<int>(p.shape), p.object);
    for (int i = 0; i < 3; ++i) text += " " + Hex(t[i]);
    for (int r = 0; r < 3; ++r) {
      for (int cc = 0; cc < 3; ++cc) text += " " + Hex(R(r, cc));
    }
    for (int i = 0; i < 3; ++i) text += " " + Hex(p.size[i]);
    text += '\n';
  }
  text += "end\n";
  return text;
}

Status SaveScene(const TerrainScene& s, const std::string& path) {
  const std::string text = FormatScene(s);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return Status::Error(StatusCode::kIoError, "cannot write {}", tmp);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    if (!f) return Status::Error(StatusCode::kIoError, "write to {} failed", tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return Status::Error(StatusCode::kIoError, "cannot rename to {}", path);
  return Status::Ok();
}

namespace {
// Minimal tokenizer over the whole text: whitespace-separated words.
struct Reader {
  const char* p;
  const char* end;
  std::string word;  // scratch for strtod, which needs a terminated string
  bool Word(std::string_view* w) {
    while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
    const char* s = p;
    while (p < end && !std::isspace(static_cast<unsigned char>(*p))) ++p;
    if (p == s) return false;
    *w = std::string_view(s, static_cast<std::size_t>(p - s));
    return true;
  }
  // Bytes left: every further entry of n words needs at least 2 n of them (word + separator).
  std::size_t Remaining() const { return static_cast<std::size_t>(end - p); }
  bool Num(double* v) {
    std::string_view w;
    if (!Word(&w)) return false;
    word.assign(w.data(), w.size());
    char* e = nullptr;
    *v = std::strtod(word.c_str(), &e);
    return e != word.c_str() && *e == '\0' && std::isfinite(*v);
  }
  // Decimal digits only (no sign, no spaces), no overflow.
  bool UInt(std::uint64_t* v) {
    std::string_view w;
    if (!Word(&w)) return false;
    const auto r = std::from_chars(w.data(), w.data() + w.size(), *v, 10);
    return r.ec == std::errc() && r.ptr == w.data() + w.size() && std::isdigit(static_cast<unsigned char>(w[0]));
  }
  // A count or index in [0, max].
  bool Count(std::uint64_t max, std::uint64_t* v) { return UInt(v) && *v <= max; }
  bool Expect(std::string_view k) {
    std::string_view w;
    return Word(&w) && w == k;
  }
};
}  // namespace

Status LoadScene(const std::string& path, TerrainScene* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::Error(StatusCode::kNotFound, "cannot open scene {}", path);
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return Status::Error(StatusCode::kIoError, "cannot read scene {}", path);
  return ParseScene(ss.str(), out, path);
}

Status ParseScene(std::string_view text, TerrainScene* out, std::string_view name) {
  Reader r{text.data(), text.data() + text.size(), {}};
  auto bad = [&](const char* what) { return Status::Error(StatusCode::kCorrupt, "{}: bad or missing {}", name, what); };
  std::uint64_t version = 0;
  if (!r.Expect("voxtrav-scene") || !r.UInt(&version)) return bad("header");
  if (version != 1) return Status::Error(StatusCode::kUnsupported, "{}: scene version {}", name, version);
  TerrainScene s;
  if (!r.Expect("seed") || !r.UInt(&s.seed)) return bad("seed");
  if (!r.Expect("size") || !r.Num(&s.size_x) || !r.Num(&s.size_y) || s.size_x < 0.0 || s.size_y < 0.0) return bad("size");
  if (!r.Expect("ground")) return bad("ground");
  {
    const char* save = r.p;
    std::string_view w;
    if (!r.Word(&w)) return bad("ground");
    if (w != "none") {
      r.p = save;
      double x0 = 0, y0 = 0, sp = 0;
      std::uint64_t nx = 0, ny = 0;
      constexpr std::uint64_t kMaxSide = 1u << 20;  // vertices per side
      if (!r.Num(&x0) || !r.Num(&y0) || !r.Num(&sp) || !r.Count(kMaxSide, &nx) || !r.Count(kMaxSide, &ny) || nx < 2 ||
          ny < 2 || !(sp > 0.0) || !std::isfinite(x0 + sp * static_cast<double>(nx - 1)) ||
          !std::isfinite(y0 + sp * static_cast<double>(ny - 1))) {
        return bad("ground grid");
      }
      if (nx * ny > r.Remaining() / 2) return bad("ground heights (more than the text holds)");
      std::vector<double> h(static_cast<std::size_t>(nx * ny));
      for (double& v : h) {
        if (!r.Num(&v)) return bad("ground heights");
      }
      const Status st = Heightfield::Create(x0, y0, sp, static_cast<int>(nx), static_cast<int>(ny), std::move(h), &s.ground);
      if (!st.ok()) return Status::Error(StatusCode::kCorrupt, "{}: {}", name, st.message());
    }
  }
  constexpr std::uint64_t kMaxIndex = 0xFFFFFFFFu;  // object and primitive indices are uint32
  std::uint64_t n = 0;
  if (!r.Expect("objects") || !r.Count(kMaxIndex, &n)) return bad("objects");
  if (n > r.Remaining() / 20) return bad("objects (more than the text holds)");
  s.objects.resize(static_cast<std::size_t>(n));
  for (PlacedObject& o : s.objects) {
    std::uint64_t t = 0, fp = 0, pc = 0;
    if (!r.Count(static_cast<std::uint64_t>(ObjectType::kCount) - 1, &t) || !r.Num(&o.position.x()) ||
        !r.Num(&o.position.y()) || !r.Num(&o.position.z()) || !r.Num(&o.yaw) || !r.Num(&o.scale) ||
        !r.Num(&o.diameter) || !r.Num(&o.float_height) || !r.Count(kMaxIndex, &fp) || !r.Count(kMaxIndex, &pc)) {
      return bad("object");
    }
    o.type = static_cast<ObjectType>(t);
    o.first_primitive = static_cast<std::uint32_t>(fp);
    o.primitive_count = static_cast<std::uint32_t>(pc);
  }
  if (!r.Expect("primitives") || !r.Count(kMaxIndex, &n)) return bad("primitives");
  if (n > r.Remaining() / 34) return bad("primitives (more than the text holds)");
  s.primitives.resize(static_cast<std::size_t>(n));
  for (Primitive& p : s.primitives) {
    std::uint64_t sh = 0, obj = 0;
    if (!r.Count(3, &sh) || !r.Count(kMaxIndex, &obj)) return bad("primitive");
    if (!s.objects.empty() && obj >= s.objects.size()) return bad("primitive object index");
    p.shape = static_cast<Shape>(sh);
    p.object = static_cast<std::uint32_t>(obj);
    Eigen::Vector3d t;
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i) {
      if (!r.Num(&t[i])) return bad("primitive pose");
    }
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        if (!r.Num(&R(i, j))) return bad("primitive pose");
      }
    }
    for (int i = 0; i < 3; ++i) {
      if (!r.Num(&p.size[i]) || p.size[i] < 0.0) return bad("primitive size");
    }
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || !(R.determinant() > 0.0)) {
      return bad("primitive rotation");
    }
    p.T_world_prim = Eigen::Isometry3d::Identity();
    p.T_world_prim.linear() = R;
    p.T_world_prim.translation() = t;
  }
  for (const PlacedObject& o : s.objects) {
    if (static_cast<std::uint64_t>(o.first_primitive) + o.primitive_count > s.primitives.size()) {
      return bad("object primitive range");
    }
  }
  if (!r.Expect("end")) return bad("end marker");
  *out = std::move(s);
  return Status::Ok();
}

}  // namespace voxtrav::sim::labels

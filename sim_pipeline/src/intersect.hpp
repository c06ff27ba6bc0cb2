// Ray / shape intersection kernels used by the scene (internal header).
//
// Analytic solids are intersected in double precision in their own frame; triangles (stored as
// float vertices) in double with Moller-Trumbore. All functions are allocation-free and noexcept.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim::detail {

// An analytic solid. R_prim_world / p_world_prim: rotation from world to primitive frame and the
// primitive origin in the world frame (so x_prim = R_prim_world * (x_world - p_world_prim)).
struct Analytic {
  Eigen::Matrix3d R_prim_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_world_prim = Eigen::Vector3d::Zero();
  // box: half extents; cylinder: (radius, half height, -); sphere: (radius, -, -);
  // capsule: (radius, half segment length, -).
  Eigen::Vector3d dims = Eigen::Vector3d::Zero();
  ObjectKind kind = ObjectKind::kBox;
  ObjectId object = kNoObject;
};

// A triangle: its three vertices in the world frame, stored in float. The intersection is
// computed in double from these floats, so two triangles sharing an edge see bit-identical edge
// vertices and a ray through the shared edge hits at least one of them (no cracks).
struct Triangle {
  float v0[3];
  float v1[3];
  float v2[3];
  ObjectId object;
};

// Barycentric slack: a ray through an edge shared by two triangles must hit one of them despite
// rounding (errors are ~1e-14 in double for metre-sized triangles seen from tens of metres).
inline constexpr double kBarycentricEps = 1e-10;

// Moller-Trumbore in double, two-sided. Accepts t in [t_min, t_max] (inclusive). o, d: ray origin
// and unit direction in the world frame.
inline bool IntersectTriangle(const double o[3], const double d[3], const float v0[3],
                              const float v1[3], const float v2[3], double t_min, double t_max,
                              double* t_out) noexcept {
  const double ax = v0[0];
  const double ay = v0[1];
  const double az = v0[2];
  const double e1x = static_cast<double>(v1[0]) - ax;
  const double e1y = static_cast<double>(v1[1]) - ay;
  const double e1z = static_cast<double>(v1[2]) - az;
  const double e2x = static_cast<double>(v2[0]) - ax;
  const double e2y = static_cast<double>(v2[1]) - ay;
  const double e2z = static_cast<double>(v2[2]) - az;
  const double px = d[1] * e2z - d[2] * e2y;
  const double py = d[2] * e2x - d[0] * e2z;
  const double pz = d[0] * e2y - d[1] * e2x;
  const double det = e1x * px + e1y * py + e1z * pz;
  if (!(std::fabs(det) > 1e-30)) return false;  // parallel to the plane (or NaN)
  const double inv_det = 1.0 / det;
  const double tx = o[0] - ax;
  const double ty = o[1] - ay;
  const double tz = o[2] - az;
  const double u = (tx * px + ty * py + tz * pz) * inv_det;
  if (u < -kBarycentricEps || u > 1.0 + kBarycentricEps) return false;
  const double qx = ty * e1z - tz * e1y;
  const double qy = tz * e1x - tx * e1z;
  const double qz = tx * e1y - ty * e1x;
  const double v = (d[0] * qx + d[1] * qy + d[2] * qz) * inv_det;
  if (v < -kBarycentricEps || u + v > 1.0 + kBarycentricEps) return false;
  const double t = (e2x * qx + e2y * qy + e2z * qz) * inv_det;
  if (!(t >= t_min) || !(t <= t_max)) return false;
  *t_out = t;
  return true;
}

// Unit normal of the triangle (v0, v1, v2) oriented against the ray direction d (world frame).
inline Eigen::Vector3d TriangleNormal(const float v0[3], const float v1[3], const float v2[3],
                                      const Eigen::Vector3d& d) noexcept {
  const Eigen::Vector3d a(v0[0], v0[1], v0[2]);
  const Eigen::Vector3d e1 = Eigen::Vector3d(v1[0], v1[1], v1[2]) - a;
  const Eigen::Vector3d e2 = Eigen::Vector3d(v2[0], v2[1], v2[2]) - a;
  Eigen::Vector3d n = e1.cross(e2).normalized();
  if (n.dot(d) > 0.0) n = -n;
  return n;
}

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// Interval of a slab |x| <= h along one axis for o + t d. False if the ray misses the slab.
inline bool Slab(double o, double d, double h, double* t0, double* t1) noexcept {
  if (d == 0.0) {
    if (std::fabs(o) > h) return false;
    *t0 = -kInf;
    *t1 = kInf;
    return true;
  }
  const double inv = 1.0 / d;
  double a = (-h - o) * inv;
  double b = (h - o) * inv;
  if (a > b) std::swap(a, b);
  *t0 = a;
  *t1 = b;
  return true;
}

// Interval of a sphere (centre c, radius r) along o + t d, d unit.
inline bool SphereInterval(const Eigen::Vector3d& oc, const Eigen::Vector3d& d, double r,
                           double* t0, double* t1) noexcept {
  const double b = oc.dot(d);
  const double c = oc.squaredNorm() - r * r;
  const double disc = b * b - c;
  if (disc < 0.0) return false;
  const double s = std::sqrt(disc);
  *t0 = -b - s;
  *t1 = -b + s;
  return true;
}

// Interval of the infinite cylinder x^2 + y^2 <= r^2 (local frame) along o + t d.
inline bool TubeInterval(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double* t0,
                         double* t1) noexcept {
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  if (a < 1e-18) {
    if (c > 0.0) return false;
    *t0 = -kInf;
    *t1 = kInf;
    return true;
  }
  const double b = o.x() * d.x() + o.y() * d.y();
  const double disc = b * b - a * c;
  if (disc < 0.0) return false;
  const double s = std::sqrt(disc);
  *t0 = (-b - s) / a;
  *t1 = (-b + s) / a;
  return true;
}

// Picks the first boundary crossing of [tn, tf] inside [t_min, t_max]; which == 0 entry, 1 exit.
inline bool PickCrossing(double tn, double tf, double t_min, double t_max, double* t,
                         int* which) noexcept {
  if (tn > tf) return false;
  if (tn >= t_min && tn <= t_max) {
    *t = tn;
    *which = 0;
    return true;
  }
  if (tf >= t_min && tf <= t_max) {
    *t = tf;
    *which = 1;
    return true;
  }
  return false;
}

// Closest boundary crossing of an analytic solid in [t_min, t_max]. normal_world is unit and
// oriented against d.
inline bool IntersectAnalytic(const Analytic& a, const Eigen::Vector3d& o_world,
                              const Eigen::Vector3d& d_world, double t_min, double t_max,
                              double* t_out, Eigen::Vector3d* normal_world) noexcept {
  const Eigen::Vector3d o = a.R_prim_world * (o_world - a.p_world_prim);
  const Eigen::Vector3d d = a.R_prim_world * d_world;
  double t = 0.0;
  int which = 0;
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  switch (a.kind) {
    case ObjectKind::kBox: {
      double tn = -kInf;
      double tf = kInf;
      int an = 0;
      int af = 0;
      for (int i = 0; i < 3; ++i) {
        double t0 = 0.0;
        double t1 = 0.0;
        if (!Slab(o[i], d[i], a.dims[i], &t0, &t1)) return false;
        if (t0 > tn) {
          tn = t0;
          an = i;
        }
        if (t1 < tf) {
          tf = t1;
          af = i;
        }
      }
      if (!PickCrossing(tn, tf, t_min, t_max, &t, &which)) return false;
      const int axis = which == 0 ? an : af;
      n = Eigen::Vector3d::Zero();
      n[axis] = 1.0;
      break;
    }
    case ObjectKind::kSphere: {
      double t0 = 0.0;
      double t1 = 0.0;
      if (!SphereInterval(o, d, a.dims.x(), &t0, &t1)) return false;
      if (!PickCrossing(t0, t1, t_min, t_max, &t, &which)) return false;
      n = o + t * d;
      break;
    }
    case ObjectKind::kCylinder: {
      double s0 = 0.0;
      double s1 = 0.0;
      double z0 = 0.0;
      double z1 = 0.0;
      if (!TubeInterval(o, d, a.dims.x(), &s0, &s1)) return false;
      if (!Slab(o.z(), d.z(), a.dims.y(), &z0, &z1)) return false;
      const double tn = s0 > z0 ? s0 : z0;
      const double tf = s1 < z1 ? s1 : z1;
      if (!PickCrossing(tn, tf, t_min, t_max, &t, &which)) return false;
      const bool side = which == 0 ? s0 >= z0 : s1 <= z1;
      const Eigen::Vector3d p = o + t * d;
      n = side ? Eigen::Vector3d(p.x(), p.y(), 0.0) : Eigen::Vector3d(0.0, 0.0, p.z());
      break;
    }
    case ObjectKind::kCapsule: {
      const double r = a.dims.x();
      const double hl = a.dims.y();
      double tn = kInf;
      double tf = -kInf;
      double t0 = 0.0;
      double t1 = 0.0;
      double z0 = 0.0;
      double z1 = 0.0;
      if (TubeInterval(o, d, r, &t0, &t1) && Slab(o.z(), d.z(), hl, &z0, &z1)) {
        const double a0 = t0 > z0 ? t0 : z0;
        const double a1 = t1 < z1 ? t1 : z1;
        if (a0 <= a1) {
          tn = a0;
          tf = a1;
        }
      }
      for (int end = 0; end < 2; ++end) {
        const Eigen::Vector3d oc = o - Eigen::Vector3d(0.0, 0.0, end == 0 ? hl : -hl);
        if (SphereInterval(oc, d, r, &t0, &t1)) {
          if (t0 < tn) tn = t0;
          if (t1 > tf) tf = t1;
        }
      }
      if (!PickCrossing(tn, tf, t_min, t_max, &t, &which)) return false;
      const Eigen::Vector3d p = o + t * d;
      const double zc = p.z() > hl ? hl : (p.z() < -hl ? -hl : p.z());
      n = p - Eigen::Vector3d(0.0, 0.0, zc);
      break;
    }
    case ObjectKind::kGround:
    case ObjectKind::kMesh:
      return false;
  }
  const double len = n.norm();
  n = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d(-d);
  Eigen::Vector3d nw = a.R_prim_world.transpose() * n;
  if (nw.dot(d_world) > 0.0) nw = -nw;
  *t_out = t;
  *normal_world = nw;
  return true;
}

}  // namespace voxtrav::sim::detail

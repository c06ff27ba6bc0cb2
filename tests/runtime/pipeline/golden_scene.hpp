// The golden input: two sensors, six sweeps of a moving, turning robot over a scene of ground, a
// wall and a table, made with +, -, *, / and sqrt only, so the clouds are the same bytes on every
// IEEE-754 machine (the project compiles with -ffp-contract=off). The yaw comes from the rational
// parametrisation cos = (1 - u^2) / (1 + u^2), sin = 2u / (1 + u^2), never from libm.
// Used by golden_test.cpp (the stages in process) and tests/replay/replay_golden_test.cpp (the
// same input as a recorded bag through voxtrav-replay's path). Test code: allocates freely.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "synthetic_sweep.hpp"
#include "voxtrav_msgs/msg/RiskMap.h"

namespace voxtrav::test::golden {

inline constexpr int kSweeps = 6;
inline constexpr std::int64_t kPeriod = 100 * kMs;  // ns per sweep
inline constexpr int kPointsPerCloud = 20000;

// The recorded digest of the native risk maps (voxtrav_msgs/RiskMap) the pipeline publishes for
// this input with the shipped model, on every kernel variant and architecture, folded by
// FoldRiskMap (below) map after map. golden_test.cpp's last stage;
// tests/replay/replay_golden_test.cpp requires the same from the input replayed as a bag.
inline constexpr std::uint64_t kPublishedDigest = 0xf6d781aca0e3f52bULL;

// FNV-1a, 64 bit.
class Digest {
 public:
  void Bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 0x100000001b3ULL;
  }
  template <typename T>
  void Value(const T& v) {
    Bytes(&v, sizeof v);
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

inline std::string Hex(std::uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016llxULL", static_cast<unsigned long long>(v));
  return b;
}

// Folds a native risk map into `d` as kPublishedDigest is made: origin_x, origin_y, origin_z,
// each voxel's x, y, z, then the risk bytes.
inline void FoldRiskMap(const voxtrav_msgs::msg::RiskMap& map, Digest* d) {
  d->Value(map.origin_x());
  d->Value(map.origin_y());
  d->Value(map.origin_z());
  for (const auto& v : map.voxels()) {
    d->Value(v.x());
    d->Value(v.y());
    d->Value(v.z());
  }
  d->Bytes(map.risk().data(), map.risk().size());
}

// T_odom_base(t): along (0.8, 0.2) m/s from (0, 0, 0.5), yaw with tan(yaw / 2) = 0.4 t (about
// 0.8 rad/s at the start), t in s since kT0. No libm.
inline Eigen::Isometry3d OdomBase(std::int64_t t_ns) {
  const double t = static_cast<double>(t_ns - kT0) * 1e-9;
  const double u = 0.4 * t;
  const double c = (1.0 - u * u) / (1.0 + u * u), s = (2.0 * u) / (1.0 + u * u);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  T.translation() = Eigen::Vector3d(0.8 * t, 0.2 * t, 0.5);
  return T;
}

// A deterministic 32-bit hash (splitmix-like) for point placement.
inline std::uint32_t Hash(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}
inline double Unit(std::uint32_t h) { return static_cast<double>(h & 0xffffffU) / 16777216.0; }

// World points of one cloud: ground (z = 0), a wall (x = 3.5, 1.5 m high) and a table (top at
// z = 0.75 over [-2, -1] x [0.5, 2], four legs), around the base, each at its own time over
// [t0, t0 + kPeriod). `salt` = 2 * sweep + sensor index.
inline std::vector<WorldPoint> ScenePoints(std::int64_t t0, std::uint32_t salt) {
  std::vector<WorldPoint> pts;
  pts.reserve(kPointsPerCloud);
  const std::int64_t dt = kPeriod / kPointsPerCloud;
  for (int i = 0; i < kPointsPerCloud; ++i) {
    const std::uint32_t h = Hash(salt * 2654435761U + static_cast<std::uint32_t>(i));
    const double a = Unit(h), b = Unit(Hash(h)), c = Unit(Hash(h + 1U));
    const std::int64_t t = t0 + dt * i;
    Eigen::Vector3d p;
    switch (h % 8) {
      case 0:
        p = Eigen::Vector3d(3.5, -3.0 + 6.0 * a, 1.5 * b);
        break;
      case 1:
        p = Eigen::Vector3d(-2.0 + a, 0.5 + 1.5 * b, 0.75);
        break;
      case 2: {
        const double lx = (h & 256U) ? -1.95 : -1.05, ly = (h & 512U) ? 0.55 : 1.95;
        p = Eigen::Vector3d(lx + 0.04 * a, ly + 0.04 * b, 0.75 * c);
        break;
      }
      default:
        p = Eigen::Vector3d(-3.8 + 7.6 * a, -3.8 + 7.6 * b, 0.0);
        p.head<2>() += OdomBase(t).translation().head<2>();
        break;
    }
    pts.push_back({p, t});
  }
  return pts;
}

// The times of the poses the golden input has: every 10 ms from kT0 - 100 ms to the end of the
// last sweep (kT0 + kSweeps * kPeriod).
inline std::vector<std::int64_t> PoseTimes() {
  std::vector<std::int64_t> t;
  for (std::int64_t s = kT0 - 100 * kMs; s <= kT0 + kSweeps * kPeriod; s += 10 * kMs) t.push_back(s);
  return t;
}

}  // namespace voxtrav::test::golden

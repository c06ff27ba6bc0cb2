// Helpers shared by the map tests: simulated sweeps as ScanRays, occupied-voxel sets, IoU.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <tuple>
#include <vector>

#include "voxtrav/runtime/map/occupancy_map.hpp"
#include "voxtrav/sim/lidar/lidar.hpp"

namespace voxtrav::map::test {

// Appends the rays of `sweep` (simulated with `mount`) in the world frame: each point's origin
// is T_world_sensor at its azimuth step's firing time; a no-return beam becomes a ray along its
// direction flagged no_return. If `single_origin` is non-null, every ray uses that origin instead
// (for comparisons with OctoMap's one-origin insertPointCloud).
inline void AppendSweepRays(const sim::SweepOutput& sweep, const sim::LidarMount& mount,
                            std::vector<ScanRay>* rays,
                            const Eigen::Vector3d* single_origin = nullptr) {
  for (int ring = 0; ring < sweep.height; ++ring) {
    for (int k = 0; k < sweep.width; ++k) {
      const sim::LidarPoint& p = sweep.at(ring, k);
      const Eigen::Isometry3d& T = sweep.T_world_sensor[static_cast<std::size_t>(k)];
      const Eigen::Vector3d o = single_origin ? *single_origin : T.translation();
      ScanRay r;
      r.ox = static_cast<float>(o.x());
      r.oy = static_cast<float>(o.y());
      r.oz = static_cast<float>(o.z());
      Eigen::Vector3d e;
      if (std::isfinite(p.x)) {
        e = T * Eigen::Vector3d(p.x, p.y, p.z);
      } else {
        e = T.translation() + T.linear() * mount.pattern.DirectionSensor(ring, k);
        r.no_return = 1;
      }
      r.ex = static_cast<float>(e.x());
      r.ey = static_cast<float>(e.y());
      r.ez = static_cast<float>(e.z());
      rays->push_back(r);
    }
  }
}

using KeyTuple = std::tuple<std::int32_t, std::int32_t, std::int32_t>;

inline std::set<KeyTuple> OccupiedSet(const OccupancyMap& map) {
  std::set<KeyTuple> out;
  const std::int16_t thr = map.threshold_q();
  map.ForEachKnownVoxel([&](const VoxelKey& k, std::int16_t v) {
    if (v >= thr) out.emplace(k.x, k.y, k.z);
  });
  return out;
}

inline double IoU(const std::set<KeyTuple>& a, const std::set<KeyTuple>& b) {
  std::size_t inter = 0;
  for (const KeyTuple& k : a) inter += b.count(k);
  const std::size_t uni = a.size() + b.size() - inter;
  return uni == 0 ? 1.0 : static_cast<double>(inter) / static_cast<double>(uni);
}

}  // namespace voxtrav::map::test

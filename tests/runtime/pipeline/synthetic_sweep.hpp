// Synthetic sweeps for the scan-assembly tests (tests/runtime/input/scan_assembly*_test.cpp) and the
// pipeline's: a known robot motion and PointCloud2s of world points as a sensor on that robot saw
// them, each point at its own time, so deskewing can be checked exactly.
//   motion   T_odom_base(t): straight along odom +x at 1 m/s from (0, 0, 0.5), turning about +z
//            at 0.5 rad/s; PoseBuffer's linear + slerp interpolation reproduces it exactly
//   clouds   x, y, z float32 + "t" uint32 ns after the stamp (the Ouster layout), 16 B per point
// Test code: allocates freely.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "sensor_msgs/msg/PointCloud2.h"
#include "voxtrav/runtime/input/pose_buffer.hpp"
#include "voxtrav/runtime/pipeline/config.hpp"

namespace voxtrav::test {

inline constexpr std::int64_t kMs = 1000000;
inline constexpr std::int64_t kT0 = 1700000000LL * 1000000000LL;  // a wall-clock-like epoch, ns

inline Eigen::Isometry3d TrueOdomBase(std::int64_t t_ns) {
  const double t = static_cast<double>(t_ns - kT0) * 1e-9;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(1.0 * t, 0.0, 0.5);
  T.linear() = Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

inline void InsertPose(input::PoseBuffer* poses, std::int64_t t_ns) {
  const Eigen::Isometry3d T = TrueOdomBase(t_ns);
  ASSERT_TRUE(poses->Insert(t_ns, T.translation(), Eigen::Quaterniond(T.rotation())).ok());
}

// One point of a synthetic cloud: a world point observed at time t.
struct WorldPoint {
  Eigen::Vector3d p_odom;
  std::int64_t t_ns;
  bool trunk = false;  // a hit on the robot's own body (self-filter tests)
};

// T_odom_base(t_ns) of a robot motion.
using Motion = Eigen::Isometry3d (*)(std::int64_t t_ns);

// The world points as the sensor at T_base_sensor on the robot moving by `motion` saw them at
// their times.
inline sensor_msgs::msg::PointCloud2 MakeCloud(const std::string& frame, std::int64_t stamp_ns,
                                               const Eigen::Isometry3d& T_base_sensor,
                                               const std::vector<WorldPoint>& points,
                                               Motion motion = TrueOdomBase) {
  sensor_msgs::msg::PointCloud2 msg;
  msg.header().frame_id(frame);
  msg.header().stamp().sec(static_cast<std::int32_t>(stamp_ns / 1000000000));
  msg.header().stamp().nanosec(static_cast<std::uint32_t>(stamp_ns % 1000000000));
  const char* names[4] = {"x", "y", "z", "t"};
  const std::uint8_t types[4] = {7, 7, 7, 6};
  std::vector<sensor_msgs::msg::PointField> fields;
  for (int i = 0; i < 4; ++i) {
    sensor_msgs::msg::PointField f;
    f.name(names[i]);
    f.offset(static_cast<std::uint32_t>(4 * i));
    f.datatype(types[i]);
    f.count(1);
    fields.push_back(f);
  }
  msg.fields(fields);
  msg.height(1);
  msg.width(static_cast<std::uint32_t>(points.size()));
  msg.point_step(16);
  msg.row_step(static_cast<std::uint32_t>(16 * points.size()));
  msg.is_bigendian(false);
  msg.is_dense(true);
  msg.data().resize(16 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Isometry3d T_odom_sensor = motion(points[i].t_ns) * T_base_sensor;
    const Eigen::Vector3f p = (T_odom_sensor.inverse() * points[i].p_odom).cast<float>();
    const std::uint32_t dt = static_cast<std::uint32_t>(points[i].t_ns - stamp_ns);
    std::uint8_t* d = msg.data().data() + 16 * i;
    std::memcpy(d, p.data(), 12);
    std::memcpy(d + 12, &dt, 4);
  }
  return msg;
}

// The daemon's defaults with 4096-point sensors and two map threads.
inline pipeline::PipelineConfig TestConfig() {
  pipeline::PipelineConfig c = pipeline::PipelineConfig::Defaults();
  for (auto& s : c.sensors) s.max_points = 4096;
  c.map.num_threads = 2;
  return c;
}

// A ring of world points around the base's path at one sweep's times: ground at z = 0.02 and a
// wall at x = 3, sampled every `dt` from t0.
inline std::vector<WorldPoint> SweepPoints(std::int64_t t0, int n, std::int64_t dt, double phase) {
  std::vector<WorldPoint> pts;
  for (int i = 0; i < n; ++i) {
    const double a = phase + 2.0 * M_PI * i / n;
    const std::int64_t t = t0 + dt * i;
    const double bx = TrueOdomBase(t).translation().x();
    const double r = 1.0 + 2.5 * ((i * 7) % 13) / 13.0;
    if (i % 3 == 0) {
      pts.push_back({Eigen::Vector3d(bx + 3.0, r * std::sin(a), 0.2 + 0.1 * (i % 11)), t});
    } else {
      pts.push_back({Eigen::Vector3d(bx + r * std::cos(a), r * std::sin(a), 0.02), t});
    }
  }
  return pts;
}

}  // namespace voxtrav::test

// nav_msgs/Odometry of a synthetic robot motion (tests/runtime/pipeline/synthetic_sweep.hpp's
// Motion) as the daemon's odometry input receives it: frame "odom", child "base", the pose of
// T_odom_base(t). For the replay tests, which write it into bags or offer its CDR bytes.
// Test code: allocates.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>

#include "nav_msgs/msg/Odometry.h"
#include "synthetic_sweep.hpp"

namespace voxtrav::test {

inline nav_msgs::msg::Odometry MakeOdometry(std::int64_t t_ns, Motion motion) {
  nav_msgs::msg::Odometry m;
  m.header().frame_id("odom");
  m.header().stamp().sec(static_cast<std::int32_t>(t_ns / 1000000000));
  m.header().stamp().nanosec(static_cast<std::uint32_t>(t_ns % 1000000000));
  m.child_frame_id("base");
  const Eigen::Isometry3d T = motion(t_ns);
  const Eigen::Quaterniond q(T.rotation());
  m.pose().pose().position().x(T.translation().x());
  m.pose().pose().position().y(T.translation().y());
  m.pose().pose().position().z(T.translation().z());
  m.pose().pose().orientation().x(q.x());
  m.pose().pose().orientation().y(q.y());
  m.pose().pose().orientation().z(q.z());
  m.pose().pose().orientation().w(q.w());
  return m;
}

}  // namespace voxtrav::test

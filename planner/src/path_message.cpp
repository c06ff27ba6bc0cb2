// nav_msgs/Path filling; see path_message.hpp.
#include "voxtrav/planner/path_message.hpp"

#include <cmath>
#include <string>

namespace voxtrav::planner {
namespace {

bool HorizontalStep(const Waypoint& a, const Waypoint& b) noexcept {
  return a.index.x != b.index.x || a.index.y != b.index.y;
}

}  // namespace

void PlanPathMessage(std::size_t max_poses, nav_msgs::msg::Path* msg) {
  msg->poses().reserve(max_poses);
}

double WaypointYaw(const std::vector<Waypoint>& waypoints, std::size_t k, double fallback_yaw) noexcept {
  // Heading to the next waypoint with horizontal motion; failing that, from the previous one.
  for (std::size_t j = k + 1; j < waypoints.size(); ++j) {
    if (HorizontalStep(waypoints[k], waypoints[j])) {
      const Eigen::Vector3f d = waypoints[j].position - waypoints[k].position;
      return std::atan2(static_cast<double>(d.y()), static_cast<double>(d.x()));
    }
  }
  for (std::size_t j = k; j-- > 0;) {
    if (HorizontalStep(waypoints[j], waypoints[k])) {
      const Eigen::Vector3f d = waypoints[k].position - waypoints[j].position;
      return std::atan2(static_cast<double>(d.y()), static_cast<double>(d.x()));
    }
  }
  return fallback_yaw;
}

void FillPath(const client::RiskMap& map, const std::vector<Waypoint>& waypoints,
              nav_msgs::msg::Path* msg, double fallback_yaw) {
  const std::string_view frame = map.frame_id();
  const std::int64_t stamp = map.stamp_ns();
  const auto sec = static_cast<std::int32_t>(stamp >= 0 ? stamp / 1000000000LL
                                                        : (stamp - 999999999LL) / 1000000000LL);
  const auto nanosec = static_cast<std::uint32_t>(stamp - static_cast<std::int64_t>(sec) * 1000000000LL);
  msg->header().frame_id().assign(frame.data(), frame.size());
  msg->header().stamp().sec(sec);
  msg->header().stamp().nanosec(nanosec);
  msg->poses().resize(waypoints.size());
  for (std::size_t k = 0; k < waypoints.size(); ++k) {
    geometry_msgs::msg::PoseStamped& pose = msg->poses()[k];
    pose.header().frame_id().assign(frame.data(), frame.size());
    pose.header().stamp().sec(sec);
    pose.header().stamp().nanosec(nanosec);
    const Eigen::Vector3f& p = waypoints[k].position;
    pose.pose().position().x(p.x());
    pose.pose().position().y(p.y());
    pose.pose().position().z(p.z());
    const double yaw = WaypointYaw(waypoints, k, fallback_yaw);
    pose.pose().orientation().x(0.0);
    pose.pose().orientation().y(0.0);
    pose.pose().orientation().z(std::sin(yaw / 2.0));
    pose.pose().orientation().w(std::cos(yaw / 2.0));
  }
}

}  // namespace voxtrav::planner

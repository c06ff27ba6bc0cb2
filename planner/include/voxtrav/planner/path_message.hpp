// Planned paths as nav_msgs/msg/Path (what voxtrav-plan publishes on /voxtrav/path, RViz shows).
//
//   header.frame_id = the risk map's frame_id (odometry frame), header.stamp = the map's stamp;
//   poses[k]: the same header, position = waypoint k's voxel centre (metres), orientation = a yaw
//   about +z along the path: the heading from waypoint k to the next one whose horizontal position
//   differs (the last pose, and poses followed only by vertical steps, keep the previous heading;
//   a path without horizontal motion gets `fallback_yaw`).
//
// Allocation: PlanPathMessage reserves `max_poses` poses. FillPath then does not allocate for paths
// up to that length and frame ids short enough for std::string's small-string buffer (15 bytes on
// libstdc++, e.g. "odom"); otherwise it may. Thread-safety: plain functions over caller-owned data.
#pragma once

#include <cstddef>
#include <vector>

#include "nav_msgs/msg/Path.h"
#include "voxtrav/client/risk_map.hpp"
#include "voxtrav/planner/planner.hpp"

namespace voxtrav::planner {

// Reserves `max_poses` poses in `msg`. Allocates.
void PlanPathMessage(std::size_t max_poses, nav_msgs::msg::Path* msg);

// Yaw (radians about +z) of pose k of `waypoints`, as described above.
double WaypointYaw(const std::vector<Waypoint>& waypoints, std::size_t k, double fallback_yaw = 0.0) noexcept;

// Writes `waypoints` (planned on `map`) into `msg`, replacing its poses.
void FillPath(const client::RiskMap& map, const std::vector<Waypoint>& waypoints,
              nav_msgs::msg::Path* msg, double fallback_yaw = 0.0);

}  // namespace voxtrav::planner

// The demo scene and the loop the robot walks through it.
//
// World frame: x east, y north, z up, metres; the scene covers [-20, 20] x [-20, 20] m.
// Ground: flat (z = 0) around the wall, table and low ceiling; a round hill in the north-west and
// a ramp rising towards the north edge (both under ~14 deg of slope).
//
// Layout (all constants below are in the world frame, metres):
//  - a wall along x = 0 (y from -10 to 10) with a door opening centred at y = 0;
//  - a table east of the door, long side along world x, which the robot walks under;
//  - a low-ceiling tunnel (ceiling underside at 0.7 m) north-east of the table, open towards -x;
//  - several boxes, a sphere, a lying capsule, a wedge mesh and thin poles (5 cm diameter).
// DemoPath() goes west -> east along y = 0 through the door and under the table, turns north past
// the tunnel mouth, climbs the ramp, crosses the hill's flank among poles and boxes and returns.
#pragma once

#include <Eigen/Core>

#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/scene.hpp"

namespace voxtrav::sim::demo {

inline constexpr double kHalfSize = 20.0;       // scene spans [-kHalfSize, kHalfSize] in x and y
inline constexpr double kGroundSpacing = 0.25;  // heightfield grid spacing

// Wall with a door (the ground is flat, z = 0, there).
inline constexpr double kWallX = 0.0;            // centre plane of the wall
inline constexpr double kWallThickness = 0.2;    // along x
inline constexpr double kWallMinY = -10.0;
inline constexpr double kWallMaxY = 10.0;
inline constexpr double kWallHeight = 2.5;
inline constexpr double kDoorCenterY = 0.0;
inline constexpr double kDoorWidth = 1.0;        // along y
inline constexpr double kDoorHeight = 2.0;       // opening from z = 0 to 2.0; lintel above

// Table: axis-aligned (yaw 0), long side (kTableLength) along world x, standing on flat ground.
inline constexpr double kTableCenterX = 5.0;
inline constexpr double kTableCenterY = 0.0;
inline constexpr double kTableLength = 1.6;         // along x
inline constexpr double kTableWidth = 1.0;          // along y
inline constexpr double kTableTopZ = 0.95;          // upper surface of the top
inline constexpr double kTableTopThickness = 0.04;  // underside at kTableTopZ - thickness = 0.91
inline constexpr double kTableLegRadius = 0.02;     // four cylindrical legs, floor to underside
inline constexpr double kTableLegInset = 0.06;      // leg axis distance from the top's edges

// Low ceiling: a slab over [kCeilingMinX, kCeilingMaxX] x [kCeilingMinY, kCeilingMaxY] with its
// underside at kCeilingZ, resting on two side walls along x at the y edges (open at both x ends).
inline constexpr double kCeilingMinX = 9.0;
inline constexpr double kCeilingMaxX = 12.0;
inline constexpr double kCeilingMinY = 2.0;
inline constexpr double kCeilingMaxY = 5.0;
inline constexpr double kCeilingZ = 0.7;
inline constexpr double kCeilingThickness = 0.08;
inline constexpr double kCeilingWallThickness = 0.1;

inline constexpr double kPoleRadius = 0.025;  // 5 cm diameter
inline constexpr double kPoleHeight = 2.0;

// Height of the demo ground (the analytic function the heightfield samples), metres.
double GroundHeight(double x, double y) noexcept;

}  // namespace voxtrav::sim::demo

namespace voxtrav::sim {

// Builds (and Build()s) the demo scene into *out. Allocates.
Status MakeDemoScene(Scene* out);

// Waypoints (world x, y, metres) of the demo loop; feed to Trajectory::Create with the scene's
// ground. The path keeps at least 0.4 m clearance around the base centre from every obstacle; it
// passes under the table along its long axis, 0.44 m from each row of legs.
std::vector<Eigen::Vector2d> DemoPath();

}  // namespace voxtrav::sim

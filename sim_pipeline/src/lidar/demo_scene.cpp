#include "voxtrav/sim/lidar/demo_scene.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace voxtrav::sim {

namespace demo {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kHillX = -10.0;
constexpr double kHillY = 8.0;
constexpr double kHillRadius = 5.0;
constexpr double kHillHeight = 0.8;
constexpr double kRampStartY = 12.0;
constexpr double kRampEndY = 16.0;
constexpr double kRampHeight = 0.6;
}  // namespace

double GroundHeight(double x, double y) noexcept {
  double h = 0.0;
  const double r = std::hypot(x - kHillX, y - kHillY);
  if (r < kHillRadius) h += kHillHeight * 0.5 * (1.0 + std::cos(kPi * r / kHillRadius));
  double u = (y - kRampStartY) / (kRampEndY - kRampStartY);
  u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
  h += kRampHeight * u * u * (3.0 - 2.0 * u);
  return h;
}

}  // namespace demo

namespace {

Eigen::Isometry3d Pose(double x, double y, double z, double yaw = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// Box standing on the ground at (x, y), sunk 2 cm into it so no gap shows on slopes.
Status GroundBox(Scene* s, double x, double y, double sx, double sy, double sz, double yaw = 0.0) {
  const double z0 = demo::GroundHeight(x, y) - 0.02;
  return s->AddBox(Pose(x, y, z0 + 0.5 * (sz + 0.02), yaw), {sx, sy, sz + 0.02});
}

Status Pole(Scene* s, double x, double y) {
  const double z0 = demo::GroundHeight(x, y) - 0.02;
  return s->AddCylinder(Pose(x, y, z0 + 0.5 * (demo::kPoleHeight + 0.02)), demo::kPoleRadius,
                        demo::kPoleHeight + 0.02);
}

}  // namespace

Status MakeDemoScene(Scene* out) {
  using namespace demo;
  if (out == nullptr) return Status::Error(StatusCode::kInvalidArgument, "demo scene: null output");
  Scene s;
  Heightfield ground;
  VOXTRAV_RETURN_IF_ERROR(Heightfield::Sample(-kHalfSize, -kHalfSize, kHalfSize, kHalfSize,
                                              kGroundSpacing, demo::GroundHeight, &ground));
  VOXTRAV_RETURN_IF_ERROR(s.SetGround(std::move(ground)));

  // Wall with a door: two wall sections, a lintel above the opening.
  const double door_lo = kDoorCenterY - 0.5 * kDoorWidth;
  const double door_hi = kDoorCenterY + 0.5 * kDoorWidth;
  const double wall_z0 = -0.05;
  const double wall_h = kWallHeight - wall_z0;
  VOXTRAV_RETURN_IF_ERROR(s.AddBox(Pose(kWallX, 0.5 * (kWallMinY + door_lo), wall_z0 + 0.5 * wall_h),
                                   {kWallThickness, door_lo - kWallMinY, wall_h}));
  VOXTRAV_RETURN_IF_ERROR(s.AddBox(Pose(kWallX, 0.5 * (door_hi + kWallMaxY), wall_z0 + 0.5 * wall_h),
                                   {kWallThickness, kWallMaxY - door_hi, wall_h}));
  VOXTRAV_RETURN_IF_ERROR(
      s.AddBox(Pose(kWallX, kDoorCenterY, 0.5 * (kDoorHeight + kWallHeight)),
               {kWallThickness, kDoorWidth, kWallHeight - kDoorHeight}));

  // Table: top and four legs.
  VOXTRAV_RETURN_IF_ERROR(s.AddBox(
      Pose(kTableCenterX, kTableCenterY, kTableTopZ - 0.5 * kTableTopThickness),
      {kTableLength, kTableWidth, kTableTopThickness}));
  const double leg_top = kTableTopZ - kTableTopThickness;
  const double leg_bottom = -0.02;
  for (int i = 0; i < 4; ++i) {
    const double sx = (i & 1) ? 1.0 : -1.0;
    const double sy = (i & 2) ? 1.0 : -1.0;
    VOXTRAV_RETURN_IF_ERROR(s.AddCylinder(
        Pose(kTableCenterX + sx * (0.5 * kTableLength - kTableLegInset),
             kTableCenterY + sy * (0.5 * kTableWidth - kTableLegInset),
             0.5 * (leg_top + leg_bottom)),
        kTableLegRadius, leg_top - leg_bottom));
  }

  // Low-ceiling tunnel: slab on two side walls.
  const double cx = 0.5 * (kCeilingMinX + kCeilingMaxX);
  const double cl = kCeilingMaxX - kCeilingMinX;
  VOXTRAV_RETURN_IF_ERROR(
      s.AddBox(Pose(cx, 0.5 * (kCeilingMinY + kCeilingMaxY), kCeilingZ + 0.5 * kCeilingThickness),
               {cl, kCeilingMaxY - kCeilingMinY, kCeilingThickness}));
  for (const double y : {kCeilingMinY + 0.5 * kCeilingWallThickness,
                         kCeilingMaxY - 0.5 * kCeilingWallThickness}) {
    VOXTRAV_RETURN_IF_ERROR(s.AddBox(Pose(cx, y, 0.5 * (kCeilingZ - 0.02)),
                                     {cl, kCeilingWallThickness, kCeilingZ + 0.02}));
  }

  // Boxes.
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, -3.5, 2.5, 1.0, 1.0, 0.5));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, -8.0, 1.5, 0.6, 0.6, 0.6, 0.5));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, 3.0, -2.0, 0.8, 0.5, 0.4));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, -2.0, -1.5, 0.4, 0.4, 0.4));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, 10.0, -2.5, 1.0, 2.0, 1.0));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, 9.5, 10.0, 1.2, 0.8, 0.6, 0.3));
  VOXTRAV_RETURN_IF_ERROR(GroundBox(&s, -12.0, -6.0, 2.0, 1.0, 1.5));

  // Thin poles.
  VOXTRAV_RETURN_IF_ERROR(Pole(&s, -5.0, 4.5));
  VOXTRAV_RETURN_IF_ERROR(Pole(&s, -5.0, 6.0));
  VOXTRAV_RETURN_IF_ERROR(Pole(&s, -5.5, 7.5));
  VOXTRAV_RETURN_IF_ERROR(Pole(&s, 2.0, 1.2));
  VOXTRAV_RETURN_IF_ERROR(Pole(&s, 7.0, 5.0));

  // A ball and a capsule lying along x.
  VOXTRAV_RETURN_IF_ERROR(s.AddSphere(Pose(-3.0, -5.0, 0.48), 0.5));
  Eigen::Isometry3d capsule = Pose(3.0, 7.0, 0.18);
  capsule.linear() = Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Eigen::Vector3d::UnitY())
                         .toRotationMatrix();
  VOXTRAV_RETURN_IF_ERROR(s.AddCapsule(capsule, 0.2, 1.2));

  // A wedge (triangle mesh): 2 m long along x, 1.5 m wide, rising to 0.5 m.
  const std::vector<Eigen::Vector3d> wedge_v = {
      {0.0, 0.0, 0.0}, {2.0, 0.0, 0.0}, {2.0, 1.5, 0.0}, {0.0, 1.5, 0.0},
      {2.0, 0.0, 0.5}, {2.0, 1.5, 0.5}};
  const std::vector<std::array<std::uint32_t, 3>> wedge_f = {
      {0, 1, 2}, {0, 2, 3}, {0, 4, 1}, {3, 2, 5}, {1, 4, 5}, {1, 5, 2}, {0, 3, 5}, {0, 5, 4}};
  VOXTRAV_RETURN_IF_ERROR(s.AddTriangleMesh(Pose(-11.0, -11.0, -0.01), wedge_v, wedge_f));

  VOXTRAV_RETURN_IF_ERROR(s.Build());
  *out = std::move(s);
  return Status::Ok();
}

std::vector<Eigen::Vector2d> DemoPath() {
  return {{-6.0, 0.0}, {8.0, 0.0}, {8.0, 7.0}, {4.0, 15.0},
          {-4.0, 15.0}, {-7.0, 9.0}, {-6.0, 3.0}};
}

}  // namespace voxtrav::sim

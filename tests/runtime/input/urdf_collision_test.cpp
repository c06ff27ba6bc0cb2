// input/urdf_collision.hpp: the one reader of URDF <collision> elements (RobotModel and the
// simulator's robot bodies), its size convention and its refusals.
#include "voxtrav/runtime/input/urdf_collision.hpp"

#include <gtest/gtest.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace voxtrav::input {
namespace {

constexpr const char* kUrdf = R"(<robot name="r">
  <link name="base">
    <collision><origin xyz="0.1 0 0.2" rpy="0 0 1.5707963267948966"/>
      <geometry><box size="0.4 0.2 0.1"/></geometry></collision>
    <collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
    <collision><geometry><mesh filename="package://r/m.stl"/></geometry></collision>
  </link>
</robot>)";

TEST(UrdfCollision, ReadsEveryElementInTheUrdfSizeConvention) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(kUrdf);
  ASSERT_TRUE(model);
  std::vector<UrdfCollision> c;
  ASSERT_TRUE(ReadUrdfCollisions(*model->getLink("base"), "test", &c).ok());
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].kind, UrdfCollision::Kind::kBox);
  EXPECT_EQ(c[0].size, Eigen::Vector3d(0.4, 0.2, 0.1));  // full extents
  EXPECT_TRUE(c[0].T_link_collision.translation().isApprox(Eigen::Vector3d(0.1, 0.0, 0.2)));
  EXPECT_TRUE((c[0].T_link_collision.linear() * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_EQ(c[1].kind, UrdfCollision::Kind::kCylinder);
  EXPECT_EQ(c[1].size, Eigen::Vector3d(0.05, 0.3, 0.0));  // radius, length
  EXPECT_TRUE(c[1].T_link_collision.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(c[2].kind, UrdfCollision::Kind::kSphere);
  EXPECT_EQ(c[2].size, Eigen::Vector3d(0.02, 0.0, 0.0));  // radius
  EXPECT_EQ(c[3].kind, UrdfCollision::Kind::kMesh);
  EXPECT_EQ(c[3].size, Eigen::Vector3d::Zero());
}

TEST(UrdfCollision, RefusesANonFiniteOriginNamingTheLink) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(kUrdf);
  ASSERT_TRUE(model);
  urdf::Link link = *model->getLink("base");
  link.collision_array[1].reset(new urdf::Collision(*link.collision_array[1]));
  link.collision_array[1]->origin.position.y = std::numeric_limits<double>::infinity();
  std::vector<UrdfCollision> c;
  const Status s = ReadUrdfCollisions(link, "robot.urdf", &c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("urdf robot.urdf: link 'base': non-finite collision origin"),
            std::string::npos)
      << s.message();
}

TEST(UrdfCollision, PoseConversionNormalisesAndRefusesZeroRotations) {
  urdf::Pose p;
  p.position.x = 1.0;
  p.rotation.x = 0.0;
  p.rotation.y = 0.0;
  p.rotation.z = 0.0;
  p.rotation.w = 2.0;  // not unit
  Eigen::Isometry3d T;
  ASSERT_TRUE(UrdfPoseToIsometry(p, &T));
  EXPECT_TRUE(T.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  EXPECT_EQ(T.translation().x(), 1.0);
  p.rotation.w = 0.0;
  EXPECT_FALSE(UrdfPoseToIsometry(p, &T));
  p.rotation.w = std::nan("");
  EXPECT_FALSE(UrdfPoseToIsometry(p, &T));
}

}  // namespace
}  // namespace voxtrav::input

// Tests of input/robot_model.hpp: RobotModel on the fixture data/test_robot.urdf (fixed-joint
// chains with rotations, the inverse and sibling directions, a revolute joint on the chain, missing
// links, malformed and missing files), on the real ANYmal C URDF, and SelfFilter's geometry
// (points just inside / outside each body type, padding included), no allocation and cost.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "voxtrav/runtime/input/robot_model.hpp"
#include "temp_path.hpp"

namespace {

using voxtrav::StatusCode;
using voxtrav::input::BodyShape;
using voxtrav::input::CollisionBody;
using voxtrav::input::RobotModel;
using voxtrav::input::SelfFilter;
using voxtrav::input::SelfFilterBodySet;

const std::string kFixture = VOXTRAV_TEST_ROBOT_URDF;
const std::string kAnymal = VOXTRAV_ANYMAL_URDF;

// URDF rpy: fixed axes x, y, z, i.e. R = Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Isometry3d Origin(double x, double y, double z, double roll, double pitch, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

::testing::AssertionResult Near(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                double tol = 1e-9) {
  const double d = (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "differ by " << d << "\n" << a.matrix() << "\nvs\n"
                                       << b.matrix();
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = voxtrav::test::TempPath(name);
  std::ofstream(path) << text;
  return path;
}

TEST(RobotModelTest, ComposesFixedJointsWithRotations) {
  RobotModel m;
  const voxtrav::Status s = m.Load(kFixture, "base");
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(m.link_count(), 8u);
  Eigen::Isometry3d T;
  ASSERT_TRUE(m.TBaseLink("base", &T).ok());
  EXPECT_TRUE(Near(T, Eigen::Isometry3d::Identity()));
  ASSERT_TRUE(m.TBaseLink("mast", &T).ok());
  EXPECT_TRUE(Near(T, Origin(0.2, 0, 0.15, 0, 0, M_PI / 2)));
  // Two fixed joints: base -> mast -> lidar. By hand: the lidar origin is
  // (0.2, 0, 0.15) + Rz(90 deg) * (0, 0.05, 0.3) = (0.15, 0, 0.45).
  ASSERT_TRUE(m.TBaseLink("lidar", &T).ok());
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(0.15, 0.0, 0.45)).norm(), 0.0, 1e-12);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_NEAR((T.linear() - R).cwiseAbs().maxCoeff(), 0.0, 1e-12) << T.linear() << "\nvs\n" << R;
}

TEST(RobotModelTest, AncestorIsTheInverseAndSiblingBranchesGoThroughTheCommonAncestor) {
  RobotModel m;
  ASSERT_TRUE(m.Load(kFixture, "base").ok());
  Eigen::Isometry3d T;
  // footprint is base's parent: T_base_footprint = T_footprint_base^-1.
  ASSERT_TRUE(m.TBaseLink("footprint", &T).ok());
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(0, 0, -0.5)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(Near(T, Origin(0, 0, -0.5, 0, 0, -0.3)));
  // gps hangs from footprint: T_base_gps = T_base_footprint * T_footprint_gps.
  ASSERT_TRUE(m.TBaseLink("gps", &T).ok());
  const Eigen::Vector3d p = Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitZ()) *
                                Eigen::Vector3d(-0.2, 0.1, 0.9) +
                            Eigen::Vector3d(0, 0, -0.5);
  EXPECT_TRUE(Near(T, Origin(p.x(), p.y(), p.z(), 0, 0, -0.8)));
  // From another base frame the same links compose the other way round.
  RobotModel from_lidar;
  ASSERT_TRUE(from_lidar.Load(kFixture, "lidar").ok());
  Eigen::Isometry3d T_lidar_base, T_base_lidar;
  ASSERT_TRUE(from_lidar.TBaseLink("base", &T_lidar_base).ok());
  ASSERT_TRUE(m.TBaseLink("lidar", &T_base_lidar).ok());
  EXPECT_TRUE(Near(T_lidar_base * T_base_lidar, Eigen::Isometry3d::Identity()));
}

TEST(RobotModelTest, ARevoluteJointOnTheChainIsAnErrorNamingIt) {
  RobotModel m;
  ASSERT_TRUE(m.Load(kFixture, "base").ok());
  Eigen::Isometry3d T;
  for (const char* link : {"thigh", "knee_cam"}) {
    const voxtrav::Status s = m.TBaseLink(link, &T);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << link;
    EXPECT_NE(std::string(s.message()).find("joint 'hip'"), std::string::npos) << s.message();
    EXPECT_NE(std::string(s.message()).find("revolute"), std::string::npos) << s.message();
    EXPECT_NE(std::string(s.message()).find(link), std::string::npos) << s.message();
  }
  // With the thigh as base, base itself hangs from the revolute joint.
  RobotModel from_thigh;
  ASSERT_TRUE(from_thigh.Load(kFixture, "knee_cam").ok());
  const voxtrav::Status s = from_thigh.TBaseLink("lidar", &T);
  EXPECT_NE(std::string(s.message()).find("joint 'hip'"), std::string::npos) << s.message();
}

TEST(RobotModelTest, MissingLinksAndFilesAndMalformedFilesAreErrorsWithTheName) {
  RobotModel m;
  ASSERT_TRUE(m.Load(kFixture, "base").ok());
  Eigen::Isometry3d T;
  voxtrav::Status s = m.TBaseLink("lidar_rear", &T);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("no link 'lidar_rear'"), std::string::npos)
      << s.message();

  s = m.Load(kFixture, "trunk");  // base frame not in the URDF
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("'trunk'"), std::string::npos) << s.message();
  EXPECT_NE(std::string(s.message()).find("test_robot.urdf"), std::string::npos) << s.message();
  EXPECT_FALSE(m.loaded());

  const std::string missing = voxtrav::test::TempPath("no_such_robot.urdf");
  s = m.Load(missing, "base");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("no_such_robot.urdf"), std::string::npos);

  const std::string truncated =
      WriteTemp("voxtrav_truncated.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n"
                                          "  <link name=\"base\">\n    <collision>\n");
  s = m.Load(truncated, "base");
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(std::string(s.message()).find("voxtrav_truncated.urdf"), std::string::npos)
      << s.message();
  EXPECT_NE(std::string(s.message()).find("cannot parse"), std::string::npos) << s.message();

  // Well-formed XML, not a valid URDF: a joint naming a link that does not exist.
  const std::string dangling = WriteTemp(
      "voxtrav_dangling.urdf",
      "<robot name=\"r\"><link name=\"base\"/><joint name=\"j\" type=\"fixed\"><parent "
      "link=\"base\"/><child link=\"ghost\"/></joint></robot>");
  s = m.Load(dangling, "base");
  EXPECT_EQ(s.code(), StatusCode::kCorrupt);
  EXPECT_NE(std::string(s.message()).find("voxtrav_dangling.urdf"), std::string::npos);

  const std::string empty = WriteTemp("voxtrav_empty.urdf", "");
  s = m.Load(empty, "base");
  EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.message();
  std::remove(truncated.c_str());
  std::remove(dangling.c_str());
  std::remove(empty.c_str());

  // LoadFromString names its source.
  s = m.LoadFromString("<robot", "base", "inline-test");
  EXPECT_NE(std::string(s.message()).find("inline-test"), std::string::npos) << s.message();
}

// A loop of joints beside the root: urdfdom accepts it (its tree walk starts at the root), Load
// must not (found by fuzz_robot_model: TBaseLink of the base frame itself then failed).
TEST(RobotModelTest, AJointCycleIsRefusedAtLoad) {
  RobotModel m;
  const voxtrav::Status s = m.LoadFromString(
      "<robot name=\"r\"><link name=\"root\"/><link name=\"base\"/><link name=\"leg\"/>"
      "<joint name=\"a\" type=\"fixed\"><parent link=\"leg\"/><child link=\"base\"/></joint>"
      "<joint name=\"b\" type=\"fixed\"><parent link=\"base\"/><child link=\"leg\"/></joint>"
      "</robot>",
      "base", "cycle-test");
  EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.message();
  EXPECT_NE(std::string(s.message()).find("cycle-test: the joints form a cycle through link"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(m.loaded());
}

// urdfdom 3.0 passes unparsable values to printf as a format: "%n" in one crashed parseURDF (found
// by fuzz_robot_model). A '%' outside comments is refused with its line; comments may hold one.
// urdfdom never sees one.
TEST(RobotModelTest, APercentSignOutsideCommentsIsRefusedBeforeUrdfdomSeesIt) {
  RobotModel m;
  voxtrav::Status s = m.LoadFromString(
      "<robot name=\"r\">\n<link name=\"base\"/>\n<link name=\"s\"/>\n"
      "<joint name=\"j\" type=\"fixed\"><parent link=\"base\"/><child link=\"s\"/>"
      "<origin xyz=\"0.2 0 0.%n\"/></joint>\n</robot>",
      "base", "percent-test");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.message();
  EXPECT_NE(std::string(s.message()).find("percent-test: line 4: '%' outside a comment"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(m.loaded());
  s = m.LoadFromString(
      "<robot name=\"r\">\n<!-- 100% rigid:\n %n %s -->\n<link name=\"base\"/>\n</robot>", "base",
      "comment-test");
  EXPECT_TRUE(s.ok()) << s.message();
  // A comment without its "-->" (fuzz_robot_model's second find: the scan used to stop at it,
  // and urdfdom still read the value after it): refused or not, it must not crash.
  s = m.LoadFromString(
      "<robot name=\"r\"><link name=\"base\"><collision>name<<!--origin xyz=\"0 0 0.1\"/>"
      "<geometry><cylinder radius=\"0.1\" length=\"0.5\"/></geometry></collision></link>"
      "<joint name=\"j\" type=\"fixed\"><parent link=\"base\"/><child link=\"s\"/>"
      "<origin xyz=\"0.2 0 0.%name\" rpy=\"0 0 1\"/></joint><link name=\"s\"/></robot>",
      "base", "unterminated-comment-test");
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(m.loaded());
}

TEST(RobotModelTest, SelfFilterBodiesAreTheFixedComponentsPrimitivesInTheBaseFrame) {
  RobotModel m;
  ASSERT_TRUE(m.Load(kFixture, "base").ok());
  SelfFilterBodySet set;
  ASSERT_TRUE(m.SelfFilterBodies(0.02, &set).ok());
  // footprint sphere, base box, mast cylinder, lidar sphere; the bumper mesh is skipped; the
  // thigh box hangs from the revolute hip.
  ASSERT_EQ(set.bodies.size(), 4u);
  EXPECT_EQ(set.meshes_skipped, 1u);
  EXPECT_NE(set.warning.find("'bumper'"), std::string::npos) << set.warning;
  int found = 0;
  for (const CollisionBody& b : set.bodies) {
    EXPECT_NE(b.link, "thigh");
    if (b.link == "base") {
      ++found;
      EXPECT_EQ(b.shape, BodyShape::kBox);
      EXPECT_TRUE(Near(b.T_base_collision, Origin(0.05, 0, 0.02, 0, 0, 0)));
      EXPECT_NEAR((b.half_size - Eigen::Vector3d(0.42, 0.22, 0.12)).norm(), 0.0, 1e-12);
    } else if (b.link == "mast") {
      ++found;
      EXPECT_EQ(b.shape, BodyShape::kCylinder);
      EXPECT_NEAR((b.T_base_collision.translation() - Eigen::Vector3d(0.2, 0, 0.3)).norm(), 0.0,
                  1e-12);
      // The cylinder axis (collision z) is base +y or -y: Rz(90) * Ry(90) * z = Rz(90) * x = y.
      EXPECT_NEAR((b.T_base_collision.linear().col(2) - Eigen::Vector3d::UnitY()).norm(), 0.0,
                  1e-12);
      EXPECT_NEAR(b.half_size.x(), 0.05, 1e-12);
      EXPECT_NEAR(b.half_size.z(), 0.17, 1e-12);
    } else if (b.link == "footprint") {
      ++found;
      EXPECT_EQ(b.shape, BodyShape::kSphere);
      EXPECT_NEAR((b.T_base_collision.translation() - Eigen::Vector3d(0, 0, -0.45)).norm(), 0.0,
                  1e-12);
      EXPECT_NEAR(b.half_size.x(), 0.12, 1e-12);
    } else if (b.link == "lidar") {
      ++found;
      EXPECT_EQ(b.shape, BodyShape::kSphere);
      EXPECT_NEAR(b.half_size.x(), 0.07, 1e-12);
    }
  }
  EXPECT_EQ(found, 4);
  EXPECT_EQ(m.SelfFilterBodies(-0.1, &set).code(), StatusCode::kInvalidArgument);
}

TEST(RobotModelTest, AnymalC) {
  RobotModel m;
  const voxtrav::Status s = m.Load(kAnymal, "base");
  ASSERT_TRUE(s.ok()) << s.message();
  SelfFilterBodySet set;
  ASSERT_TRUE(m.SelfFilterBodies(0.03, &set).ok());
  // Only the trunk cylinder is rigidly attached to base; every other collision body is on a leg.
  ASSERT_EQ(set.bodies.size(), 1u);
  EXPECT_EQ(set.meshes_skipped, 0u);
  EXPECT_TRUE(set.warning.empty());
  EXPECT_EQ(set.bodies[0].link, "base");
  EXPECT_EQ(set.bodies[0].shape, BodyShape::kCylinder);
  EXPECT_NEAR((set.bodies[0].T_base_collision.linear().col(2) - Eigen::Vector3d::UnitX()).norm(),
              0.0, 1e-9);
  EXPECT_NEAR(set.bodies[0].half_size.x(), 0.13, 1e-12);
  EXPECT_NEAR(set.bodies[0].half_size.z(), 0.405, 1e-12);
  // The LiDAR: base -> lidar_cage (-0.364, 0, 0.0735) -> lidar (0, 0, 0.0687), yaw -90 deg.
  Eigen::Isometry3d T;
  ASSERT_TRUE(m.TBaseLink("lidar", &T).ok());
  EXPECT_TRUE(Near(T, Origin(-0.364, 0.0, 0.1422, 0, 0, -1.57079632679)));
  // A foot is on the leg's revolute joints; the one nearest the foot is named.
  const voxtrav::Status foot = m.TBaseLink("LF_FOOT", &T);
  EXPECT_NE(std::string(foot.message()).find("joint 'LF_KFE'"), std::string::npos)
      << foot.message();
}

// --- SelfFilter geometry ------------------------------------------------------------------------

CollisionBody Body(BodyShape shape, const Eigen::Isometry3d& T, const Eigen::Vector3d& half) {
  CollisionBody b;
  b.link = BodyShapeName(shape);
  b.shape = shape;
  b.T_base_collision = T;
  b.half_size = half;
  return b;
}

// Reference membership (double precision, straight from the definitions).
bool Inside(const CollisionBody& b, const Eigen::Vector3d& p_base) {
  const Eigen::Vector3d l = b.T_base_collision.inverse() * p_base;
  switch (b.shape) {
    case BodyShape::kBox:
      return (l.cwiseAbs() - b.half_size).maxCoeff() <= 0.0;
    case BodyShape::kCylinder:
      return std::hypot(l.x(), l.y()) <= b.half_size.x() && std::fabs(l.z()) <= b.half_size.z();
    case BodyShape::kSphere:
      return l.norm() <= b.half_size.x();
  }
  return false;
}

// Signed distance-like margin: how far inside (> 0) or outside (< 0) the nearest face is.
double Margin(const CollisionBody& b, const Eigen::Vector3d& p_base) {
  const Eigen::Vector3d l = b.T_base_collision.inverse() * p_base;
  switch (b.shape) {
    case BodyShape::kBox:
      return -(l.cwiseAbs() - b.half_size).maxCoeff();
    case BodyShape::kCylinder:
      return std::min(b.half_size.x() - std::hypot(l.x(), l.y()), b.half_size.z() - std::fabs(l.z()));
    case BodyShape::kSphere:
      return b.half_size.x() - l.norm();
  }
  return 0.0;
}

TEST(SelfFilterTest, PointsJustInsideAndOutsideEachBodyType) {
  // From the fixture: the padding (2 cm) is part of the bodies.
  RobotModel m;
  ASSERT_TRUE(m.Load(kFixture, "base").ok());
  SelfFilterBodySet set;
  ASSERT_TRUE(m.SelfFilterBodies(0.02, &set).ok());
  SelfFilter f;
  ASSERT_TRUE(f.Plan(set.bodies).ok());
  ASSERT_EQ(f.size(), 4u);
  constexpr float e = 2e-3f;  // 2 mm either side of the padded surface
  auto in = [&f](float x, float y, float z) { return f.Contains(Eigen::Vector3f(x, y, z)); };
  // base box: centre (0.05, 0, 0.02), half (0.4, 0.2, 0.1) + 0.02.
  EXPECT_TRUE(in(0.05f, 0.0f, 0.02f));
  EXPECT_TRUE(in(0.47f - e, 0.0f, 0.0f));
  EXPECT_FALSE(in(0.47f + e, 0.0f, 0.0f));
  EXPECT_TRUE(in(-0.37f + e, 0.1f, 0.0f));
  EXPECT_FALSE(in(-0.37f - e, 0.1f, 0.0f));
  EXPECT_TRUE(in(0.0f, -0.22f + e, 0.1f));
  EXPECT_FALSE(in(0.0f, -0.22f - e, 0.1f));
  EXPECT_TRUE(in(0.3f, 0.1f, -0.1f + e));  // bottom face at z = 0.02 - 0.12
  EXPECT_FALSE(in(0.3f, 0.1f, -0.1f - e));
  EXPECT_TRUE(in(0.46f, 0.21f, 0.13f)) << "near the padded corner";
  EXPECT_FALSE(in(0.46f, 0.21f, 0.15f)) << "inside the x and y slabs, above the top face";
  // mast cylinder: centre (0.2, 0, 0.3), axis base y, radius 0.03 + 0.02, half length 0.15 + 0.02.
  EXPECT_TRUE(in(0.2f, 0.0f, 0.3f + 0.05f - e));
  EXPECT_FALSE(in(0.2f, 0.0f, 0.3f + 0.05f + e));
  const float d = 0.05f / std::sqrt(2.0f);  // diagonal of the cross-section: rounds, not square
  EXPECT_TRUE(in(0.2f + d - e, 0.1f, 0.3f + d - e));
  EXPECT_FALSE(in(0.2f + d + e, 0.1f, 0.3f + d + e));
  EXPECT_FALSE(in(0.2f + 0.045f, 0.1f, 0.3f + 0.045f)) << "inside the square, outside the disc";
  EXPECT_TRUE(in(0.2f, 0.17f - e, 0.3f));
  EXPECT_FALSE(in(0.2f, 0.17f + e, 0.3f));
  EXPECT_TRUE(in(0.2f, -0.17f + e, 0.32f));
  EXPECT_FALSE(in(0.2f, -0.17f - e, 0.32f));
  // footprint sphere: centre (0, 0, -0.45), radius 0.1 + 0.02.
  EXPECT_TRUE(in(0.0f, 0.0f, -0.45f - 0.12f + e));
  EXPECT_FALSE(in(0.0f, 0.0f, -0.45f - 0.12f - e));
  const float s = 0.12f / std::sqrt(3.0f);
  EXPECT_TRUE(in(s - e, s - e, -0.45f + s - e));
  EXPECT_FALSE(in(s + e, s + e, -0.45f + s + e));
  // far away and between bodies
  EXPECT_FALSE(in(3.0f, 0.0f, -0.5f));
  EXPECT_FALSE(in(0.0f, 0.0f, -0.3f));  // between the box (-0.1) and the sphere (-0.33)
}

TEST(SelfFilterTest, AgreesWithTheReferenceOnRandomPointsAroundRotatedBodies) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<CollisionBody> bodies;
  for (int i = 0; i < 12; ++i) {
    const Eigen::Isometry3d T = Origin(u(rng), u(rng), u(rng), 3 * u(rng), 3 * u(rng), 3 * u(rng));
    const Eigen::Vector3d h(0.05 + 0.2 * std::fabs(u(rng)), 0.05 + 0.2 * std::fabs(u(rng)),
                            0.05 + 0.2 * std::fabs(u(rng)));
    const BodyShape shape = static_cast<BodyShape>(i % 3);
    bodies.push_back(Body(shape, T,
                          shape == BodyShape::kBox        ? h
                          : shape == BodyShape::kCylinder ? Eigen::Vector3d(h.x(), 0, h.z())
                                                          : Eigen::Vector3d(h.x(), 0, 0)));
  }
  SelfFilter f;
  ASSERT_TRUE(f.Plan(bodies).ok());
  int inside = 0, checked = 0;
  for (int k = 0; k < 200000; ++k) {
    const Eigen::Vector3d p(1.5 * u(rng), 1.5 * u(rng), 1.5 * u(rng));
    bool ref = false, near_surface = false;
    for (const CollisionBody& b : bodies) {
      ref = ref || Inside(b, p);
      near_surface = near_surface || std::fabs(Margin(b, p)) < 1e-5;
    }
    if (near_surface) continue;  // float32 may decide either way within rounding
    ++checked;
    inside += ref;
    ASSERT_EQ(f.Contains(p.cast<float>()), ref) << "point " << p.transpose();
  }
  EXPECT_GT(inside, 1000);
  EXPECT_GT(checked, 190000);
}

TEST(SelfFilterTest, EmptyAndInvalidSets) {
  SelfFilter f;
  ASSERT_TRUE(f.Plan({}).ok());
  EXPECT_TRUE(f.empty());
  EXPECT_FALSE(f.Contains(Eigen::Vector3f::Zero()));
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = NAN;
  EXPECT_EQ(f.Plan({Body(BodyShape::kSphere, bad, Eigen::Vector3d(0.1, 0, 0))}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(f.Plan({Body(BodyShape::kBox, Eigen::Isometry3d::Identity(),
                         Eigen::Vector3d(0.1, -0.1, 0.1))})
                .code(),
            StatusCode::kInvalidArgument);
  EXPECT_TRUE(f.empty());
}

// ~10 bodies like a trunk with its attachments; the cost of Contains per point, for LiDAR-like
// points (mostly far from the robot) and for the worst case (every point near the robot, mostly
// inside the bodies' common bounding box).
TEST(SelfFilterTest, ContainsIsCheapAndDoesNotAllocate) {
  std::vector<CollisionBody> bodies;
  bodies.push_back(Body(BodyShape::kBox, Origin(0, 0, 0, 0, 0, 0), Eigen::Vector3d(0.43, 0.2, 0.13)));
  bodies.push_back(Body(BodyShape::kCylinder, Origin(0, 0, 0, 0, M_PI / 2, 0), Eigen::Vector3d(0.13, 0, 0.4)));
  for (int i = 0; i < 4; ++i) {
    const double sx = (i & 1) ? 1 : -1, sy = (i & 2) ? 1 : -1;
    bodies.push_back(Body(BodyShape::kSphere, Origin(0.3 * sx, 0.1 * sy, 0, 0, 0, 0),
                          Eigen::Vector3d(0.08, 0, 0)));
    bodies.push_back(Body(BodyShape::kBox, Origin(0.42 * sx, 0.05 * sy, 0.1, 0.2, 0.3, 0.5),
                          Eigen::Vector3d(0.05, 0.05, 0.03)));
  }
  ASSERT_EQ(bodies.size(), 10u);
  SelfFilter f;
  ASSERT_TRUE(f.Plan(bodies).ok());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> far(-8.0f, 8.0f), near(-0.55f, 0.55f);
  constexpr int kN = 1 << 20;
  std::vector<Eigen::Vector3f> lidar(kN), worst(kN);
  for (int i = 0; i < kN; ++i) {
    lidar[static_cast<std::size_t>(i)] = Eigen::Vector3f(far(rng), far(rng), 0.25f * far(rng));
    worst[static_cast<std::size_t>(i)] = Eigen::Vector3f(near(rng), near(rng), 0.3f * near(rng));
  }
  auto run = [&f](const std::vector<Eigen::Vector3f>& pts, std::size_t* hits) {
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t h = 0;
    for (const Eigen::Vector3f& p : pts) h += f.Contains(p) ? 1 : 0;
    const auto t1 = std::chrono::steady_clock::now();
    *hits = h;
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(pts.size());
  };
  std::size_t hits_lidar = 0, hits_worst = 0;
  double ns_lidar = 0, ns_worst = 0;
  std::uint64_t allocations = 0;
  {
    voxtrav::test::AllocScope scope;
    ns_lidar = run(lidar, &hits_lidar);
    ns_worst = run(worst, &hits_worst);
    allocations = scope.allocations();
  }
  std::printf("SelfFilter::Contains, 10 bodies: %.1f ns/point (LiDAR-like, %zu hits), %.1f ns/point "
              "(near the robot, %zu hits)\n",
              ns_lidar, hits_lidar, ns_worst, hits_worst);
  RecordProperty("ns_per_point_lidar", std::to_string(ns_lidar));
  RecordProperty("ns_per_point_worst", std::to_string(ns_worst));
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(hits_worst, static_cast<std::size_t>(kN / 8));
  // Generous bounds (shared cores, assertion builds): the goal is a few dozen ns.
  EXPECT_LT(ns_lidar, 100.0);
  EXPECT_LT(ns_worst, 400.0);
}

}  // namespace

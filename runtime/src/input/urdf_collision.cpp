#include "voxtrav/runtime/input/urdf_collision.hpp"

#include <urdf_model/link.h>
#include <urdf_model/pose.h>

#include <cmath>

namespace voxtrav::input {

bool UrdfPoseToIsometry(const urdf::Pose& p, Eigen::Isometry3d* T) noexcept {
  const Eigen::Vector3d t(p.position.x, p.position.y, p.position.z);
  Eigen::Quaterniond q(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  const double n = q.norm();
  if (!t.allFinite() || !std::isfinite(n) || n < 1e-9) return false;
  q.coeffs() /= n;
  *T = Eigen::Isometry3d::Identity();
  T->linear() = q.toRotationMatrix();
  T->translation() = t;
  return true;
}

Status ReadUrdfCollisions(const urdf::Link& link, const std::string& source,
                          std::vector<UrdfCollision>* out) {
  std::vector<urdf::CollisionSharedPtr> collisions = link.collision_array;
  if (collisions.empty() && link.collision) collisions.push_back(link.collision);
  for (const urdf::CollisionSharedPtr& c : collisions) {
    if (!c || !c->geometry) continue;
    UrdfCollision g;
    if (!UrdfPoseToIsometry(c->origin, &g.T_link_collision)) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "urdf {}: link '{}': non-finite collision origin", source, link.name);
    }
    switch (c->geometry->type) {
      case urdf::Geometry::BOX: {
        const auto* b = static_cast<const urdf::Box*>(c->geometry.get());
        g.kind = UrdfCollision::Kind::kBox;
        g.size = Eigen::Vector3d(b->dim.x, b->dim.y, b->dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto* b = static_cast<const urdf::Cylinder*>(c->geometry.get());
        g.kind = UrdfCollision::Kind::kCylinder;
        g.size = Eigen::Vector3d(b->radius, b->length, 0.0);
        break;
      }
      case urdf::Geometry::SPHERE: {
        const auto* b = static_cast<const urdf::Sphere*>(c->geometry.get());
        g.kind = UrdfCollision::Kind::kSphere;
        g.size = Eigen::Vector3d(b->radius, 0.0, 0.0);
        break;
      }
      case urdf::Geometry::MESH:
        g.kind = UrdfCollision::Kind::kMesh;
        break;
    }
    out->push_back(g);
  }
  return Status::Ok();
}

}  // namespace voxtrav::input

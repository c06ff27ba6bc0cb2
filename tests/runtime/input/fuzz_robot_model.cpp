// libFuzzer target for RobotModel::LoadFromString (urdfdom's urdf::parseURDF plus our link and
// joint tables) and what is built from a loaded model: TBaseLink for every link, the self-filter
// bodies and a planned SelfFilter. URDF files are configuration (read at start-up), but a broken
// file must give a Status, never a crash. Properties checked beyond "no crash" (AddressSanitizer):
//   - every TBaseLink that succeeds is finite and a rigid transform (orthonormal, det +1);
//     TBaseLink(base) is the identity;
//   - every self-filter body has a finite pose and non-negative sizes, Plan accepts the set, and
//     each body contains its own centre.
// Input: the URDF text; the base frame is "base" (the seeds in corpus/robot_model use it).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "voxtrav/runtime/input/robot_model.hpp"

namespace {

bool Rigid(const Eigen::Isometry3d& T) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 &&
         std::fabs(R.determinant() - 1.0) < 1e-6;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  voxtrav::input::RobotModel model;
  if (!model.LoadFromString(xml, "base", "fuzz").ok()) {
    if (model.loaded()) std::abort();  // a failed load leaves no model behind
    return 0;
  }
  Eigen::Isometry3d T;
  if (!model.TBaseLink("base", &T).ok() || !T.isApprox(Eigen::Isometry3d::Identity())) {
    std::abort();
  }
  for (std::size_t i = 0; i < model.link_count(); ++i) {
    if (model.TBaseLink(model.link_name(i), &T).ok() && !Rigid(T)) std::abort();
  }
  voxtrav::input::SelfFilterBodySet set;
  if (!model.SelfFilterBodies(0.03, &set).ok()) return 0;  // e.g. a negative size, named
  for (const voxtrav::input::CollisionBody& b : set.bodies) {
    if (!Rigid(b.T_base_collision) || !b.half_size.allFinite() || (b.half_size.array() < 0).any()) {
      std::abort();
    }
  }
  voxtrav::input::SelfFilter filter;
  if (!filter.Plan(set.bodies).ok() || filter.size() != set.bodies.size()) std::abort();
  for (const voxtrav::input::CollisionBody& b : set.bodies) {
    const Eigen::Vector3f c = b.T_base_collision.translation().cast<float>();
    // Huge coordinates lose the body to float rounding; only check representable robots.
    if (c.cwiseAbs().maxCoeff() < 1e3f && b.half_size.maxCoeff() < 1e3 && !filter.Contains(c)) {
      std::abort();
    }
  }
  return 0;
}

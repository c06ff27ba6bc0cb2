#include "voxtrav/runtime/input/robot_model.hpp"

#include <console_bridge/console.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <exception>
#include <iterator>
#include <limits>
#include <new>
#include <sstream>

namespace voxtrav::input {
namespace {

// Captures urdfdom's error messages (console_bridge) for the Status while a parse runs, instead of
// printing them; restores the previous handler on destruction.
class CaptureConsole final : public console_bridge::OutputHandler {
 public:
  CaptureConsole() { console_bridge::useOutputHandler(this); }
  ~CaptureConsole() override { console_bridge::restorePreviousOutputHandler(); }
  CaptureConsole(const CaptureConsole&) = delete;
  CaptureConsole& operator=(const CaptureConsole&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error_.empty()) {
      first_error_ = text;
    }
  }
  const std::string& first_error() const noexcept { return first_error_; }

 private:
  std::string first_error_;
};

bool FiniteNonNegative(double v) { return std::isfinite(v) && v >= 0.0; }

}  // namespace

const char* BodyShapeName(BodyShape shape) noexcept {
  switch (shape) {
    case BodyShape::kBox: return "box";
    case BodyShape::kCylinder: return "cylinder";
    case BodyShape::kSphere: return "sphere";
  }
  return "unknown";
}

const char* RobotModel::JointKindName(JointKind k) noexcept {
  switch (k) {
    case JointKind::kFixed: return "fixed";
    case JointKind::kRevolute: return "revolute";
    case JointKind::kContinuous: return "continuous";
    case JointKind::kPrismatic: return "prismatic";
    case JointKind::kFloating: return "floating";
    case JointKind::kPlanar: return "planar";
    case JointKind::kUnknown: return "unknown";
  }
  return "unknown";
}

Status RobotModel::Load(const std::string& urdf_path, const std::string& base_frame,
                        const std::vector<std::string>& base_aliases) {
  std::string xml;
  {
    std::ifstream in(urdf_path, std::ios::binary);
    if (!in) return Status::Error(StatusCode::kNotFound, "urdf {}: cannot open it", urdf_path);
    std::ostringstream text;
    if (in.peek() != std::char_traits<char>::eof()) text << in.rdbuf();  // empty: parse error
    if (in.bad() || text.bad()) {
      return Status::Error(StatusCode::kIoError, "urdf {}: cannot read it", urdf_path);
    }
    xml = text.str();
  }
  return LoadFromString(xml, base_frame, urdf_path, base_aliases);
}

Status RobotModel::LoadFromString(const std::string& urdf_xml, const std::string& base_frame,
                                  const std::string& source,
                                  const std::vector<std::string>& base_aliases) {
  links_.clear();
  index_.clear();
  base_ = -1;
  source_ = source;
  base_frame_ = base_frame;

  // Debian 12's urdfdom 3.0 hands the text of a value it cannot parse to console_bridge as a
  // printf format, so a value such as "0.%n" makes parseURDF crash (found by fuzz_robot_model).
  // So urdfdom never sees a '%': one outside an XML comment is refused, one inside a comment
  // (which cannot change the model) becomes a space in the copy that is parsed. A comment without
  // its "-->" runs to the end of the text: urdfdom's reading of such a document may differ from
  // this scan's, but no '%' is left for it to read either way (fuzz_robot_model found a value
  // after an unterminated comment that the scan had skipped).
  std::string text = urdf_xml;
  for (std::size_t pos = text.find_first_of("<%"); pos != std::string::npos;
       pos = text.find_first_of("<%", pos)) {
    if (text[pos] == '%') {
      const auto line =
          1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n');
      return Status::Error(StatusCode::kInvalidArgument,
                           "urdf {}: line {}: '%' outside a comment is not accepted (urdfdom "
                           "would read it as a printf format in its error messages)",
                           source, line);
    }
    if (text.compare(pos, 4, "<!--") != 0) {
      ++pos;
      continue;
    }
    const std::size_t end = std::min(text.find("-->", pos + 4), text.size());
    std::replace(text.begin() + static_cast<std::ptrdiff_t>(pos),
                 text.begin() + static_cast<std::ptrdiff_t>(end), '%', ' ');
    pos = end;
  }

  urdf::ModelInterfaceSharedPtr model;
  std::string reason;
  try {
    CaptureConsole capture;
    model = urdf::parseURDF(text);
    reason = capture.first_error();
  } catch (const std::exception& e) {
    model.reset();
    reason = e.what();
  }
  if (!model) {
    if (reason.empty()) reason = "not a valid URDF";
    return Status::Error(StatusCode::kCorrupt, "urdf {}: urdfdom cannot parse it: {}", source,
                         reason);
  }

  Status err;
  try {
    links_.reserve(model->links_.size());
    for (const auto& [name, link] : model->links_) {
      if (!link) continue;
      index_.emplace(name, static_cast<int>(links_.size()));
      Link l;
      l.name = name;
      err = ReadUrdfCollisions(*link, source, &l.collisions);
      if (!err.ok()) break;
      links_.push_back(std::move(l));
    }
    for (const auto& [name, joint] : model->joints_) {
      if (!err.ok()) break;
      if (!joint) continue;
      const auto child = index_.find(joint->child_link_name);
      const auto parent = index_.find(joint->parent_link_name);
      if (child == index_.end() || parent == index_.end()) {
        err = Status::Error(StatusCode::kCorrupt, "urdf {}: joint '{}' names a missing link",
                            source, name);
        break;
      }
      Link& l = links_[static_cast<std::size_t>(child->second)];
      if (l.parent >= 0) {
        err = Status::Error(StatusCode::kCorrupt, "urdf {}: link '{}' has two parent joints",
                            source, l.name);
        break;
      }
      l.parent = parent->second;
      l.joint = name;
      switch (joint->type) {
        case urdf::Joint::FIXED: l.joint_kind = JointKind::kFixed; break;
        case urdf::Joint::REVOLUTE: l.joint_kind = JointKind::kRevolute; break;
        case urdf::Joint::CONTINUOUS: l.joint_kind = JointKind::kContinuous; break;
        case urdf::Joint::PRISMATIC: l.joint_kind = JointKind::kPrismatic; break;
        case urdf::Joint::FLOATING: l.joint_kind = JointKind::kFloating; break;
        case urdf::Joint::PLANAR: l.joint_kind = JointKind::kPlanar; break;
        default: l.joint_kind = JointKind::kUnknown; break;
      }
      l.axis = Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
      if (!UrdfPoseToIsometry(joint->parent_to_joint_origin_transform, &l.T_parent_link)) {
        err = Status::Error(StatusCode::kInvalidArgument, "urdf {}: joint '{}': non-finite origin",
                            source, name);
        break;
      }
    }
  } catch (const std::bad_alloc&) {
    err = Status::Error(StatusCode::kUnavailable, "urdf {}: out of memory", source);
  }
  // urdfdom accepts a loop of joints that does not reach the root (its tree walk starts at the
  // root and never visits it): every link's parent chain must end.
  for (std::size_t i = 0; err.ok() && i < links_.size(); ++i) {
    if (ChainToRoot(static_cast<int>(i)).size() > links_.size()) {
      err = Status::Error(StatusCode::kCorrupt, "urdf {}: the joints form a cycle through link '{}'",
                          source, links_[i].name);
    }
  }
  if (err.ok()) {
    auto b = index_.find(base_frame);
    for (std::size_t i = 0; b == index_.end() && i < base_aliases.size(); ++i) {
      b = index_.find(base_aliases[i]);
    }
    if (b == index_.end()) {
      std::string aliases;
      for (const std::string& a : base_aliases) aliases += (aliases.empty() ? "" : "', '") + a;
      err = aliases.empty()
                ? Status::Error(StatusCode::kNotFound, "urdf {}: no link '{}' (the base frame)",
                                source, base_frame)
                : Status::Error(StatusCode::kNotFound,
                                "urdf {}: no link '{}' (the base frame) nor '{}' (its aliases)",
                                source, base_frame, aliases);
    } else {
      base_ = b->second;
      base_frame_ = b->first;
    }
  }
  if (!err.ok()) {
    links_.clear();
    index_.clear();
    base_ = -1;
  }
  return err;
}

std::vector<int> RobotModel::ChainToRoot(int index) const {
  std::vector<int> chain;
  // A tree has no chain longer than the link count; the bound also stops a (rejected) cycle.
  for (int i = index; i >= 0 && chain.size() <= links_.size();
       i = links_[static_cast<std::size_t>(i)].parent) {
    chain.push_back(i);
  }
  return chain;
}

Status RobotModel::TBaseLink(const std::string& link, Eigen::Isometry3d* T_base_link) const {
  if (!loaded()) {
    return Status::Error(StatusCode::kInternal, "robot model: TBaseLink before Load");
  }
  const auto it = index_.find(link);
  if (it == index_.end()) {
    return Status::Error(StatusCode::kNotFound, "urdf {}: no link '{}'", source_, link);
  }
  const std::vector<int> up_link = ChainToRoot(it->second);
  const std::vector<int> up_base = ChainToRoot(base_);
  if (up_link.size() > links_.size() || up_base.size() > links_.size()) {
    return Status::Error(StatusCode::kCorrupt, "urdf {}: the joints form a cycle", source_);
  }
  // The lowest common ancestor: walk both chains from the root while they agree.
  auto a = up_link.rbegin();
  auto b = up_base.rbegin();
  if (*a != *b) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "urdf {}: link '{}' is not connected to '{}'", source_, link, base_frame_);
  }
  while (std::next(a) != up_link.rend() && std::next(b) != up_base.rend() &&
         *std::next(a) == *std::next(b)) {
    ++a;
    ++b;
  }
  const int lca = *a;
  // T_lca_x for x = link and x = base, each checked to be fixed joints only.
  auto compose = [this, lca](const std::vector<int>& chain, Eigen::Isometry3d* T_lca_x,
                             const std::string& what) -> Status {
    *T_lca_x = Eigen::Isometry3d::Identity();
    for (int i : chain) {  // from x upwards
      if (i == lca) break;
      const Link& l = links_[static_cast<std::size_t>(i)];
      if (l.joint_kind != JointKind::kFixed) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "urdf {}: joint '{}' ({}) between link '{}' and '{}' is not fixed: "
                             "only rigidly attached links can be used",
                             source_, l.joint, JointKindName(l.joint_kind), what, base_frame_);
      }
      *T_lca_x = l.T_parent_link * *T_lca_x;
    }
    return Status::Ok();
  };
  Eigen::Isometry3d T_lca_link, T_lca_base;
  VOXTRAV_RETURN_IF_ERROR(compose(up_link, &T_lca_link, link));
  VOXTRAV_RETURN_IF_ERROR(compose(up_base, &T_lca_base, link));
  *T_base_link = T_lca_base.inverse() * T_lca_link;
  return Status::Ok();
}

std::vector<char> RobotModel::FixedComponent() const {
  // Flood over fixed joints in both directions from base.
  const std::size_t n = links_.size();
  std::vector<char> in_component(n, 0);
  in_component[static_cast<std::size_t>(base_)] = 1;
  for (bool grew = true; grew;) {
    grew = false;
    for (std::size_t i = 0; i < n; ++i) {
      const Link& l = links_[i];
      if (l.parent < 0 || l.joint_kind != JointKind::kFixed) continue;
      char& p = in_component[static_cast<std::size_t>(l.parent)];
      if (in_component[i] != p) {
        in_component[i] = p = 1;
        grew = true;
      }
    }
  }
  return in_component;
}

Status RobotModel::PaddedBody(const UrdfCollision& g, const std::string& link, double padding_m,
                              BodyShape* shape, Eigen::Vector3d* half_size) const {
  if (!g.size.allFinite() || (g.size.array() < 0.0).any()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "urdf {}: link '{}': collision size must be finite and >= 0", source_,
                         link);
  }
  switch (g.kind) {
    case UrdfCollision::Kind::kBox:
      *shape = BodyShape::kBox;
      *half_size = 0.5 * g.size + Eigen::Vector3d::Constant(padding_m);
      break;
    case UrdfCollision::Kind::kCylinder:
      *shape = BodyShape::kCylinder;
      *half_size = Eigen::Vector3d(g.size.x() + padding_m, 0.0, 0.5 * g.size.y() + padding_m);
      break;
    case UrdfCollision::Kind::kSphere:
    case UrdfCollision::Kind::kMesh:
      *shape = BodyShape::kSphere;
      *half_size = Eigen::Vector3d(g.size.x() + padding_m, 0.0, 0.0);
      break;
  }
  return Status::Ok();
}

namespace {

// Appends 'name' to a "'a', 'b'" list unless it is there.
void NameOnce(const std::string& name, std::string* list) {
  if (list->find("'" + name + "'") == std::string::npos) {
    *list += (list->empty() ? "'" : ", '") + name + "'";
  }
}

}  // namespace

Status RobotModel::SelfFilterBodies(double padding_m, SelfFilterBodySet* out) const {
  if (!loaded()) {
    return Status::Error(StatusCode::kInternal, "robot model: SelfFilterBodies before Load");
  }
  if (!FiniteNonNegative(padding_m)) {
    return Status::Error(StatusCode::kInvalidArgument, "self filter: padding must be >= 0, got {}",
                         padding_m);
  }
  out->bodies.clear();
  out->meshes_skipped = 0;
  out->warning.clear();
  const std::vector<char> in_component = FixedComponent();
  std::string mesh_links;
  for (std::size_t i = 0; i < links_.size(); ++i) {
    if (!in_component[i]) continue;
    const Link& l = links_[i];
    if (l.collisions.empty()) continue;
    Eigen::Isometry3d T_base_link;
    VOXTRAV_RETURN_IF_ERROR(TBaseLink(l.name, &T_base_link));
    for (const UrdfCollision& g : l.collisions) {
      if (g.kind == UrdfCollision::Kind::kMesh) {
        ++out->meshes_skipped;
        NameOnce(l.name, &mesh_links);
        continue;
      }
      CollisionBody b;
      b.link = l.name;
      b.T_base_collision = T_base_link * g.T_link_collision;
      VOXTRAV_RETURN_IF_ERROR(PaddedBody(g, l.name, padding_m, &b.shape, &b.half_size));
      out->bodies.push_back(std::move(b));
    }
  }
  if (out->meshes_skipped > 0) {
    out->warning = "urdf " + source_ + ": " + std::to_string(out->meshes_skipped) +
                   " mesh collision bodies skipped (links " + mesh_links +
                   "): the self filter does not cover them";
  }
  return Status::Ok();
}

Status RobotModel::MovingTree(double padding_m, KinematicTree* out) const {
  if (!loaded()) {
    return Status::Error(StatusCode::kInternal, "robot model: MovingTree before Load");
  }
  if (!FiniteNonNegative(padding_m)) {
    return Status::Error(StatusCode::kInvalidArgument, "self filter: padding must be >= 0, got {}",
                         padding_m);
  }
  *out = KinematicTree{};
  const std::size_t n = links_.size();
  std::vector<std::vector<int>> children(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (links_[i].parent >= 0) children[static_cast<std::size_t>(links_[i].parent)].push_back(static_cast<int>(i));
  }
  const std::vector<char> in_component = FixedComponent();
  // Breadth first from the component: (link, its frame: a joint index or -1 for base, T_frame_link).
  struct Item {
    int link;
    int frame;
    Eigen::Isometry3d T_frame_link;
  };
  std::vector<Item, Eigen::aligned_allocator<Item>> queue;
  for (std::size_t i = 0; i < n; ++i) {
    if (!in_component[i]) continue;
    Item it{static_cast<int>(i), -1, Eigen::Isometry3d::Identity()};
    VOXTRAV_RETURN_IF_ERROR(TBaseLink(links_[i].name, &it.T_frame_link));
    queue.push_back(it);
  }
  std::string mesh_links, unsupported;
  for (std::size_t head = 0; head < queue.size(); ++head) {  // bounded: each link enters once
    const Item item = queue[head];
    const Link& l = links_[static_cast<std::size_t>(item.link)];
    if (item.frame >= 0 && !l.collisions.empty()) {
      const int li = static_cast<int>(out->links_.size());
      out->links_.push_back(MovingLink{l.name, item.frame, item.T_frame_link});
      for (const UrdfCollision& g : l.collisions) {
        if (g.kind == UrdfCollision::Kind::kMesh) {
          ++out->meshes_skipped_;
          NameOnce(l.name, &mesh_links);
          continue;
        }
        MovingBody b;
        b.link = li;
        b.frame = item.frame;
        b.T_frame_collision = item.T_frame_link * g.T_link_collision;
        VOXTRAV_RETURN_IF_ERROR(PaddedBody(g, l.name, padding_m, &b.shape, &b.half_size));
        out->bodies_.push_back(b);
      }
    }
    for (const int c : children[static_cast<std::size_t>(item.link)]) {
      if (in_component[static_cast<std::size_t>(c)]) continue;
      const Link& cl = links_[static_cast<std::size_t>(c)];
      const Eigen::Isometry3d T_frame_origin = item.T_frame_link * cl.T_parent_link;
      if (cl.joint_kind == JointKind::kFixed) {
        queue.push_back(Item{c, item.frame, T_frame_origin});
        continue;
      }
      KinematicJoint j;
      switch (cl.joint_kind) {
        case JointKind::kRevolute: j.type = JointType::kRevolute; break;
        case JointKind::kContinuous: j.type = JointType::kContinuous; break;
        case JointKind::kPrismatic: j.type = JointType::kPrismatic; break;
        default:
          NameOnce(cl.joint, &unsupported);  // floating, planar, unknown: its subtree is skipped
          continue;
      }
      const double norm = cl.axis.norm();
      if (!std::isfinite(norm) || norm < 1e-9) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "urdf {}: joint '{}' ({}): zero or non-finite axis", source_,
                             cl.joint, JointKindName(cl.joint_kind));
      }
      j.name = cl.joint;
      j.parent = item.frame;
      j.T_parent_joint = T_frame_origin;
      j.axis = cl.axis / norm;
      queue.push_back(Item{c, static_cast<int>(out->joints_.size()), Eigen::Isometry3d::Identity()});
      out->joints_.push_back(std::move(j));
    }
  }
  std::string& w = out->warning_;
  if (out->meshes_skipped_ > 0) {
    w = "urdf " + source_ + ": " + std::to_string(out->meshes_skipped_) +
        " mesh collision bodies of moving links skipped (links " + mesh_links +
        "): the self filter does not cover them";
  }
  if (!unsupported.empty()) {
    w += (w.empty() ? "urdf " + source_ + ": " : "; ") + std::string("joints ") + unsupported +
         " are floating, planar or unknown: the links below them are not self-filtered";
  }
  return Status::Ok();
}

void KinematicTree::Forward(const double* q, Eigen::Isometry3d* T_base_frame) const noexcept {
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const KinematicJoint& k = joints_[j];
    Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
    if (k.type == JointType::kPrismatic) {
      motion.translation() = k.axis * q[j];
    } else {
      motion.linear() = Eigen::AngleAxisd(q[j], k.axis).toRotationMatrix();
    }
    const Eigen::Isometry3d T_parent = k.T_parent_joint * motion;
    T_base_frame[j] = k.parent < 0 ? T_parent : T_base_frame[k.parent] * T_parent;
  }
}

Status SelfFilter::Plan(const std::vector<CollisionBody>& bodies) {
  bodies_.clear();
  lo_.setConstant(1.0f);
  hi_.setConstant(-1.0f);
  try {
    bodies_.reserve(bodies.size());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "self filter: out of memory");
  }
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(kInf), hi = Eigen::Vector3f::Constant(-kInf);
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const CollisionBody& in = bodies[i];
    if (!in.T_base_collision.matrix().allFinite() || !in.half_size.allFinite() ||
        (in.half_size.array() < 0.0).any()) {
      bodies_.clear();
      return Status::Error(StatusCode::kInvalidArgument,
                           "self filter: body {} (link '{}'): non-finite pose or bad size", i,
                           in.link);
    }
    Body b;
    b.shape = in.shape == BodyShape::kBox || in.shape == BodyShape::kCylinder ? in.shape
                                                                              : BodyShape::kSphere;
    b.half = in.half_size.cast<float>();
    PoseBody(in.T_base_collision, &b, &lo, &hi);
    bodies_.push_back(b);
  }
  if (!bodies_.empty()) {
    lo_ = lo;
    hi_ = hi;
  }
  return Status::Ok();
}

void SelfFilter::Repose(const Eigen::Isometry3d* T_base_collision) noexcept {
  if (bodies_.empty()) return;
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(kInf), hi = Eigen::Vector3f::Constant(-kInf);
  for (std::size_t i = 0; i < bodies_.size(); ++i) PoseBody(T_base_collision[i], &bodies_[i], &lo, &hi);
  lo_ = lo;
  hi_ = hi;
}

void SelfFilter::PoseBody(const Eigen::Isometry3d& T_base_collision, Body* body,
                          Eigen::Vector3f* lo, Eigen::Vector3f* hi) noexcept {
  Body& b = *body;
  b.R_collision_base = T_base_collision.linear().transpose().cast<float>();
  b.c_base = T_base_collision.translation().cast<float>();
  // Extent of the body along each base axis, about c_base (for the common AABB).
  Eigen::Vector3f extent;
  switch (b.shape) {
    case BodyShape::kBox:
      b.bound_sq = b.half.squaredNorm();
      extent = T_base_collision.linear().cwiseAbs().cast<float>() * b.half;
      break;
    case BodyShape::kCylinder: {
      const float r = b.half.x(), h = b.half.z();
      b.half.y() = r * r;  // idempotent: y holds radius^2 (CollisionBody: unused)
      b.bound_sq = r * r + h * h;
      // A disc of radius r perpendicular to axis a spans r * sqrt(1 - a_k^2) along base axis k.
      const Eigen::Vector3f a = T_base_collision.linear().col(2).cast<float>();
      for (int k = 0; k < 3; ++k) {
        extent[k] = std::fabs(a[k]) * h + r * std::sqrt(std::max(0.0f, 1.0f - a[k] * a[k]));
      }
      break;
    }
    case BodyShape::kSphere:
    default:
      b.bound_sq = b.half.x() * b.half.x();
      extent = Eigen::Vector3f::Constant(b.half.x());
      break;
  }
  // Float rounding must never turn a point on the surface into "outside" of the rejects: widen
  // them by a relative epsilon (the exact test decides).
  b.bound_sq *= 1.0f + 1e-5f;
  extent += Eigen::Vector3f::Constant(1e-5f * (1.0f + std::sqrt(b.bound_sq)));
  *lo = lo->cwiseMin(b.c_base - extent);
  *hi = hi->cwiseMax(b.c_base + extent);
}

bool SelfFilter::ContainsSlow(const Eigen::Vector3f& p_base) const noexcept {
  for (const Body& b : bodies_) {
    const Eigen::Vector3f d = p_base - b.c_base;
    const float d2 = d.squaredNorm();
    if (d2 > b.bound_sq) continue;
    switch (b.shape) {
      case BodyShape::kSphere:
        if (d2 <= b.half.x() * b.half.x()) return true;
        break;
      case BodyShape::kBox: {
        const Eigen::Vector3f l = b.R_collision_base * d;
        if (std::fabs(l.x()) <= b.half.x() && std::fabs(l.y()) <= b.half.y() &&
            std::fabs(l.z()) <= b.half.z()) {
          return true;
        }
        break;
      }
      case BodyShape::kCylinder: {
        const Eigen::Vector3f l = b.R_collision_base * d;
        if (l.x() * l.x() + l.y() * l.y() <= b.half.y() && std::fabs(l.z()) <= b.half.z()) {
          return true;
        }
        break;
      }
    }
  }
  return false;
}

}  // namespace voxtrav::input

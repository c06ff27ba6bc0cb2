// RobotModel: the robot description (URDF, parsed with urdfdom) as far as the runtime needs it:
// the rigid transforms of the links attached to the base (sensor extrinsics), the collision
// bodies of those links (the fixed self filter) and the kinematic tree of the links hanging from
// them on moving joints (the moving self filter). SelfFilter: the per-point test against a set of
// bodies, which can be moved (Repose) without allocating.
//
// Frames: T_a_b maps points in frame b into frame a (translation = b's origin in a, metres).
// "base" is the link named by Load's base_frame (PipelineConfig::base_frame, frames.base).
// A URDF joint's <origin> is T_parent_child at zero joint position.
//
// Rigid attachment: only links connected to the base by FIXED joints have a transform that does
// not depend on joint states:
//   - TBaseLink() composes the fixed joints on the chain between base and the link (the link may
//     be a descendant, an ancestor or on a sibling branch of base); a non-fixed joint on that chain
//     is an error naming it.
//   - SelfFilterBodies() collects the collision bodies of every link in base's fixed-joint
//     component.
// Moving links: MovingTree() builds the KinematicTree of every link below that component through
// at least one revolute, continuous or prismatic joint (the legs), fixed joints folded into the
// movable joints' frames; KinematicTree::Forward gives T_base_link(q) from the joint positions.
// Not covered (documented limits): links reached only through a floating, planar or unknown joint
// (skipped, named in the warning), links above the base's component (the base's own parent chain
// through a moving joint: a URDF rooted at a foot), mimic joints (taken from /joint_states like any
// other joint, not computed from their leader), joint limits (positions are used as published).
//
// Load -> Plan -> Run: RobotModel is set-up only (Load, TBaseLink, SelfFilterBodies, MovingTree
// allocate). SelfFilter::Plan allocates; SelfFilter::Contains and Repose and KinematicTree::Forward
// never allocate, lock or throw.
// Thread-safety: RobotModel::Load swaps console_bridge's global output handler while urdfdom
// parses (to capture its error message), so do not Load concurrently with other urdfdom or
// console_bridge users. A loaded RobotModel, a KinematicTree and a planned SelfFilter are
// immutable but for Repose: their const methods may be called from any number of threads; Repose
// only by the filter's owner, with no concurrent Contains.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/runtime/input/urdf_collision.hpp"

namespace voxtrav::input {

enum class BodyShape : std::uint8_t { kBox = 0, kCylinder, kSphere };

// Stable lowercase name ("box", "cylinder", "sphere"). Never null.
const char* BodyShapeName(BodyShape shape) noexcept;

// One collision primitive in the base frame.
struct CollisionBody {
  std::string link;  // the URDF link it belongs to
  BodyShape shape = BodyShape::kSphere;
  // Collision frame -> base frame: T_base_link * T_link_collision (URDF <collision><origin>).
  Eigen::Isometry3d T_base_collision = Eigen::Isometry3d::Identity();
  // Half sizes in metres, in the collision frame, padding included:
  //   box:      half extents along x, y, z
  //   cylinder: x = radius, z = half length (the axis is the collision frame's z), y unused (0)
  //   sphere:   x = radius, y and z unused (0)
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();
};

// The kind of a movable joint (URDF revolute, continuous, prismatic).
enum class JointType : std::uint8_t { kRevolute = 0, kContinuous, kPrismatic };

// One movable joint of a KinematicTree; its frame is its child link's frame (URDF convention).
struct KinematicJoint {
  std::string name;  // the URDF joint name (what /joint_states names)
  JointType type = JointType::kRevolute;
  int parent = -1;   // index of the joint whose frame this one hangs from; -1: the base frame
  // Parent frame -> this joint's frame at q = 0: the fixed joints between the parent frame and
  // this joint folded into its <origin>.
  Eigen::Isometry3d T_parent_joint = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit, joint frame (URDF <axis>)
};

// A link with collision geometry on a moving joint: rigidly attached to joint `frame`'s frame.
struct MovingLink {
  std::string name;
  int frame = 0;  // index into KinematicTree::joints()
  Eigen::Isometry3d T_frame_link = Eigen::Isometry3d::Identity();
};

// A collision body of a moving link, in its joint frame (sizes as CollisionBody::half_size).
struct MovingBody {
  int link = 0;   // index into KinematicTree::links()
  int frame = 0;  // the link's frame (index into joints())
  BodyShape shape = BodyShape::kSphere;
  Eigen::Isometry3d T_frame_collision = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();  // metres, padding included
};

// The moving part of the robot: joints in topological order (a joint's parent has a smaller
// index), the links with collision geometry on them and their bodies. A value (copying
// allocates); Forward never allocates.
class KinematicTree {
 public:
  template <typename T>
  using Vector = std::vector<T, Eigen::aligned_allocator<T>>;  // of fixed-size Eigen members

  const Vector<KinematicJoint>& joints() const noexcept { return joints_; }
  const Vector<MovingLink>& links() const noexcept { return links_; }
  const Vector<MovingBody>& bodies() const noexcept { return bodies_; }
  std::size_t meshes_skipped() const noexcept { return meshes_skipped_; }
  // Empty, or names the links not covered (meshes, joints of an unsupported type).
  const std::string& warning() const noexcept { return warning_; }

  // Forward kinematics: T_base_frame[j] for every joint j (joints().size() entries written) from
  // q[j] (radians for revolute and continuous, metres for prismatic, joints() order):
  //   T_base_frame[j] = T_base_frame[parent] * T_parent_joint * motion(axis, q[j]).
  // Never allocates, locks or throws.
  void Forward(const double* q, Eigen::Isometry3d* T_base_frame) const noexcept;
  // T_base_link of links()[i] from Forward's output. Never allocates.
  Eigen::Isometry3d TBaseLink(std::size_t i, const Eigen::Isometry3d* T_base_frame) const noexcept {
    const MovingLink& l = links_[i];
    return T_base_frame[l.frame] * l.T_frame_link;
  }

 private:
  friend class RobotModel;
  Vector<KinematicJoint> joints_;
  Vector<MovingLink> links_;
  Vector<MovingBody> bodies_;
  std::size_t meshes_skipped_ = 0;
  std::string warning_;
};

// What SelfFilterBodies() found.
struct SelfFilterBodySet {
  std::vector<CollisionBody> bodies;
  std::size_t meshes_skipped = 0;  // mesh collision bodies of base-fixed links (not filtered)
  std::string warning;             // empty, or names the links whose meshes were skipped
};

class RobotModel {
 public:
  // Reads and parses the URDF file at urdf_path; the base link is base_frame or, when the URDF
  // has no link of that name, the first of base_aliases it has (frames.base_aliases: a URDF's
  // "base" and a ROS robot's "base_link" name the same frame). Errors name the file: kNotFound
  // (cannot open it, or no link of any of those names), kCorrupt (urdfdom cannot parse it;
  // urdfdom's own message follows when it gave one). Allocates. Replaces any previous model.
  Status Load(const std::string& urdf_path, const std::string& base_frame,
              const std::vector<std::string>& base_aliases = {});
  // The same from URDF text; `source` names it in errors (a path or "<string>").
  Status LoadFromString(const std::string& urdf_xml, const std::string& base_frame,
                        const std::string& source = "<string>",
                        const std::vector<std::string>& base_aliases = {});

  bool loaded() const noexcept { return !links_.empty(); }
  const std::string& source() const noexcept { return source_; }
  // The base link's name: base_frame, or the alias found in the URDF.
  const std::string& base_frame() const noexcept { return base_frame_; }
  std::size_t link_count() const noexcept { return links_.size(); }
  bool HasLink(const std::string& link) const { return index_.count(link) != 0; }
  // Name of link i (0 <= i < link_count(); order unspecified but fixed per Load).
  const std::string& link_name(std::size_t i) const noexcept { return links_[i].name; }

  // *T_base_link = the transform of `link` into the base frame, composed from the joint origins
  // on the chain between them. kNotFound naming the link when it is not in the URDF;
  // kInvalidArgument naming the joint (and its type) when a joint on the chain is not fixed.
  // Allocates nothing beyond a small path scratch; set-up time.
  Status TBaseLink(const std::string& link, Eigen::Isometry3d* T_base_link) const;

  // The box, cylinder and sphere collision bodies of every link connected to base by fixed
  // joints only (base included), in the base frame, each grown by padding_m (metres, >= 0) on
  // every side. Mesh bodies are skipped and counted (warning names their links).
  // kInvalidArgument for a negative or non-finite padding or a body with a non-finite or negative
  // size (naming the link). Allocates.
  Status SelfFilterBodies(double padding_m, SelfFilterBodySet* out) const;

  // The kinematic tree of the moving links (header comment), their box, cylinder and sphere
  // bodies grown by padding_m as SelfFilterBodies'. kInvalidArgument for a bad padding, a body
  // size as SelfFilterBodies, a revolute or prismatic joint with a zero or non-finite axis
  // (naming it). An empty tree when nothing moves. Allocates.
  Status MovingTree(double padding_m, KinematicTree* out) const;

 private:
  enum class JointKind : std::uint8_t { kFixed = 0, kRevolute, kContinuous, kPrismatic, kFloating,
                                        kPlanar, kUnknown };
  struct Link {
    std::string name;
    int parent = -1;             // index into links_; -1 for the root
    std::string joint;           // joint to the parent (empty for the root)
    JointKind joint_kind = JointKind::kFixed;
    Eigen::Isometry3d T_parent_link = Eigen::Isometry3d::Identity();  // joint origin
    Eigen::Vector3d axis = Eigen::Vector3d::UnitX();                   // joint <axis>, raw
    std::vector<UrdfCollision> collisions;  // URDF sizes (urdf_collision.hpp)
  };
  static const char* JointKindName(JointKind k) noexcept;
  // Chain of link indices from `index` up to the root (index first); bounded by links_.size().
  std::vector<int> ChainToRoot(int index) const;
  // in[i]: link i is in base's fixed-joint component.
  std::vector<char> FixedComponent() const;
  // A box/cylinder/sphere body of `g` grown by padding_m in its link frame (*T_link_collision,
  // *shape, *half_size); kInvalidArgument for a bad size naming `link`. Precondition: not a mesh.
  Status PaddedBody(const UrdfCollision& g, const std::string& link, double padding_m,
                    BodyShape* shape, Eigen::Vector3d* half_size) const;

  std::string source_;
  std::string base_frame_;
  int base_ = -1;
  std::vector<Link> links_;
  std::unordered_map<std::string, int> index_;
};

// The self filter: whether a point (base frame, metres) lies inside any of a set of collision
// bodies. Exact point-in-box / in-cylinder / in-sphere tests (boundary inclusive), after a reject
// against the bodies' common axis-aligned bounding box and each body's bounding sphere.
// Cost with 10 bodies (x86-64, -O3; SelfFilterTest.ContainsIsCheapAndDoesNotAllocate prints it):
// ~1.5 ns per point away from the robot (one bounding-box test), ~8.5 ns per point near it on an
// idle core; about 3x that on a loaded machine.
class SelfFilter {
 public:
  // Copies `bodies` into float storage (allocates). kInvalidArgument for a body with a non-finite
  // pose or a non-finite or negative size. An empty set is valid (Contains is always false).
  Status Plan(const std::vector<CollisionBody>& bodies);

  // Moves the planned bodies: body i (Plan's order) to T_base_collision[i] (size() entries, finite),
  // shapes and sizes unchanged; recomputes the bounding box. Never allocates, locks or throws.
  void Repose(const Eigen::Isometry3d* T_base_collision) noexcept;

  std::size_t size() const noexcept { return bodies_.size(); }
  bool empty() const noexcept { return bodies_.empty(); }

  // True if p_base (metres, base frame) is inside (or on) a body. Never allocates, locks or throws.
  bool Contains(const Eigen::Vector3f& p_base) const noexcept {
    // One well-predicted branch for the common case (a point away from the robot): the six
    // comparisons are combined without short-circuiting. An empty set has lo_ > hi_.
    const int outside =
        static_cast<int>(p_base.x() < lo_.x()) | static_cast<int>(p_base.y() < lo_.y()) |
        static_cast<int>(p_base.z() < lo_.z()) | static_cast<int>(p_base.x() > hi_.x()) |
        static_cast<int>(p_base.y() > hi_.y()) | static_cast<int>(p_base.z() > hi_.z());
    if (outside != 0) return false;
    return ContainsSlow(p_base);
  }

 private:
  struct Body {
    Eigen::Matrix3f R_collision_base;  // rows: the collision frame's axes in the base frame
    Eigen::Vector3f c_base;            // collision frame origin, base frame
    Eigen::Vector3f half;              // see CollisionBody::half_size; cylinder y = radius^2
    float bound_sq = 0.0f;             // squared bounding-sphere radius about c_base
    BodyShape shape = BodyShape::kSphere;
  };
  bool ContainsSlow(const Eigen::Vector3f& p_base) const noexcept;
  // Sets b's pose from T_base_collision and widens [*lo, *hi] by its extent. Never allocates.
  static void PoseBody(const Eigen::Isometry3d& T_base_collision, Body* b, Eigen::Vector3f* lo,
                       Eigen::Vector3f* hi) noexcept;

  std::vector<Body> bodies_;
  // Common axis-aligned bounding box, base frame, metres; empty (lo_ > hi_) without bodies.
  Eigen::Vector3f lo_ = Eigen::Vector3f::Constant(1.0f);
  Eigen::Vector3f hi_ = Eigen::Vector3f::Constant(-1.0f);
};

}  // namespace voxtrav::input

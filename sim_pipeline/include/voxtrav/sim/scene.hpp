// Scene: the static world the LiDAR simulator casts rays into.
//
// Contents: one optional heightfield ground, analytic primitives (box, cylinder, sphere, capsule)
// and triangle meshes (given directly or loaded from OBJ / PLY / STL / DAE files with assimp).
//
// Frames and units: every coordinate is in metres. A primitive's pose T_world_prim maps points
// from the primitive's own frame to the world frame; its dimensions are given in that frame:
//   box      - full edge lengths (size.x, size.y, size.z), centred on the frame origin;
//   cylinder - radius and full height along the frame's z axis, centred on the origin;
//   sphere   - radius, centred on the origin;
//   capsule  - radius and the length of the straight segment along z (centred on the origin);
//              the total length end to end is length + 2 * radius.
// Solids are closed surfaces: a ray that starts inside one hits its boundary on the way out.
// Triangles (meshes and the ground) are two-sided; their vertices are stored in float and the
// intersection is computed in double, so a ray through an edge shared by two triangles hits one
// of them (no cracks between ground cells or mesh faces).
//
// Life cycle: add objects, then Build() once. Build() constructs a bounding volume hierarchy
// (binned SAH, collapsed into a flattened 4-wide BVH whose nodes are slab-tested four children at
// a time with SIMD, traversed near-first with early exit). After Build() the scene is immutable:
// the Add* calls return an error, and Raycast() may be called concurrently from any number of
// threads.
//
// Allocation: Add*, LoadMesh and Build allocate. Raycast / RaycastBruteForce never allocate, lock
// or throw, and run a bounded loop (the BVH depth is capped at build time).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/heightfield.hpp"

namespace voxtrav::sim {

// Identifies one object of a scene: assigned 0, 1, 2, ... in the order objects are added.
using ObjectId = std::uint32_t;
inline constexpr ObjectId kNoObject = 0xFFFFFFFFu;

enum class ObjectKind : std::uint8_t { kGround, kBox, kCylinder, kSphere, kCapsule, kMesh };
const char* ObjectKindName(ObjectKind kind) noexcept;

// Result of a ray cast. All in the world frame, metres.
struct Hit {
  double distance = 0.0;                            // along the unit direction, t_min <= d <= t_max
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // origin + distance * direction
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; oriented against the ray
  ObjectId object = kNoObject;
};

class Scene {
 public:
  Scene();
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Sets the ground (at most once). The ground is ray-cast as two triangles per cell.
  Status SetGround(Heightfield ground, ObjectId* id = nullptr);
  Status AddBox(const Eigen::Isometry3d& T_world_prim, const Eigen::Vector3d& size,
                ObjectId* id = nullptr);
  Status AddCylinder(const Eigen::Isometry3d& T_world_prim, double radius, double height,
                     ObjectId* id = nullptr);
  Status AddSphere(const Eigen::Isometry3d& T_world_prim, double radius, ObjectId* id = nullptr);
  Status AddCapsule(const Eigen::Isometry3d& T_world_prim, double radius, double length,
                    ObjectId* id = nullptr);
  // A triangle mesh: `vertices_mesh` in the mesh frame (metres), `triangles` index into it.
  // Degenerate (zero-area) triangles are dropped; at least one valid triangle is required.
  Status AddTriangleMesh(const Eigen::Isometry3d& T_world_mesh,
                         const std::vector<Eigen::Vector3d>& vertices_mesh,
                         const std::vector<std::array<std::uint32_t, 3>>& triangles,
                         ObjectId* id = nullptr);
  // Loads every mesh of a model file with assimp (node transforms applied, polygons
  // triangulated) and adds them as ONE object. `scale` multiplies the file's coordinates (e.g.
  // 0.001 for a model in millimetres) before T_world_mesh is applied. Fails with kNotFound for a
  // missing file, kCorrupt when assimp cannot parse it or finds no mesh in it (e.g. an OBJ of
  // unrecognised text), kInvalidArgument when its meshes hold no triangles (only points / lines).
  Status LoadMesh(const std::string& path, const Eigen::Isometry3d& T_world_mesh,
                  ObjectId* id = nullptr, double scale = 1.0);

  // Builds the acceleration structure; the scene is immutable afterwards. Fails on an empty
  // scene or when called twice.
  Status Build();
  bool built() const noexcept;

  // Closest intersection of the ray origin + t * dir with t in [t_min, t_max] (inclusive).
  // `dir` must be unit length (world frame); t_min >= 0. Returns false (and leaves *out
  // untouched) on a miss or if the scene is not built. Thread-safe, allocation-free.
  bool Raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_min,
               double t_max, Hit* out) const noexcept;
  // Same contract, but tests every object without the BVH: the reference for tests. O(objects).
  bool RaycastBruteForce(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_min,
                         double t_max, Hit* out) const noexcept;

  std::size_t object_count() const noexcept;
  // Precondition: id < object_count().
  ObjectKind kind(ObjectId id) const noexcept;
  // The ground, or nullptr if none was set.
  const Heightfield* ground() const noexcept;
  // Height of the ground at (x, y) (bilinear), 0 if there is no ground.
  double GroundHeight(double x, double y) const noexcept;
  // World-frame bounds of everything added (valid after at least one object).
  Eigen::AlignedBox3d bounds() const noexcept;
  // Counts of what Build() indexed (for diagnostics and benchmarks): triangles (ground cells count
  // two each), 4-wide BVH nodes, and the BVH's depth in levels of 4-wide nodes (0 before Build).
  std::size_t triangle_count() const noexcept;
  std::size_t bvh_node_count() const noexcept;
  int bvh_depth() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::sim

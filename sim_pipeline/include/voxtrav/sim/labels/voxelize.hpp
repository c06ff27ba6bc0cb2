// Voxelization of terrain patches (default 0.1 m) into a dense occupancy grid.
//
// What is occupied:
//   - primitives: every voxel (closed cube) that intersects the solid. Exact tests: box (separating
//     axis theorem, 15 axes), sphere (closest point), capsule (segment-to-cube distance by a convex
//     1-D minimisation to 1e-9 m); cylinder by adaptive subdivision of the cube with a
//     signed-distance bound, exact to resolution / 32 (3.1 mm at 0.1 m);
//   - ground: every voxel that the bilinear heightfield surface passes through (the min/max of the
//     surface over the voxel's footprint, taken at the grid vertices inside it and its corners,
//     which is exact for a bilinear patch); the solid below the surface stays free;
//   - triangles (meshes): every voxel whose cube intersects the triangle (Akenine-Moeller
//     triangle/box separating-axis test);
//   - OctoMap .bt trees: every voxel overlapping an occupied leaf.
//
// Frames and units: world frame, metres. Voxel (ix, iy, iz) covers
//   origin + [ix, ix+1) x [iy, iy+1) x [iz, iz+1) times resolution.
//
// Allocation: Voxelize() allocates the grid; the cube tests allocate nothing and are thread-safe.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"

namespace voxtrav::sim::labels {

struct VoxelGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // min corner, world frame, metres
  double resolution = 0.1;                           // metres
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::uint8_t> occupancy;  // 0 / 1, index (iz * ny + iy) * nx + ix

  std::size_t Index(int ix, int iy, int iz) const noexcept {
    return (static_cast<std::size_t>(iz) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(iy)) *
               static_cast<std::size_t>(nx) + static_cast<std::size_t>(ix);
  }
  bool Inside(int ix, int iy, int iz) const noexcept {
    return ix >= 0 && iy >= 0 && iz >= 0 && ix < nx && iy < ny && iz < nz;
  }
  // Out-of-grid voxels read as free.
  bool Occupied(int ix, int iy, int iz) const noexcept {
    return Inside(ix, iy, iz) && occupancy[Index(ix, iy, iz)] != 0;
  }
  Eigen::Vector3d Center(int ix, int iy, int iz) const noexcept {
    return origin + resolution * Eigen::Vector3d(ix + 0.5, iy + 0.5, iz + 0.5);
  }
  std::size_t CountOccupied() const noexcept;
};

struct VoxelizeOptions {
  double resolution = 0.1;  // metres
  double z_margin = 0.3;    // metres of free space above the highest and below the lowest surface
  int threads = 1;          // columns are split across threads (deterministic result)
};

// Voxelizes ground and primitives over the patch (the ground's extent, or size_x x size_y around
// the origin when there is no ground).
Status Voxelize(const TerrainScene& scene, const VoxelizeOptions& options, VoxelGrid* out);

// Marks voxels of an existing grid intersecting the given world-frame triangles.
void VoxelizeTriangles(const std::vector<Eigen::Vector3d>& vertices,
                       const std::vector<std::array<std::uint32_t, 3>>& triangles, VoxelGrid* grid);

// Loads a mesh file with assimp (OBJ, PLY, STL, DAE, ...; node transforms applied, `scale`
// multiplies file coordinates), returns world-frame triangles after T_world_mesh.
Status LoadMeshTriangles(const std::string& path, const Eigen::Isometry3d& T_world_mesh, double scale,
                         std::vector<Eigen::Vector3d>* vertices,
                         std::vector<std::array<std::uint32_t, 3>>* triangles);

// OctoMap binary tree (.bt, "id OcTree", written by OcTree::writeBinary): the occupied leaves
// as axis-aligned cubes (centre, half edge), read without liboctomap. The tree has depth 16 and
// is centred on the origin (leaf key k lies at (k - 32768 + 0.5) * res); pruned leaves above the
// last level are larger cubes (a root without children is one occupied cube of half 2^15 res, as
// liboctomap reads it). Fails with kNotFound / kCorrupt / kUnsupported (other tree ids).
// The stream overload parses any bytes (the header lines, then the tree data) with the validator
// of voxtrav::octomap_format (interop/octomap_format.hpp, the one ImportOctomap uses, under its
// default limits except that `size` may be absent); a malformed stream is refused with kCorrupt
// naming `name` and the byte offset (res must be finite in [1 mm, 10 m], the tree at most 16
// levels deep, complete, with no empty inner node, and of the header's size when it has one).
// Memory grows with the input only: the bytes, then at most 8 leaves per 2 bytes.
struct OctoLeaf {
  Eigen::Vector3d centre;
  double half = 0.0;
};
Status ReadOctomapBinary(const std::string& path, std::vector<OctoLeaf>* occupied, double* resolution);
Status ReadOctomapBinary(std::istream& in, std::vector<OctoLeaf>* occupied, double* resolution,
                         std::string_view name = "octomap");
// A grid over the leaves' bounds (at `resolution`) marking every voxel whose interior overlaps an
// occupied leaf's interior.
Status VoxelizeOctomap(const std::vector<OctoLeaf>& occupied, double resolution, VoxelGrid* out);

// Exact cube tests (cube: centre and half edge length, axis-aligned, world frame).
bool CubeIntersectsPrimitive(const Primitive& p, const Eigen::Vector3d& centre, double half) noexcept;
bool CubeIntersectsTriangle(const Eigen::Vector3d& centre, double half, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b, const Eigen::Vector3d& c) noexcept;

}  // namespace voxtrav::sim::labels

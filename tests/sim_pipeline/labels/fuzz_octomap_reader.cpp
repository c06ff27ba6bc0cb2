// libFuzzer target for the OctoMap binary-tree reader (ReadOctomapBinary, stream overload):
// arbitrary bytes must be accepted or refused with a Status, never crash, read out of bounds
// (AddressSanitizer), overflow (UBSan), hang or allocate beyond what the input can describe.
// The reader validates with voxtrav::octomap_format, which fuzz_octomap_import (tests/interop)
// also drives through liboctomap. Properties of an accepted tree:
//   - res is finite in [1 mm, 10 m];
//   - at most 8 occupied leaves per 2 bytes of tree data (each node record is 2 bytes);
//   - every leaf is a cube of edge res * 2^k (k in 0..16; 16 only for a root without children)
//     inside the root cube of half edge 2^15 res centred on the origin, with a finite centre;
//   - when res >= 0.01 m and its bounding box is small, VoxelizeOctomap gives a grid with at least one occupied
//     voxel per leaf's centre.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "voxtrav/sim/labels/voxelize.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace vl = voxtrav::sim::labels;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  std::vector<vl::OctoLeaf> leaves;
  double res = 0.0;
  if (!vl::ReadOctomapBinary(in, &leaves, &res, "fuzz").ok()) return 0;
  if (!(res >= 0.001 && res <= 10.0)) std::abort();
  if (leaves.size() > 4 * size) std::abort();
  const double root = 32768.0 * res;
  Eigen::AlignedBox3d box;
  for (const vl::OctoLeaf& l : leaves) {
    if (!l.centre.allFinite()) std::abort();
    const double k = std::log2(2.0 * l.half / res);
    if (!(std::fabs(k - std::round(k)) < 1e-9 && k > -0.5 && k < 16.5)) std::abort();
    if (k > 15.5 && leaves.size() != 1) std::abort();
    if ((l.centre.cwiseAbs().array() + l.half > root * (1.0 + 1e-12)).any()) std::abort();
    box.extend(l.centre - Eigen::Vector3d::Constant(l.half));
    box.extend(l.centre + Eigen::Vector3d::Constant(l.half));
  }
  // Voxelize only small trees (the grid is dense: bounded by its bounding box, not the input).
  if (!leaves.empty() && res >= 0.01 && (box.sizes() / res).maxCoeff() <= 64.0) {
    vl::VoxelGrid g;
    if (!vl::VoxelizeOctomap(leaves, res, &g).ok()) std::abort();
    for (const vl::OctoLeaf& l : leaves) {
      const Eigen::Vector3d q = (l.centre - g.origin) / res;
      const int ix = static_cast<int>(std::floor(q.x())), iy = static_cast<int>(std::floor(q.y())),
                iz = static_cast<int>(std::floor(q.z()));
      if (!g.Occupied(std::min(ix, g.nx - 1), std::min(iy, g.ny - 1), std::min(iz, g.nz - 1))) std::abort();
    }
  }
  return 0;
}

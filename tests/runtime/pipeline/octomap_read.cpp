// Test helper: reads an OctoMap .bt file with liboctomap (OcTree::readBinary) and prints one JSON
// line: {"ok": true, "nodes": N, "resolution": R, "leaves": L, "voxels": V, "occupied": O}, where
// V and O count voxels at the tree's resolution (a leaf at depth d covers 8^(16 - d) of them).
// Exit 1 if liboctomap refuses the file. Usage: octomap_read FILE.bt
#include <octomap/OcTree.h>

#include <cstdint>
#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: octomap_read FILE.bt\n");
    return 64;
  }
  octomap::OcTree tree(0.1);
  if (!tree.readBinary(argv[1])) {
    std::printf("{\"ok\": false}\n");
    return 1;
  }
  std::uint64_t leaves = 0, voxels = 0, occupied = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const std::uint64_t n = std::uint64_t{1} << (3 * (16 - it.getDepth()));
    ++leaves;
    voxels += n;
    if (tree.isNodeOccupied(*it)) occupied += n;
  }
  std::printf("{\"ok\": true, \"nodes\": %zu, \"resolution\": %g, \"leaves\": %llu, \"voxels\": %llu, "
              "\"occupied\": %llu}\n",
              tree.size(), tree.getResolution(), static_cast<unsigned long long>(leaves),
              static_cast<unsigned long long>(voxels), static_cast<unsigned long long>(occupied));
  return 0;
}

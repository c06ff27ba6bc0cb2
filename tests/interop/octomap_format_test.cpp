// The OctoMap format validator (voxtrav::octomap_format): its walk gives exactly the nodes and
// leaves liboctomap reads from the same .bt and .ot bytes; headers and tree records that are not
// well formed are refused with the reason and the byte offset.
#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "octomap_bytes.hpp"
#include "voxtrav/interop/octomap_format.hpp"

namespace voxtrav::interop {
namespace {

using test::BtChain;
using test::BtFile;
using test::OtHeader;
using test::OtRecord;

// key x y z, depth, occupied, log-odds
using LeafTuple = std::tuple<int, int, int, int, bool, float>;

std::multiset<LeafTuple> WalkedLeaves(const std::string& bytes, OctomapTreeSummary* summary) {
  OctomapHeader h;
  EXPECT_TRUE(ParseOctomapHeader(bytes, OctomapLimits{}, &h).ok());
  std::multiset<LeafTuple> out;
  const Status st = WalkOctomapTree(bytes, h, summary, [&](const OctomapLeaf& l) {
    out.emplace(l.key[0], l.key[1], l.key[2], l.depth, l.occupied, l.log_odds);
  });
  EXPECT_TRUE(st.ok()) << st.message();
  return out;
}

// liboctomap's leaves as the walk reports them: its iterator's key is the node's centre key
// (lowest corner + half the span) above the last level.
std::multiset<LeafTuple> LiboctomapLeaves(const octomap::OcTree& tree, bool with_log_odds) {
  std::multiset<LeafTuple> out;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int depth = static_cast<int>(it.getDepth());
    const int half_span = depth < kOcTreeDepth ? (1 << (kOcTreeDepth - depth)) / 2 : 0;
    const octomap::OcTreeKey k = it.getKey();
    out.emplace(k[0] - half_span, k[1] - half_span, k[2] - half_span, depth,
                tree.isNodeOccupied(*it), with_log_odds ? it->getLogOdds() : 0.0f);
  }
  return out;
}

TEST(InteropOctomapFormat, BinaryWalkMatchesLiboctomap) {
  for (unsigned seed : {1u, 2u, 3u}) {
    octomap::OcTree tree(0.05);
    test::FillTree(&tree, seed);
    const std::string bytes = test::WriteBt(&tree);
    octomap::OcTree back(0.1);
    std::istringstream in(bytes);
    ASSERT_TRUE(back.readBinary(in));
    OctomapTreeSummary s;
    const auto ours = WalkedLeaves(bytes, &s);
    EXPECT_EQ(s.nodes, back.size());
    EXPECT_EQ(s.leaves, ours.size());
    EXPECT_EQ(s.end_offset, bytes.size());
    EXPECT_GT(s.occupied_leaves, 100u);
    EXPECT_LT(s.occupied_leaves, s.leaves);
    EXPECT_EQ(ours, LiboctomapLeaves(back, false)) << "seed " << seed;
    bool pruned = false;
    for (const LeafTuple& l : ours) pruned |= std::get<3>(l) < kOcTreeDepth;
    EXPECT_TRUE(pruned);
  }
}

TEST(InteropOctomapFormat, FullWalkMatchesLiboctomapWithLogOdds) {
  octomap::OcTree tree(0.05);
  test::FillTree(&tree, 7);
  const std::string bytes = test::WriteOt(tree);
  OctomapTreeSummary s;
  const auto ours = WalkedLeaves(bytes, &s);
  EXPECT_EQ(s.nodes, tree.size());
  EXPECT_EQ(s.end_offset, bytes.size());
  EXPECT_EQ(ours, LiboctomapLeaves(tree, true));
}

TEST(InteropOctomapFormat, HeaderFieldsCommentsAndUnknownKeywords) {
  const std::string bytes = "# Octomap OcTree binary file\r\n# comment: res 5\r\n  id   OcTree \r\n"
                            "colour blue\r\nres 0.25\r\nres 0.5\r\nsize 2\r\ndata\r\n" +
                            std::string("\x08\x00", 2) + "trailing";
  OctomapHeader h;
  const Status st = ParseOctomapHeader(bytes, OctomapLimits{}, &h);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(h.encoding, OctomapEncoding::kBinary);
  EXPECT_EQ(h.id, "OcTree");
  EXPECT_TRUE(h.has_size);
  EXPECT_EQ(h.size, 2u);
  EXPECT_EQ(h.resolution_m, 0.5);  // the last value counts
  EXPECT_EQ(bytes.substr(h.data_offset, 2), std::string("\x08\x00", 2));
  OctomapTreeSummary s;
  ASSERT_TRUE(WalkOctomapTree(bytes, h, &s).ok());
  EXPECT_EQ(s.nodes, 2u);
  EXPECT_EQ(s.occupied_leaves, 1u);
  EXPECT_EQ(s.end_offset, h.data_offset + 2);  // trailing bytes are not part of the tree
}

using test::Refusal;

void ExpectRefusals(const std::vector<Refusal>& cases, const OctomapLimits& limits) {
  for (const Refusal& c : cases) {
    OctomapHeader h;
    test::ExpectRefused(c, ValidateOctomap(c.bytes, limits, &h));
  }
}

TEST(InteropOctomapFormat, HeadersAreRefusedWithTheirReason) {
  const std::string leaf("\x08\x00", 2);
  ExpectRefusals(
      {
          {"empty", "", StatusCode::kCorrupt, "not an OctoMap OcTree file"},
          {"foreign first line",
           "# Octomap OcTree binary\nid OcTree\nsize 2\nres 0.1\ndata\n" + leaf,
           StatusCode::kCorrupt, "not an OctoMap OcTree file"},
          {"no data line", "# Octomap OcTree binary file\nid OcTree\nsize 2\nres 0.1\n" + leaf,
           StatusCode::kCorrupt, "no 'data' line"},
          {"no id", BtFile("size 2\nres 0.1\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "without an id"},
          {"other tree type", BtFile("id ColorOcTree\nsize 2\nres 0.1\n", {0x08, 0x00}),
           StatusCode::kUnsupported, "tree type 'ColorOcTree'"},
          {"no res", BtFile("id OcTree\nsize 2\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "without a res line"},
          {"res nan", BtFile("id OcTree\nsize 2\nres nan\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "res nan m is outside [0.001, 10] m"},
          {"res inf", BtFile("id OcTree\nsize 2\nres inf\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "res inf m is outside"},
          {"res 1e300", BtFile("id OcTree\nsize 2\nres 1e300\n", {0x08, 0x00}),
           StatusCode::kCorrupt, "res 1e+300 m is outside"},
          {"res 1e999", BtFile("id OcTree\nsize 2\nres 1e999\n", {0x08, 0x00}),
           StatusCode::kCorrupt, "res '1e999' is outside"},
          {"res negative", BtFile("id OcTree\nsize 2\nres -0.1\n", {0x08, 0x00}),
           StatusCode::kCorrupt, "res -0.1 m is outside"},
          {"res zero", BtFile("id OcTree\nsize 2\nres 0\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "res 0 m is outside"},
          {"res below 1 mm", BtFile("id OcTree\nsize 2\nres 1e-4\n", {0x08, 0x00}),
           StatusCode::kCorrupt, "outside [0.001, 10] m"},
          {"res text", BtFile("id OcTree\nsize 2\nres 0.1m\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "res '0.1m' is not a number"},
          {"no size", BtFile("id OcTree\nres 0.1\n", {0x08, 0x00}), StatusCode::kCorrupt,
           "without a size line"},
          {"size text", BtFile("id OcTree\nsize -2\nres 0.1\n", {0x08, 0x00}),
           StatusCode::kCorrupt, "size '-2' is not a node count"},
          {"size above uint64", BtFile("id OcTree\nsize 99999999999999999999999\nres 0.1\n", {}),
           StatusCode::kBudgetExceeded, "above the configured maximum"},
          {"size above the maximum", BtFile("id OcTree\nsize 67108865\nres 0.1\n", {}),
           StatusCode::kBudgetExceeded, "size 67108865 nodes is above the configured maximum"},
          {"size the bytes cannot hold (.bt)",
           BtFile("id OcTree\nsize 18\nres 0.1\n", {0xff, 0xff, 0xff}), StatusCode::kCorrupt,
           "size 18 nodes cannot fit in the 3 bytes after the header (at most 9)"},
          {"size the bytes cannot hold (.ot)",
           OtHeader("id OcTree\nsize 2\nres 0.1\n") + OtRecord(1.0f, 0) + "xyz",
           StatusCode::kCorrupt, "size 2 nodes cannot fit in the 8 bytes"},
      },
      OctomapLimits{});
}

// Byte offset of the first tree byte of a crafted file.
std::size_t DataOffset(const std::string& bytes) { return bytes.find("data\n") + 5; }
std::string At(std::size_t offset) { return std::to_string(offset); }

TEST(InteropOctomapFormat, TreesAreRefusedAtTheirByteOffset) {
  // The deepest legal chain: root, 15 inner nodes (depths 1 .. 15), one leaf at depth 16.
  const std::string chain = BtChain(15, "size 17\n");
  OctomapHeader h;
  ASSERT_TRUE(ValidateOctomap(chain, OctomapLimits{}, &h).ok());
  const std::string deep = BtChain(16, "size 18\n");  // an inner node at depth 16
  const std::string truncated = BtFile("id OcTree\nsize 9\nres 0.1\n", {0x03, 0x00, 0xaa});
  const std::string empty_inner = BtFile("id OcTree\nsize 2\nres 0.1\n", {0x03, 0x00, 0x00, 0x00});
  const std::string too_many = BtFile("id OcTree\nsize 5\nres 0.1\n", {0xaa, 0xaa});
  const std::string too_few = BtFile("id OcTree\nsize 12\nres 0.1\n", {0xaa, 0x0a, 1, 2, 3, 4});
  std::string ot_deep = OtHeader("id OcTree\nsize 18\nres 0.1\n");
  for (int i = 0; i < 17; ++i) ot_deep += OtRecord(0.5f, 0x01);  // depths 0 .. 16 with a child
  ot_deep += OtRecord(0.5f, 0x00);
  const std::string ot_nan = OtHeader("id OcTree\nsize 2\nres 0.1\n") + OtRecord(0.0f, 0x80) +
                             OtRecord(std::numeric_limits<float>::quiet_NaN(), 0x00);
  const std::string ot_truncated = OtHeader("id OcTree\nsize 2\nres 0.1\n") +
                                   OtRecord(0.0f, 0xC0) + OtRecord(1.0f, 0x00);  // child 7 missing
  ExpectRefusals(
      {
          {"truncated record", truncated, StatusCode::kCorrupt,
           "tree data truncated at byte " + At(DataOffset(truncated) + 2) +
               ": the record of a depth-1 node needs 2 bytes, 1 left"},
          {"truncated chain", chain.substr(0, chain.size() - 1), StatusCode::kCorrupt,
           "tree data truncated at byte " + At(chain.size() - 2)},
          {"inner node below the last level", deep, StatusCode::kCorrupt,
           "node record at byte " + At(deep.size() - 4) +
               " (depth 15) makes child 0 an inner node below the last level (16)"},
          {"inner node without children", empty_inner, StatusCode::kCorrupt,
           "inner node record at byte " + At(DataOffset(empty_inner) + 2) +
               " (depth 1) has no children"},
          {"more nodes than the size", too_many, StatusCode::kCorrupt,
           "tree holds more than the 5 nodes its header promises (at byte " +
               At(DataOffset(too_many)) + ")"},
          {"fewer nodes than the size", too_few, StatusCode::kCorrupt,
           "tree holds 7 nodes (bytes " + At(DataOffset(too_few)) + " to " +
               At(DataOffset(too_few) + 2) + "), its header promises 12"},
          {".ot node with children at depth 16", ot_deep, StatusCode::kCorrupt,
           "node record at byte " + At(DataOffset(ot_deep) + 16 * 5) +
               " has children below the last level (16)"},
          {".ot non-finite log-odds", ot_nan, StatusCode::kCorrupt,
           "node record at byte " + At(DataOffset(ot_nan) + 5) + " has a non-finite log-odds"},
          {".ot truncated", ot_truncated, StatusCode::kCorrupt,
           "tree data truncated at byte " + At(ot_truncated.size()) +
               ": the record of a depth-1 node needs 5 bytes, 0 left"},
      },
      OctomapLimits{});
  // Without a size line (require_size off) the walk still runs and checks the records.
  const std::string chain_no_size = BtChain(3, "");
  OctomapLimits lax;
  lax.require_size = false;
  OctomapTreeSummary s;
  ASSERT_TRUE(ValidateOctomap(chain_no_size, lax, &h, &s).ok());
  EXPECT_FALSE(h.has_size);
  EXPECT_EQ(s.nodes, 5u);
  EXPECT_EQ(ValidateOctomap(chain_no_size.substr(0, chain_no_size.size() - 1), lax, &h).code(),
            StatusCode::kCorrupt);
  EXPECT_EQ(ValidateOctomap(chain_no_size, OctomapLimits{}, &h).code(), StatusCode::kCorrupt);
}

TEST(InteropOctomapFormat, RootWithoutChildrenIsOneOccupiedLeafAndSizeZeroIsEmpty) {
  OctomapTreeSummary s;
  const auto root = WalkedLeaves(BtFile("id OcTree\nsize 1\nres 0.1\n", {0x00, 0x00}), &s);
  EXPECT_EQ(s.nodes, 1u);
  ASSERT_EQ(root.size(), 1u);
  EXPECT_EQ(*root.begin(), LeafTuple(0, 0, 0, 0, true, 0.0f));
  // liboctomap agrees: one node, a leaf, occupied.
  octomap::OcTree tree(0.1);
  std::istringstream in(BtFile("id OcTree\nsize 1\nres 0.1\n", {0x00, 0x00}));
  ASSERT_TRUE(tree.readBinary(in));
  EXPECT_EQ(LiboctomapLeaves(tree, false), root);

  const auto none = WalkedLeaves(BtFile("id OcTree\nsize 0\nres 0.1\n", {}), &s);
  EXPECT_EQ(s.nodes, 0u);
  EXPECT_TRUE(none.empty());
}

TEST(InteropOctomapFormat, MaxFileBytesCoversTheLargestTree) {
  OctomapLimits l;
  l.max_nodes = 100;
  l.max_header_bytes = 1000;
  EXPECT_EQ(MaxOctomapFileBytes(l), 1000u + 500u);
}

}  // namespace
}  // namespace voxtrav::interop

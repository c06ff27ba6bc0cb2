// Builders of OctoMap files as bytes for the interop tests: crafted headers and tree records, and
// trees written by liboctomap itself.
#pragma once

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>

#include "voxtrav/common/status.hpp"

namespace voxtrav::interop::test {

// A crafted file and how it must be refused: the code and a substring of the reason.
struct Refusal {
  const char* what;
  std::string bytes;
  StatusCode code;
  std::string reason;
};

inline void ExpectRefused(const Refusal& c, const Status& st) {
  EXPECT_EQ(st.code(), c.code) << c.what << ": " << st.message();
  EXPECT_NE(std::string(st.message()).find(c.reason), std::string::npos)
      << c.what << ": '" << st.message() << "' lacks '" << c.reason << "'";
}

// "# Octomap OcTree binary file\n" + `lines` + "data\n" + the record bytes.
inline std::string BtFile(const std::string& lines, std::initializer_list<std::uint8_t> records) {
  std::string s = "# Octomap OcTree binary file\n" + lines + "data\n";
  for (std::uint8_t b : records) s.push_back(static_cast<char>(b));
  return s;
}

// One .ot node record: log-odds (native float) and the child-existence byte.
inline std::string OtRecord(float log_odds, std::uint8_t children) {
  std::string s(sizeof(float) + 1, '\0');
  std::memcpy(&s[0], &log_odds, sizeof(float));
  s[sizeof(float)] = static_cast<char>(children);
  return s;
}

inline std::string OtHeader(const std::string& lines) {
  return "# Octomap OcTree file\n" + lines + "data\n";
}

// A .bt chain from the root down child 0 through `inner_levels` inner nodes (depths 1 ..
// inner_levels), the last holding one occupied leaf (child 0): nodes = inner_levels + 2.
inline std::string BtChain(int inner_levels, const std::string& size_line) {
  std::string s = "# Octomap OcTree binary file\nid OcTree\n" + size_line + "res 0.1\ndata\n";
  for (int d = 0; d < inner_levels; ++d) s += std::string("\x03\x00", 2);  // child 0 inner
  s += std::string("\x02\x00", 2);                                          // child 0 occupied
  return s;
}

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// A small tree with occupied and free leaves at full depth and pruned blocks (coarser leaves),
// deterministic for `seed`.
inline void FillTree(octomap::OcTree* tree, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (int i = 0; i < 1500; ++i) {
    tree->updateNode(octomap::point3d(u(rng), u(rng), u(rng) * 0.3f), (i % 3) != 0);
  }
  const double r = tree->getResolution();
  for (int x = 0; x < 16; ++x) {  // a 16^3 occupied block aligned to 16 keys: prunes to one leaf
    for (int y = 0; y < 16; ++y) {
      for (int z = 0; z < 16; ++z) {
        tree->updateNode(octomap::point3d(static_cast<float>((x + 0.5) * r + 4.0 * 16 * r),
                                          static_cast<float>((y + 0.5) * r),
                                          static_cast<float>((z + 0.5) * r)),
                         true);
      }
    }
  }
  tree->updateInnerOccupancy();
  tree->prune();
}

inline std::string WriteBt(octomap::OcTree* tree) {
  std::ostringstream out;
  tree->writeBinary(out);
  return out.str();
}

inline std::string WriteOt(const octomap::OcTree& tree) {
  std::ostringstream out;
  tree.write(out);
  return out.str();
}

}  // namespace voxtrav::interop::test

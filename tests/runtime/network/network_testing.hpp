// Small model architectures, random model files and inputs for the network tests
// (tests/runtime/network, tests/model_export). A 16 x 16 x 8 window.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "voxtrav/kernels/coords.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace voxtrav::network::testing {

using Key = std::array<int, 3>;
namespace w = voxtrav::weights;

// paper_like: kernel 4 everywhere, skips on the two coarsest levels (M2-style); otherwise mixed
// kernels and a 4-channel head.
inline w::Architecture Small(const std::string& mode, bool paper_like) {
  w::Architecture a;
  a.input_dims = {16, 16, 8};
  a.mode = mode;
  if (paper_like) {  // kernel 4 everywhere, skips on the two coarsest levels (M2-style)
    a.encoder_channels = {4, 8, 16};
    a.encoder_kernel = {4, 4, 4};
    a.encoder_stride = {2, 2, 2};
    a.decoder_channels = {8, 4, 4};
    a.decoder_kernel = {4, 4, 4};
    a.decoder_skip = {1, 1, 0};
  } else {
    a.encoder_channels = {2, 4};
    a.encoder_kernel = {2, 3};
    a.encoder_stride = {2, 2};
    a.decoder_channels = {2, 3};
    a.decoder_kernel = {2, 4};
    a.decoder_skip = {1, 0};
    a.output_channels = 4;
    a.output_meaning = "motion_direction";
  }
  return a;
}

inline std::unique_ptr<w::ModelFile> MakeModel(const w::Architecture& a, std::uint64_t seed) {
  w::ModelWriter writer;
  EXPECT_TRUE(w::GenerateRandomModel(a, seed, &writer).ok());
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(writer.Serialize(&bytes).ok());
  std::unique_ptr<w::ModelFile> f;
  const Status s = w::ModelFile::FromBytes(bytes.data(), bytes.size(), &f);
  EXPECT_TRUE(s.ok()) << s.message();
  return f;
}

inline std::vector<kernels::Coord> RandomInput(std::uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::set<Key> keys;
  // A ground plane with a box on it plus scattered points: dense and sparse neighbourhoods.
  for (int x = 0; x < 16; ++x) for (int y = 0; y < 16; ++y) if (rng() % 3 == 0) keys.insert({x, y, 1});
  for (int x = 5; x < 9; ++x) for (int y = 6; y < 9; ++y) for (int z = 2; z < 6; ++z) keys.insert({x, y, z});
  while (static_cast<int>(keys.size()) < count) {
    keys.insert({static_cast<int>(rng() % 16), static_cast<int>(rng() % 16), static_cast<int>(rng() % 8)});
  }
  std::vector<kernels::Coord> out;
  for (const Key& k : keys) out.push_back({k[0], k[1], k[2]});
  return out;
}

}  // namespace voxtrav::network::testing

// ModelFile / ModelWriter: round trips, the architecture rules, and the corrupt-file matrix
// (truncated, bad magic, newer versions, checksum mismatches, shape and dtype mismatches, NaN/Inf,
// absurd sizes, overlaps): each is refused with a message naming the field or offset.
#include <gtest/gtest.h>
#include <xxhash.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "voxtrav/weights_format/model_file.hpp"
#include "temp_path.hpp"

namespace voxtrav::weights {
namespace {

Architecture Tiny(const std::string& mode = "fp32") {
  Architecture a;
  a.input_dims = {16, 16, 8};
  a.encoder_channels = {2, 4};
  a.encoder_kernel = {2, 3};
  a.encoder_stride = {2, 2};
  a.decoder_channels = {2, 3};
  a.decoder_kernel = {2, 4};
  a.decoder_skip = {1, 0};
  a.mode = mode;
  return a;
}

std::vector<std::uint8_t> Generate(const Architecture& a, std::uint64_t seed = 7) {
  ModelWriter w;
  EXPECT_TRUE(GenerateRandomModel(a, seed, &w).ok());
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(w.Serialize(&bytes).ok());
  return bytes;
}

template <typename T>
T At(const std::vector<std::uint8_t>& b, std::size_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}
template <typename T>
void Poke(std::vector<std::uint8_t>* b, std::size_t off, T v) {
  std::memcpy(b->data() + off, &v, sizeof(T));
}

// Recomputes the header checksum so a test reaches the check after it.
void Reseal(std::vector<std::uint8_t>* b) {
  const auto header_size = At<std::uint32_t>(*b, 16);
  Poke<std::uint64_t>(b, 56, 0);
  Poke<std::uint64_t>(b, 56, XXH64(b->data(), header_size, 0));
}

// Offset of the tensor table entry named `name`.
std::size_t EntryOf(const std::vector<std::uint8_t>& b, const std::string& name) {
  std::size_t pos = 64;
  const auto meta = At<std::uint32_t>(b, 20);
  for (std::uint32_t e = 0; e < meta; ++e) {
    pos = (pos + 8 + At<std::uint16_t>(b, pos) + At<std::uint32_t>(b, pos + 4) + 7) / 8 * 8;
  }
  const auto tensors = At<std::uint32_t>(b, 24);
  for (std::uint32_t e = 0; e < tensors; ++e) {
    const auto n = At<std::uint16_t>(b, pos);
    if (std::string(reinterpret_cast<const char*>(b.data() + pos + 64), n) == name) return pos;
    pos = (pos + 64 + n + 4 * At<std::uint32_t>(b, pos + 4) + 7) / 8 * 8;
  }
  ADD_FAILURE() << "no tensor " << name;
  return 0;
}

Status Load(const std::vector<std::uint8_t>& b, std::unique_ptr<ModelFile>* f = nullptr) {
  std::unique_ptr<ModelFile> local;
  return ModelFile::FromBytes(b.data(), b.size(), f != nullptr ? f : &local);
}

void ExpectRejected(const std::vector<std::uint8_t>& b, StatusCode code, const std::string& needle) {
  const Status s = Load(b);
  ASSERT_FALSE(s.ok()) << "accepted a file that should fail with '" << needle << "'";
  EXPECT_EQ(s.code(), code) << s.message();
  EXPECT_NE(std::string(s.message()).find(needle), std::string::npos) << s.message();
}

TEST(ModelFile, RoundTripKeepsArchitectureTensorsAndMetadata) {
  for (const char* mode : {"fp32", "int8"}) {
    const Architecture a = Tiny(mode);
    ModelWriter w;
    ASSERT_TRUE(GenerateRandomModel(a, 3, &w).ok());
    w.SetString("provenance.dataset", "unit test");
    w.SetDoubles("provenance.metric.iou", {0.5, 0.75});
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(w.Serialize(&bytes).ok());
    std::unique_ptr<ModelFile> f;
    const Status s = Load(bytes, &f);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(f->architecture().encoder_channels, a.encoder_channels);
    EXPECT_EQ(f->architecture().decoder_skip, a.decoder_skip);
    EXPECT_EQ(f->architecture().mode, mode);
    EXPECT_EQ(f->tensors().size(), ExpectedTensors(a).size());
    ASSERT_NE(f->FindMeta("provenance.dataset"), nullptr);
    EXPECT_EQ(f->FindMeta("provenance.dataset")->s, "unit test");
    EXPECT_EQ(f->FindMeta("provenance.metric.iou")->doubles, (std::vector<double>{0.5, 0.75}));
    for (const auto& t : f->tensors()) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(t.data) % kDataAlignment, 0u) << t.name;
    }
    const TensorView* w0 = f->FindTensor("enc0.weight");
    ASSERT_NE(w0, nullptr);
    EXPECT_EQ(w0->dtype, std::string(mode) == "int8" ? DType::kI8 : DType::kF32);
    EXPECT_EQ(w0->dims[0], 2u);
    EXPECT_EQ(w0->dims[1], 8u);  // kernel 2: 2^3 offsets
    EXPECT_EQ(w0->dims[2], 1u);
    EXPECT_EQ(w0->scales.size(), std::string(mode) == "int8" ? 2u : 0u);
    // Same seed, same bytes; another seed, other weights.
    EXPECT_EQ(Generate(a, 3), Generate(a, 3));
    EXPECT_NE(Generate(a, 3), Generate(a, 4));
  }
}

TEST(ModelFile, ExactValuesSurviveTheRoundTrip) {
  Architecture a = Tiny();
  ModelWriter w;
  w.SetArchitecture(a);
  float next = 0.25f;
  std::vector<float> first;
  for (const TensorSpec& spec : ExpectedTensors(a)) {
    std::uint64_t n = 1;
    for (auto d : spec.shape) n *= d;
    std::vector<float> v(n);
    for (auto& x : v) x = (next += 0.5f);
    if (first.empty()) first = v;
    w.AddF32(spec.name, spec.shape, v);
  }
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(w.Serialize(&bytes).ok());
  std::unique_ptr<ModelFile> f;
  ASSERT_TRUE(Load(bytes, &f).ok());
  const TensorView* t = f->FindTensor("enc0.weight");
  ASSERT_EQ(t->elements(), first.size());
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(t->f32()[i], first[i]);
}

TEST(ModelFile, OpenMapsAFileAndNamesMissingFiles) {
  const std::string path = voxtrav::test::TempPath("voxtrav_model_test.vxw");
  ModelWriter w;
  ASSERT_TRUE(GenerateRandomModel(Tiny("int8"), 1, &w).ok());
  ASSERT_TRUE(w.WriteFile(path).ok());
  std::unique_ptr<ModelFile> f;
  const Status s = ModelFile::Open(path, &f);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(f->architecture().mode, "int8");
  const Status missing = ModelFile::Open(path + ".nope", &f);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(missing.message()).find(".nope"), std::string::npos);
  std::remove(path.c_str());
}

TEST(ModelFileCorrupt, TruncatedAtEveryRegion) {
  const auto good = Generate(Tiny());
  for (std::size_t keep : {std::size_t{0}, std::size_t{10}, std::size_t{63}, std::size_t{64},
                           std::size_t{200}, good.size() / 2, good.size() - 1}) {
    std::vector<std::uint8_t> b(good.begin(), good.begin() + static_cast<long>(keep));
    const Status s = Load(b);
    EXPECT_FALSE(s.ok()) << "truncated to " << keep;
    EXPECT_EQ(s.code(), StatusCode::kCorrupt) << s.message();
  }
  std::vector<std::uint8_t> b(good.begin(), good.end() - 64);
  ExpectRejected(b, StatusCode::kCorrupt, "truncated");
}

TEST(ModelFileCorrupt, BadMagic) {
  auto b = Generate(Tiny());
  b[3] = 'x';
  ExpectRejected(b, StatusCode::kCorrupt, "bad magic at offset 0");
}

TEST(ModelFileCorrupt, NewerMajorVersionsAreRefusedAndSaySo) {
  auto b = Generate(Tiny());
  Poke<std::uint16_t>(&b, 8, 2);
  Reseal(&b);
  ExpectRejected(b, StatusCode::kUnsupported, "file format 2.0 (offset 8) is newer than this reader's 1.x");
  b = Generate(Tiny());
  Poke<std::uint16_t>(&b, 12, 3);
  Reseal(&b);
  ExpectRejected(b, StatusCode::kUnsupported, "quantization scheme 3.0 (offset 12) is newer");
  b = Generate(Tiny());
  Poke<std::uint16_t>(&b, 10, 9);  // a newer minor is fine
  Reseal(&b);
  EXPECT_TRUE(Load(b).ok());
}

TEST(ModelFileCorrupt, HeaderChecksumMismatch) {
  auto b = Generate(Tiny());
  b[70] ^= 1;  // inside the first metadata entry
  ExpectRejected(b, StatusCode::kCorrupt, "header checksum mismatch (offset 56");
}

TEST(ModelFileCorrupt, TensorChecksumMismatchNamesTensorAndOffset) {
  auto b = Generate(Tiny());
  const std::size_t e = EntryOf(b, "dec1.weight");
  const auto offset = At<std::uint64_t>(b, e + 40);
  b[offset + 5] ^= 0x40;
  ExpectRejected(b, StatusCode::kCorrupt,
                 "tensor 'dec1.weight' data at offset " + std::to_string(offset) + ": checksum mismatch");
}

TEST(ModelFileCorrupt, ShapeMismatchAgainstTheArchitecture) {
  Architecture a = Tiny();
  ModelWriter w;
  ASSERT_TRUE(GenerateRandomModel(a, 1, &w).ok());
  w.AddF32("extra.weight", {1}, {1.0f});
  std::vector<std::uint8_t> b;
  ASSERT_TRUE(w.Serialize(&b).ok());
  ExpectRejected(b, StatusCode::kInvalidArgument, "tensor 'extra.weight'");

  // A writer that disagrees with the architecture: enc1 with 3 input channels instead of 2.
  ModelWriter bad;
  bad.SetArchitecture(a);
  for (const TensorSpec& spec : ExpectedTensors(a)) {
    auto shape = spec.shape;
    if (spec.name == "enc1.weight") shape[2] = 3;
    std::uint64_t n = 1;
    for (auto d : shape) n *= d;
    bad.AddF32(spec.name, shape, std::vector<float>(n, 0.1f));
  }
  ASSERT_TRUE(bad.Serialize(&b).ok());
  ExpectRejected(b, StatusCode::kInvalidArgument, "tensor 'enc1.weight'");
  ExpectRejected(b, StatusCode::kInvalidArgument, "has shape 4x27x3, the architecture needs 4x27x2");
}

TEST(ModelFileCorrupt, MissingTensorAndWrongDtypeForTheMode) {
  for (const char* mode : {"fp32", "int8"}) {
    Architecture a = Tiny(mode);
    ModelWriter w;
    w.SetArchitecture(a);
    for (const TensorSpec& spec : ExpectedTensors(a)) {
      if (spec.name == "head.bias") continue;
      std::uint64_t n = 1;
      for (auto d : spec.shape) n *= d;
      w.AddF32(spec.name, spec.shape, std::vector<float>(n, 0.5f));
    }
    std::vector<std::uint8_t> b;
    ASSERT_TRUE(w.Serialize(&b).ok());
    if (std::string(mode) == "fp32") {
      ExpectRejected(b, StatusCode::kInvalidArgument,
                     "tensor 'head.bias' required by the architecture is missing");
    } else {
      ExpectRejected(b, StatusCode::kInvalidArgument,
                     "tensor 'enc0.weight' is f32, quant.mode 'int8' needs i8");
    }
  }
}

TEST(ModelFileCorrupt, NaNOrInfWeightsAndScales) {
  Architecture a = Tiny();
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    ModelWriter w;
    w.SetArchitecture(a);
    for (const TensorSpec& spec : ExpectedTensors(a)) {
      std::uint64_t n = 1;
      for (auto d : spec.shape) n *= d;
      std::vector<float> v(n, 0.5f);
      if (spec.name == "dec0.bias") v[1] = bad;
      w.AddF32(spec.name, spec.shape, v);
    }
    std::vector<std::uint8_t> b;
    ASSERT_TRUE(w.Serialize(&b).ok());
    ExpectRejected(b, StatusCode::kCorrupt, "tensor 'dec0.bias' element 1 at offset");
  }
  auto b = Generate(Tiny("int8"));
  const std::size_t e = EntryOf(b, "enc1.weight");
  Poke<float>(&b, e + 64 + std::strlen("enc1.weight") + 4, std::numeric_limits<float>::infinity());
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "tensor 'enc1.weight': scale[1] at offset");
}

TEST(ModelFileCorrupt, AbsurdSizesAndCounts) {
  auto b = Generate(Tiny());
  const std::size_t e = EntryOf(b, "enc0.weight");
  Poke<std::uint64_t>(&b, e + 8, std::uint64_t{1} << 40);
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "makes more than 2^28 elements");

  b = Generate(Tiny());
  Poke<std::uint64_t>(&b, EntryOf(b, "enc0.bias") + 40, std::uint64_t{1} << 62);
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "outside the data section");

  b = Generate(Tiny());
  Poke<std::uint32_t>(&b, 24, 1000000);
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "tensor_count 1000000 (offset 24)");

  b = Generate(Tiny());
  Poke<std::uint32_t>(&b, 16, 0xFFFFFFF0u);
  ExpectRejected(b, StatusCode::kCorrupt, "header_size 4294967280 (offset 16)");

  b = Generate(Tiny());
  Poke<std::uint32_t>(&b, 64 + 4, 0x7FFFFFFF);  // first metadata value_size
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "metadata entry 0 at offset 64");
}

TEST(ModelFileCorrupt, OverlappingTensors) {
  auto b = Generate(Tiny());
  const std::size_t e0 = EntryOf(b, "enc0.weight");
  const std::size_t e1 = EntryOf(b, "enc0.bias");
  // Point enc0.bias at enc0.weight's data (same bytes count matters not: checksum follows).
  const auto off = At<std::uint64_t>(b, e0 + 40);
  Poke<std::uint64_t>(&b, e1 + 40, off);
  Poke<std::uint64_t>(&b, e1 + 56, XXH64(b.data() + off, At<std::uint64_t>(b, e1 + 48), 0));
  Reseal(&b);
  ExpectRejected(b, StatusCode::kCorrupt, "overlap");
}

TEST(ModelFileArchitecture, RulesNameTheKey) {
  Architecture a = Tiny();
  a.decoder_skip = {1, 1};
  EXPECT_NE(std::string(a.Validate().message()).find("arch.decoder.skip[1] = 1"), std::string::npos);
  a = Tiny();
  a.decoder_channels = {3, 3};
  EXPECT_NE(std::string(a.Validate().message()).find("arch.decoder.channels[0] (3) == arch.encoder.channels[0] (2)"),
            std::string::npos);
  a = Tiny();
  a.output_channels = 18;
  EXPECT_NE(std::string(a.Validate().message()).find("arch.output.channels = 18"), std::string::npos);
  a.output_meaning = "orientation";
  EXPECT_TRUE(a.Validate().ok());
  a = Tiny();
  a.encoder_kernel = {5, 2};
  EXPECT_FALSE(a.Validate().ok());
  a = Tiny();
  a.mode = "int4";
  EXPECT_FALSE(a.Validate().ok());
  // The paper's M1 and M2 skip layouts are both expressible on its channels.
  Architecture paper;
  EXPECT_TRUE(paper.Validate().ok());
  paper.decoder_skip = {1, 1, 1, 1, 0};
  EXPECT_TRUE(paper.Validate().ok());
}

TEST(ModelFileArchitecture, MissingActivationScaleInInt8) {
  Architecture a = Tiny("int8");
  ModelWriter w;
  ASSERT_TRUE(GenerateRandomModel(a, 1, &w).ok());
  w.SetDouble("quant.dec1.output_scale", 0.0);
  std::vector<std::uint8_t> b;
  ASSERT_TRUE(w.Serialize(&b).ok());
  ExpectRejected(b, StatusCode::kInvalidArgument, "quant.dec1.output_scale");
}

}  // namespace
}  // namespace voxtrav::weights

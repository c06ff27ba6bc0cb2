// Reading and writing voxtrav model files (`.vxw`), as specified in weights_format/SPEC.md.
//
// Load: ModelFile::Open maps a file read-only (mmap) and validates every field of it before it
// returns: header, versions, checksums (header and every tensor), bounds and alignment of every
// entry, finiteness of floats, the architecture described by the metadata, and that the tensor set
// is exactly the one the architecture implies, with the right dtypes and shapes. A failure returns
// a Status naming the field and the file offset at fault; nothing is half-loaded.
//
// Ownership: a ModelFile owns its mapping; TensorView pointers stay valid for its lifetime.
// Thread-safety: a loaded ModelFile is immutable; its const calls may run concurrently.
// Allocation: Open/Parse and ModelWriter allocate (set-up only); the accessors do not.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/common/window_geometry.hpp"

namespace voxtrav::weights {

inline constexpr char kMagic[8] = {'V', 'O', 'X', 'T', 'R', 'A', 'V', 'W'};
inline constexpr std::uint16_t kFormatMajor = 1;
inline constexpr std::uint16_t kFormatMinor = 0;
inline constexpr std::uint16_t kQuantMajor = 1;
inline constexpr std::uint16_t kQuantMinor = 0;
inline constexpr std::size_t kHeaderBytes = 64;
inline constexpr std::size_t kDataAlignment = 64;
inline constexpr std::uint32_t kMaxHeaderSize = 16u << 20;
inline constexpr std::uint32_t kMaxEntries = 4096;
inline constexpr std::uint32_t kMaxValueSize = 1u << 20;
inline constexpr std::uint64_t kMaxElements = std::uint64_t{1} << 28;
inline constexpr int kMaxLevels = 8;

enum class DType : std::uint8_t { kF32 = 1, kI8 = 2, kI32 = 3 };
std::size_t DTypeSize(DType dtype) noexcept;  // 0 for values that are not a dtype
const char* DTypeName(DType dtype) noexcept;

enum class MetaType : std::uint8_t { kInt = 1, kDouble = 2, kString = 3, kInts = 4, kDoubles = 5 };

struct MetaValue {
  MetaType type = MetaType::kInt;
  std::int64_t i = 0;
  double d = 0.0;
  std::string s;
  std::vector<std::int64_t> ints;
  std::vector<double> doubles;
};

struct MetaEntry {
  std::string key;
  MetaValue value;
  std::uint64_t file_offset = 0;  // of the entry
};

// The network described by the `arch.*` and `quant.mode` keys (SPEC.md section 3).
struct Architecture {
  std::array<int, 3> input_dims{kWindowNx, kWindowNy, kWindowNz};  // voxels (x, y, z)
  double resolution_m = 0.1;
  int input_channels = 1;
  std::vector<int> encoder_channels{8, 16, 32, 64, 128};
  std::vector<int> encoder_kernel{4, 4, 4, 4, 4};
  std::vector<int> encoder_stride{2, 2, 2, 2, 2};
  std::vector<int> decoder_channels{64, 32, 16, 8, 8};
  // Generative transposed kernel 2 by default: the children of each voxel exactly (GSDN's choice,
  // and the shape of the MinkowskiEngine baseline in REFERENCE.md); 4 is supported.
  std::vector<int> decoder_kernel{2, 2, 2, 2, 2};
  std::vector<int> decoder_skip{1, 1, 0, 0, 0};  // the paper's M2
  double prune_threshold = 0.0;
  int output_channels = 1;
  std::string output_meaning = "total";
  std::string activation = "elu";
  std::string mode = "fp32";  // "fp32" | "int8"

  int levels() const noexcept { return static_cast<int>(encoder_channels.size()); }
  bool int8() const noexcept { return mode == "int8"; }
  // Every rule of SPEC.md section 3; the error names the key.
  Status Validate() const;
};

// One tensor the architecture requires (SPEC.md section 4).
struct TensorSpec {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<std::uint64_t> shape;
  bool per_channel_scales = false;  // int8 weights
};
// The exact tensor set for `arch` (which must be valid), in a stable order: enc0..encL-1,
// dec0..decL-1 (weight, bias, prune.weight, prune.bias), head.
std::vector<TensorSpec> ExpectedTensors(const Architecture& arch);
// Layer names in the same order ("enc0", ..., "dec0", "dec0.prune", ..., "head").
std::vector<std::string> LayerNames(const Architecture& arch);

struct TensorView {
  std::string name;
  DType dtype = DType::kF32;
  int rank = 0;
  std::array<std::uint64_t, 4> dims{};
  const void* data = nullptr;         // 64-byte aligned, inside the mapping
  std::uint64_t size_bytes = 0;
  std::vector<float> scales;          // per-output-channel scales (int8 weights), else empty
  std::uint64_t file_offset = 0;      // of the data
  std::uint64_t elements() const noexcept;
  const float* f32() const noexcept { return static_cast<const float*>(data); }
  const std::int8_t* i8() const noexcept { return static_cast<const std::int8_t*>(data); }
  const std::int32_t* i32() const noexcept { return static_cast<const std::int32_t*>(data); }
};

class ModelFile {
 public:
  // Maps and validates `path`. kNotFound / kIoError for file problems, kCorrupt for damage,
  // kUnsupported for a newer major version, kInvalidArgument for an inconsistent architecture.
  static Status Open(const std::string& path, std::unique_ptr<ModelFile>* out);
  // Validates a copy of `bytes` (for tests and fuzzing; same checks as Open).
  static Status FromBytes(const std::uint8_t* bytes, std::size_t size,
                          std::unique_ptr<ModelFile>* out);

  ~ModelFile();
  ModelFile(const ModelFile&) = delete;
  ModelFile& operator=(const ModelFile&) = delete;

  const Architecture& architecture() const noexcept { return arch_; }
  const std::vector<TensorView>& tensors() const noexcept { return tensors_; }
  const std::vector<MetaEntry>& metadata() const noexcept { return meta_; }
  // nullptr if absent.
  const TensorView* FindTensor(std::string_view name) const noexcept;
  const MetaValue* FindMeta(std::string_view key) const noexcept;
  std::uint16_t format_major() const noexcept { return format_major_; }
  std::uint16_t format_minor() const noexcept { return format_minor_; }
  std::uint16_t quant_major() const noexcept { return quant_major_; }
  std::uint16_t quant_minor() const noexcept { return quant_minor_; }
  std::uint64_t file_size() const noexcept { return size_; }

 private:
  ModelFile() = default;
  Status Parse();

  const std::uint8_t* bytes_ = nullptr;
  std::uint64_t size_ = 0;
  void* mapping_ = nullptr;                 // mmap'd (Open) ...
  std::unique_ptr<std::uint8_t[]> owned_;   // ... or owned, 64-byte aligned inside (FromBytes)
  std::uint16_t format_major_ = 0, format_minor_ = 0, quant_major_ = 0, quant_minor_ = 0;
  std::vector<MetaEntry> meta_;
  std::vector<TensorView> tensors_;
  Architecture arch_;
};

// Builds a model file in memory. Set-up code only: every call allocates.
class ModelWriter {
 public:
  void SetInt(const std::string& key, std::int64_t v);
  void SetDouble(const std::string& key, double v);
  void SetString(const std::string& key, const std::string& v);
  void SetInts(const std::string& key, const std::vector<std::int64_t>& v);
  void SetDoubles(const std::string& key, const std::vector<double>& v);
  // Writes every `arch.*` key and `quant.mode`.
  void SetArchitecture(const Architecture& arch);

  void AddF32(const std::string& name, const std::vector<std::uint64_t>& dims,
              const std::vector<float>& values);
  void AddI8(const std::string& name, const std::vector<std::uint64_t>& dims,
             const std::vector<std::int8_t>& values, const std::vector<float>& scales);
  void AddI32(const std::string& name, const std::vector<std::uint64_t>& dims,
              const std::vector<std::int32_t>& values);

  // Lays out and checksums the file. Fails on malformed keys, names, shapes or sizes (it does not
  // check the architecture: ModelFile does, so a writer can also produce test files).
  Status Serialize(std::vector<std::uint8_t>* out) const;
  // Serialize, then write to `path` atomically (temporary file + rename).
  Status WriteFile(const std::string& path) const;

 private:
  struct Tensor {
    std::string name;
    DType dtype;
    std::vector<std::uint64_t> dims;
    std::vector<std::uint8_t> bytes;
    std::vector<float> scales;
  };
  void Set(const std::string& key, MetaValue v);
  std::vector<MetaEntry> meta_;
  std::vector<Tensor> tensors_;
};

// Fills `writer` with the architecture and random, well-formed weights for it (He-style scaled
// normal weights; in int8 mode symmetric per-channel quantized weights, i32 biases and activation
// scales). Deterministic per seed. For tests and benchmarks.
Status GenerateRandomModel(const Architecture& arch, std::uint64_t seed, ModelWriter* writer);

}  // namespace voxtrav::weights

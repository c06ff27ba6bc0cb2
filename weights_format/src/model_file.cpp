#include "voxtrav/weights_format/model_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numeric>
#include <random>

namespace voxtrav::weights {
namespace {

using C = StatusCode;

std::uint64_t Pad(std::uint64_t n, std::uint64_t a) { return (n + a - 1) / a * a; }

template <typename T>
T Get(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <typename T>
void Put(std::vector<std::uint8_t>* out, std::size_t at, T v) {
  std::memcpy(out->data() + at, &v, sizeof(T));
}

bool ValidName(std::string_view s) {
  if (s.empty() || s.size() > 255) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
  });
}

std::string Quoted(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 64)) out += (c >= 32 && c < 127) ? c : '?';
  return out;
}

const char* MetaTypeName(MetaType t) {
  switch (t) {
    case MetaType::kInt: return "i64";
    case MetaType::kDouble: return "f64";
    case MetaType::kString: return "string";
    case MetaType::kInts: return "i64 array";
    case MetaType::kDoubles: return "f64 array";
  }
  return "unknown";
}

}  // namespace

std::size_t DTypeSize(DType dtype) noexcept {
  switch (dtype) {
    case DType::kF32: return 4;
    case DType::kI8: return 1;
    case DType::kI32: return 4;
  }
  return 0;
}

const char* DTypeName(DType dtype) noexcept {
  switch (dtype) {
    case DType::kF32: return "f32";
    case DType::kI8: return "i8";
    case DType::kI32: return "i32";
  }
  return "unknown";
}

std::uint64_t TensorView::elements() const noexcept {
  std::uint64_t n = 1;
  for (int i = 0; i < rank; ++i) n *= dims[static_cast<std::size_t>(i)];
  return n;
}

// ---------------------------------------------------------------------------------------------
// Architecture

Status Architecture::Validate() const {
  const int n = levels();
  if (n < 1 || n > kMaxLevels) {
    return Status::Error(C::kInvalidArgument, "arch.encoder.channels has {} levels, not 1..{}", n,
                         kMaxLevels);
  }
  const auto same = [n](const std::vector<int>& v) { return static_cast<int>(v.size()) == n; };
  if (!same(encoder_kernel) || !same(encoder_stride) || !same(decoder_channels) ||
      !same(decoder_kernel) || !same(decoder_skip)) {
    return Status::Error(C::kInvalidArgument,
                         "arch.encoder.kernel/stride and arch.decoder.channels/kernel/skip must "
                         "each have {} entries (one per level)",
                         n);
  }
  for (int i = 0; i < 3; ++i) {
    if (input_dims[static_cast<std::size_t>(i)] < 1 || input_dims[static_cast<std::size_t>(i)] > 1024) {
      return Status::Error(C::kInvalidArgument, "arch.input.dims[{}] = {} is outside 1..1024", i,
                           input_dims[static_cast<std::size_t>(i)]);
    }
  }
  if (!(std::isfinite(resolution_m) && resolution_m > 0.0 && resolution_m <= 10.0)) {
    return Status::Error(C::kInvalidArgument, "arch.input.resolution_m = {} is not in (0, 10]",
                         resolution_m);
  }
  if (input_channels < 1 || input_channels > 1024) {
    return Status::Error(C::kInvalidArgument, "arch.input.channels = {} is outside 1..1024",
                         input_channels);
  }
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (encoder_channels[u] < 1 || encoder_channels[u] > 1024) {
      return Status::Error(C::kInvalidArgument, "arch.encoder.channels[{}] = {} is outside 1..1024",
                           i, encoder_channels[u]);
    }
    if (encoder_kernel[u] < 2 || encoder_kernel[u] > 4) {
      return Status::Error(C::kInvalidArgument, "arch.encoder.kernel[{}] = {} is not 2, 3 or 4", i,
                           encoder_kernel[u]);
    }
    if (encoder_stride[u] != 2) {
      return Status::Error(C::kInvalidArgument, "arch.encoder.stride[{}] = {} is not 2", i,
                           encoder_stride[u]);
    }
    if (decoder_channels[u] < 1 || decoder_channels[u] > 1024) {
      return Status::Error(C::kInvalidArgument, "arch.decoder.channels[{}] = {} is outside 1..1024",
                           i, decoder_channels[u]);
    }
    if (decoder_kernel[u] != 2 && decoder_kernel[u] != 4) {
      return Status::Error(C::kInvalidArgument, "arch.decoder.kernel[{}] = {} is not 2 or 4", i,
                           decoder_kernel[u]);
    }
    if (decoder_skip[u] != 0 && decoder_skip[u] != 1) {
      return Status::Error(C::kInvalidArgument, "arch.decoder.skip[{}] = {} is not 0 or 1", i,
                           decoder_skip[u]);
    }
    if (decoder_skip[u] == 1) {
      const int partner = n - 2 - i;
      if (partner < 0) {
        return Status::Error(C::kInvalidArgument,
                             "arch.decoder.skip[{}] = 1 but decoder level {} is at the input "
                             "resolution and has no encoder partner",
                             i, i);
      }
      if (decoder_channels[u] != encoder_channels[static_cast<std::size_t>(partner)]) {
        return Status::Error(C::kInvalidArgument,
                             "arch.decoder.skip[{}] = 1 needs arch.decoder.channels[{}] ({}) == "
                             "arch.encoder.channels[{}] ({})",
                             i, i, decoder_channels[u], partner,
                             encoder_channels[static_cast<std::size_t>(partner)]);
      }
    }
  }
  if (!std::isfinite(prune_threshold)) {
    return Status::Error(C::kInvalidArgument, "arch.decoder.prune_threshold is not finite");
  }
  const bool meaning_ok = (output_meaning == "total" && output_channels == 1) ||
                          (output_meaning == "orientation" && output_channels == 18) ||
                          (output_meaning == "motion_direction" && output_channels == 4);
  if (!meaning_ok) {
    return Status::Error(C::kInvalidArgument,
                         "arch.output.channels = {} does not match arch.output.meaning '{}' "
                         "(total: 1, orientation: 18, motion_direction: 4)",
                         output_channels, Quoted(output_meaning));
  }
  if (activation != "elu") {
    return Status::Error(C::kInvalidArgument, "arch.activation '{}' is not 'elu'",
                         Quoted(activation));
  }
  if (mode != "fp32" && mode != "int8") {
    return Status::Error(C::kInvalidArgument, "quant.mode '{}' is not 'fp32' or 'int8'",
                         Quoted(mode));
  }
  return Status::Ok();
}

std::vector<std::string> LayerNames(const Architecture& arch) {
  std::vector<std::string> names;
  for (int i = 0; i < arch.levels(); ++i) names.push_back("enc" + std::to_string(i));
  for (int j = 0; j < arch.levels(); ++j) {
    names.push_back("dec" + std::to_string(j));
    names.push_back("dec" + std::to_string(j) + ".prune");
  }
  names.push_back("head");
  return names;
}

std::vector<TensorSpec> ExpectedTensors(const Architecture& arch) {
  const bool q = arch.int8();
  const DType wt = q ? DType::kI8 : DType::kF32;
  const DType bt = q ? DType::kI32 : DType::kF32;
  std::vector<TensorSpec> out;
  auto layer = [&](const std::string& name, std::uint64_t cout, std::uint64_t kvol,
                   std::uint64_t cin) {
    out.push_back({name + ".weight", wt, {cout, kvol, cin}, q});
    out.push_back({name + ".bias", bt, {cout}, false});
  };
  const int n = arch.levels();
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const std::uint64_t cin =
        i == 0 ? static_cast<std::uint64_t>(arch.input_channels)
               : static_cast<std::uint64_t>(arch.encoder_channels[u - 1]);
    const auto k = static_cast<std::uint64_t>(arch.encoder_kernel[u]);
    layer("enc" + std::to_string(i), static_cast<std::uint64_t>(arch.encoder_channels[u]),
          k * k * k, cin);
  }
  for (int j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::uint64_t cin =
        j == 0 ? static_cast<std::uint64_t>(arch.encoder_channels[static_cast<std::size_t>(n - 1)])
               : static_cast<std::uint64_t>(arch.decoder_channels[u - 1]);
    const auto k = static_cast<std::uint64_t>(arch.decoder_kernel[u]);
    const auto cout = static_cast<std::uint64_t>(arch.decoder_channels[u]);
    const std::string name = "dec" + std::to_string(j);
    layer(name, cout, k * k * k, cin);
    layer(name + ".prune", 1, 1, cout);
  }
  layer("head", static_cast<std::uint64_t>(arch.output_channels), 1,
        static_cast<std::uint64_t>(arch.decoder_channels[static_cast<std::size_t>(n - 1)]));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Reader

ModelFile::~ModelFile() {
  if (mapping_ != nullptr) munmap(mapping_, static_cast<std::size_t>(size_));
}

Status ModelFile::Open(const std::string& path, std::unique_ptr<ModelFile>* out) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    return Status::Error(e == ENOENT ? C::kNotFound : C::kIoError, "cannot open model file '{}': {}",
                         path, std::strerror(e));
  }
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::Error(C::kIoError, "model file '{}' is not a regular file", path);
  }
  std::unique_ptr<ModelFile> f(new ModelFile());
  f->size_ = static_cast<std::uint64_t>(st.st_size);
  if (f->size_ != 0) {
    void* m = mmap(nullptr, static_cast<std::size_t>(f->size_), PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      const int e = errno;
      ::close(fd);
      return Status::Error(C::kIoError, "cannot map model file '{}': {}", path, std::strerror(e));
    }
    f->mapping_ = m;
    f->bytes_ = static_cast<const std::uint8_t*>(m);
  }
  ::close(fd);
  const Status s = f->Parse();
  if (!s.ok()) return s.WithContext(path);
  *out = std::move(f);
  return Status::Ok();
}

Status ModelFile::FromBytes(const std::uint8_t* bytes, std::size_t size,
                            std::unique_ptr<ModelFile>* out) {
  std::unique_ptr<ModelFile> f(new ModelFile());
  f->owned_.reset(new std::uint8_t[size + kDataAlignment]);
  auto addr = reinterpret_cast<std::uintptr_t>(f->owned_.get());
  std::uint8_t* aligned = f->owned_.get() + (Pad(addr, kDataAlignment) - addr);
  if (size != 0) std::memcpy(aligned, bytes, size);
  f->bytes_ = aligned;
  f->size_ = size;
  VOXTRAV_RETURN_IF_ERROR(f->Parse());
  *out = std::move(f);
  return Status::Ok();
}

const TensorView* ModelFile::FindTensor(std::string_view name) const noexcept {
  for (const auto& t : tensors_) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

const MetaValue* ModelFile::FindMeta(std::string_view key) const noexcept {
  for (const auto& m : meta_) {
    if (m.key == key) return &m.value;
  }
  return nullptr;
}

namespace {

// Typed metadata lookups for the architecture; errors name the key.
class Meta {
 public:
  explicit Meta(const ModelFile& f) : f_(f) {}
  Status Int(const char* key, int lo, int hi, int* out) const {
    const MetaValue* v = f_.FindMeta(key);
    if (v == nullptr) return Status::Error(C::kCorrupt, "required metadata key '{}' is missing", key);
    if (v->type != MetaType::kInt) {
      return Status::Error(C::kCorrupt, "metadata '{}' is {}, not i64", key, MetaTypeName(v->type));
    }
    if (v->i < lo || v->i > hi) {
      return Status::Error(C::kInvalidArgument, "metadata '{}' = {} is outside {}..{}", key, v->i,
                           lo, hi);
    }
    *out = static_cast<int>(v->i);
    return Status::Ok();
  }
  Status Double(const char* key, double* out) const {
    const MetaValue* v = f_.FindMeta(key);
    if (v == nullptr) return Status::Error(C::kCorrupt, "required metadata key '{}' is missing", key);
    if (v->type != MetaType::kDouble) {
      return Status::Error(C::kCorrupt, "metadata '{}' is {}, not f64", key, MetaTypeName(v->type));
    }
    *out = v->d;
    return Status::Ok();
  }
  Status String(const char* key, std::string* out) const {
    const MetaValue* v = f_.FindMeta(key);
    if (v == nullptr) return Status::Error(C::kCorrupt, "required metadata key '{}' is missing", key);
    if (v->type != MetaType::kString) {
      return Status::Error(C::kCorrupt, "metadata '{}' is {}, not string", key,
                           MetaTypeName(v->type));
    }
    *out = v->s;
    return Status::Ok();
  }
  Status Ints(const char* key, std::vector<int>* out) const {
    const MetaValue* v = f_.FindMeta(key);
    if (v == nullptr) return Status::Error(C::kCorrupt, "required metadata key '{}' is missing", key);
    if (v->type != MetaType::kInts) {
      return Status::Error(C::kCorrupt, "metadata '{}' is {}, not i64 array", key,
                           MetaTypeName(v->type));
    }
    out->clear();
    for (std::size_t i = 0; i < v->ints.size(); ++i) {
      if (v->ints[i] < -(1 << 20) || v->ints[i] > (1 << 20)) {
        return Status::Error(C::kInvalidArgument, "metadata '{}'[{}] = {} is absurd", key, i,
                             v->ints[i]);
      }
      out->push_back(static_cast<int>(v->ints[i]));
    }
    return Status::Ok();
  }

 private:
  const ModelFile& f_;
};

}  // namespace

Status ModelFile::Parse() {
  const std::uint8_t* b = bytes_;
  const std::uint64_t size = size_;
  if (size < kHeaderBytes) {
    return Status::Error(C::kCorrupt, "file is {} bytes, shorter than the {}-byte header", size,
                         kHeaderBytes);
  }
  if (std::memcmp(b, kMagic, sizeof(kMagic)) != 0) {
    return Status::Error(C::kCorrupt, "bad magic at offset 0 (not a voxtrav model file)");
  }
  format_major_ = Get<std::uint16_t>(b + 8);
  format_minor_ = Get<std::uint16_t>(b + 10);
  quant_major_ = Get<std::uint16_t>(b + 12);
  quant_minor_ = Get<std::uint16_t>(b + 14);
  if (format_major_ > kFormatMajor) {
    return Status::Error(C::kUnsupported,
                         "file format {}.{} (offset 8) is newer than this reader's {}.x",
                         format_major_, format_minor_, kFormatMajor);
  }
  if (format_major_ == 0) {
    return Status::Error(C::kCorrupt, "format_major 0 at offset 8 is not a released version");
  }
  if (quant_major_ > kQuantMajor) {
    return Status::Error(C::kUnsupported,
                         "quantization scheme {}.{} (offset 12) is newer than this reader's {}.x",
                         quant_major_, quant_minor_, kQuantMajor);
  }
  if (quant_major_ == 0) {
    return Status::Error(C::kCorrupt, "quant_major 0 at offset 12 is not a released version");
  }
  const std::uint32_t header_size = Get<std::uint32_t>(b + 16);
  const std::uint32_t meta_count = Get<std::uint32_t>(b + 20);
  const std::uint32_t tensor_count = Get<std::uint32_t>(b + 24);
  const std::uint32_t flags = Get<std::uint32_t>(b + 28);
  const std::uint64_t data_offset = Get<std::uint64_t>(b + 32);
  const std::uint64_t data_size = Get<std::uint64_t>(b + 40);
  const std::uint64_t file_size = Get<std::uint64_t>(b + 48);
  const std::uint64_t header_checksum = Get<std::uint64_t>(b + 56);
  if (header_size < kHeaderBytes || header_size > kMaxHeaderSize || header_size > size) {
    return Status::Error(C::kCorrupt,
                         "header_size {} (offset 16) is outside {}..min({}, file size {})",
                         header_size, kHeaderBytes, kMaxHeaderSize, size);
  }
  if (file_size != size) {
    return Status::Error(C::kCorrupt, "file_size {} (offset 48) != actual size {} (truncated?)",
                         file_size, size);
  }
  {
    std::vector<std::uint8_t> header(b, b + header_size);
    std::memset(header.data() + 56, 0, 8);
    const std::uint64_t actual = XXH64(header.data(), header.size(), 0);
    if (actual != header_checksum) {
      return Status::Error(C::kCorrupt,
                           "header checksum mismatch (offset 56: stored {:016x}, computed {:016x})",
                           header_checksum, actual);
    }
  }
  if (flags != 0) return Status::Error(C::kCorrupt, "flags {} (offset 28) are not 0", flags);
  if (meta_count > kMaxEntries) {
    return Status::Error(C::kCorrupt, "metadata_count {} (offset 20) exceeds {}", meta_count,
                         kMaxEntries);
  }
  if (tensor_count < 1 || tensor_count > kMaxEntries) {
    return Status::Error(C::kCorrupt, "tensor_count {} (offset 24) is outside 1..{}", tensor_count,
                         kMaxEntries);
  }
  if (data_offset != Pad(header_size, kDataAlignment)) {
    return Status::Error(C::kCorrupt, "data_offset {} (offset 32) != pad64(header_size {}) = {}",
                         data_offset, header_size, Pad(header_size, kDataAlignment));
  }
  if (data_size % kDataAlignment != 0 || data_offset > size || data_size != size - data_offset) {
    return Status::Error(C::kCorrupt,
                         "data_size {} (offset 40) is not a multiple of 64 or does not end at the "
                         "file's end ({} - {})",
                         data_size, size, data_offset);
  }

  // Metadata entries.
  std::uint64_t pos = kHeaderBytes;
  meta_.clear();
  for (std::uint32_t e = 0; e < meta_count; ++e) {
    if (pos + 8 > header_size) {
      return Status::Error(C::kCorrupt, "metadata entry {} at offset {} runs past header_size {}",
                           e, pos, header_size);
    }
    const std::uint16_t key_size = Get<std::uint16_t>(b + pos);
    const std::uint8_t type = b[pos + 2];
    const std::uint32_t value_size = Get<std::uint32_t>(b + pos + 4);
    if (key_size < 1 || key_size > 255) {
      return Status::Error(C::kCorrupt, "metadata entry {} at offset {}: key_size {} not 1..255", e,
                           pos, key_size);
    }
    if (type < 1 || type > 5 || b[pos + 3] != 0) {
      return Status::Error(C::kCorrupt, "metadata entry {} at offset {}: type {} is not 1..5", e,
                           pos, type);
    }
    if (value_size > kMaxValueSize || pos + 8 + key_size + value_size > header_size) {
      return Status::Error(C::kCorrupt,
                           "metadata entry {} at offset {}: value_size {} runs past header_size {}",
                           e, pos, value_size, header_size);
    }
    MetaEntry m;
    m.file_offset = pos;
    m.key.assign(reinterpret_cast<const char*>(b + pos + 8), key_size);
    if (!ValidName(m.key)) {
      return Status::Error(C::kCorrupt, "metadata entry {} at offset {}: key '{}' is not [a-z0-9_.]+",
                           e, pos, Quoted(m.key));
    }
    const std::uint8_t* v = b + pos + 8 + key_size;
    m.value.type = static_cast<MetaType>(type);
    const bool scalar = type == 1 || type == 2;
    if ((scalar && value_size != 8) || ((type == 4 || type == 5) && value_size % 8 != 0)) {
      return Status::Error(C::kCorrupt, "metadata '{}' at offset {}: value_size {} is wrong for {}",
                           m.key, pos, value_size, MetaTypeName(m.value.type));
    }
    switch (m.value.type) {
      case MetaType::kInt: m.value.i = Get<std::int64_t>(v); break;
      case MetaType::kDouble: m.value.d = Get<double>(v); break;
      case MetaType::kString: m.value.s.assign(reinterpret_cast<const char*>(v), value_size); break;
      case MetaType::kInts:
        for (std::uint32_t i = 0; i < value_size / 8; ++i) m.value.ints.push_back(Get<std::int64_t>(v + 8 * i));
        break;
      case MetaType::kDoubles:
        for (std::uint32_t i = 0; i < value_size / 8; ++i) m.value.doubles.push_back(Get<double>(v + 8 * i));
        break;
    }
    const bool finite = std::isfinite(m.value.d) &&
                        std::all_of(m.value.doubles.begin(), m.value.doubles.end(),
                                    [](double d) { return std::isfinite(d); });
    if (!finite) {
      return Status::Error(C::kCorrupt, "metadata '{}' at offset {} holds a NaN or Inf", m.key, pos);
    }
    if (FindMeta(m.key) != nullptr) {
      return Status::Error(C::kCorrupt, "metadata key '{}' at offset {} appears twice", m.key, pos);
    }
    meta_.push_back(std::move(m));
    pos = Pad(pos + 8 + key_size + value_size, 8);
  }

  // Tensor table.
  tensors_.clear();
  for (std::uint32_t e = 0; e < tensor_count; ++e) {
    if (pos + 64 > header_size) {
      return Status::Error(C::kCorrupt, "tensor entry {} at offset {} runs past header_size {}", e,
                           pos, header_size);
    }
    const std::uint16_t name_size = Get<std::uint16_t>(b + pos);
    const std::uint8_t dtype = b[pos + 2];
    const std::uint8_t rank = b[pos + 3];
    const std::uint32_t scale_count = Get<std::uint32_t>(b + pos + 4);
    TensorView t;
    if (name_size < 1 || name_size > 255 ||
        pos + 64 + name_size + std::uint64_t{4} * scale_count > header_size) {
      return Status::Error(C::kCorrupt,
                           "tensor entry {} at offset {}: name_size {} / scale_count {} run past "
                           "header_size {}",
                           e, pos, name_size, scale_count, header_size);
    }
    t.name.assign(reinterpret_cast<const char*>(b + pos + 64), name_size);
    if (!ValidName(t.name)) {
      return Status::Error(C::kCorrupt, "tensor entry {} at offset {}: name '{}' is not [a-z0-9_.]+",
                           e, pos, Quoted(t.name));
    }
    if (dtype < 1 || dtype > 3) {
      return Status::Error(C::kCorrupt, "tensor '{}' at offset {}: dtype {} is not 1..3", t.name,
                           pos + 2, dtype);
    }
    t.dtype = static_cast<DType>(dtype);
    if (rank < 1 || rank > 4) {
      return Status::Error(C::kCorrupt, "tensor '{}' at offset {}: rank {} is not 1..4", t.name,
                           pos + 3, rank);
    }
    t.rank = rank;
    std::uint64_t elements = 1;
    for (int d = 0; d < 4; ++d) {
      const std::uint64_t dim = Get<std::uint64_t>(b + pos + 8 + 8 * static_cast<std::uint64_t>(d));
      t.dims[static_cast<std::size_t>(d)] = dim;
      if (d < rank) {
        if (dim < 1 || dim > kMaxElements || elements * dim > kMaxElements) {
          return Status::Error(C::kCorrupt,
                               "tensor '{}' at offset {}: dims[{}] = {} is 0 or makes more than "
                               "2^28 elements",
                               t.name, pos + 8 + 8 * static_cast<std::uint64_t>(d), d, dim);
        }
        elements *= dim;
      } else if (dim != 0) {
        return Status::Error(C::kCorrupt, "tensor '{}' at offset {}: unused dims[{}] = {} is not 0",
                             t.name, pos + 8 + 8 * static_cast<std::uint64_t>(d), d, dim);
      }
    }
    const std::uint64_t offset = Get<std::uint64_t>(b + pos + 40);
    t.size_bytes = Get<std::uint64_t>(b + pos + 48);
    const std::uint64_t checksum = Get<std::uint64_t>(b + pos + 56);
    if (t.size_bytes != elements * DTypeSize(t.dtype)) {
      return Status::Error(C::kCorrupt, "tensor '{}' at offset {}: size {} != {} elements x {} bytes",
                           t.name, pos + 48, t.size_bytes, elements, DTypeSize(t.dtype));
    }
    if (offset % kDataAlignment != 0 || offset < data_offset || offset > size ||
        t.size_bytes > size - offset) {
      return Status::Error(C::kCorrupt,
                           "tensor '{}' at offset {}: data offset {} (+{} bytes) is unaligned or "
                           "outside the data section [{}, {})",
                           t.name, pos + 40, offset, t.size_bytes, data_offset, size);
    }
    if (scale_count != 0 && scale_count != t.dims[0]) {
      return Status::Error(C::kCorrupt, "tensor '{}' at offset {}: scale_count {} is not 0 or dims[0] {}",
                           t.name, pos + 4, scale_count, t.dims[0]);
    }
    for (std::uint32_t s = 0; s < scale_count; ++s) {
      const float scale = Get<float>(b + pos + 64 + name_size + 4 * s);
      if (!(std::isfinite(scale) && scale > 0.0f)) {
        return Status::Error(C::kCorrupt, "tensor '{}': scale[{}] at offset {} is not finite and > 0",
                             t.name, s, pos + 64 + name_size + 4 * s);
      }
      t.scales.push_back(scale);
    }
    t.data = b + offset;
    t.file_offset = offset;
    const std::uint64_t actual = XXH64(t.data, static_cast<std::size_t>(t.size_bytes), 0);
    if (actual != checksum) {
      return Status::Error(C::kCorrupt,
                           "tensor '{}' data at offset {}: checksum mismatch (stored {:016x}, "
                           "computed {:016x})",
                           t.name, offset, checksum, actual);
    }
    if (t.dtype == DType::kF32) {
      for (std::uint64_t i = 0; i < elements; ++i) {
        if (!std::isfinite(Get<float>(b + offset + 4 * i))) {
          return Status::Error(C::kCorrupt, "tensor '{}' element {} at offset {} is NaN or Inf",
                               t.name, i, offset + 4 * i);
        }
      }
    }
    if (FindTensor(t.name) != nullptr) {
      return Status::Error(C::kCorrupt, "tensor '{}' at offset {} appears twice", t.name, pos);
    }
    tensors_.push_back(std::move(t));
    pos = Pad(pos + 64 + name_size + std::uint64_t{4} * scale_count, 8);
  }
  if (pos != header_size) {
    return Status::Error(C::kCorrupt, "tensor table ends at offset {}, header_size says {}", pos,
                         header_size);
  }
  {
    std::vector<const TensorView*> by_offset;
    for (const auto& t : tensors_) by_offset.push_back(&t);
    std::sort(by_offset.begin(), by_offset.end(),
              [](const TensorView* a, const TensorView* c) { return a->file_offset < c->file_offset; });
    for (std::size_t i = 1; i < by_offset.size(); ++i) {
      if (by_offset[i - 1]->file_offset + by_offset[i - 1]->size_bytes > by_offset[i]->file_offset) {
        return Status::Error(C::kCorrupt, "tensors '{}' and '{}' overlap at offset {}",
                             by_offset[i - 1]->name, by_offset[i]->name, by_offset[i]->file_offset);
      }
    }
  }

  // Architecture.
  const Meta meta(*this);
  Architecture a;
  std::vector<int> dims;
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.input.dims", &dims));
  if (dims.size() != 3) {
    return Status::Error(C::kInvalidArgument, "metadata 'arch.input.dims' has {} entries, not 3",
                         dims.size());
  }
  a.input_dims = {dims[0], dims[1], dims[2]};
  VOXTRAV_RETURN_IF_ERROR(meta.Double("arch.input.resolution_m", &a.resolution_m));
  VOXTRAV_RETURN_IF_ERROR(meta.Int("arch.input.channels", 1, 1024, &a.input_channels));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.encoder.channels", &a.encoder_channels));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.encoder.kernel", &a.encoder_kernel));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.encoder.stride", &a.encoder_stride));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.decoder.channels", &a.decoder_channels));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.decoder.kernel", &a.decoder_kernel));
  VOXTRAV_RETURN_IF_ERROR(meta.Ints("arch.decoder.skip", &a.decoder_skip));
  VOXTRAV_RETURN_IF_ERROR(meta.Double("arch.decoder.prune_threshold", &a.prune_threshold));
  VOXTRAV_RETURN_IF_ERROR(meta.Int("arch.output.channels", 1, 1024, &a.output_channels));
  VOXTRAV_RETURN_IF_ERROR(meta.String("arch.output.meaning", &a.output_meaning));
  VOXTRAV_RETURN_IF_ERROR(meta.String("arch.activation", &a.activation));
  VOXTRAV_RETURN_IF_ERROR(meta.String("quant.mode", &a.mode));
  VOXTRAV_RETURN_IF_ERROR(a.Validate());

  // Tensor set: exactly the expected tensors, with dtype, shape and scales as the mode says.
  const std::vector<TensorSpec> expected = ExpectedTensors(a);
  for (const TensorSpec& spec : expected) {
    const TensorView* t = FindTensor(spec.name);
    if (t == nullptr) {
      return Status::Error(C::kInvalidArgument, "tensor '{}' required by the architecture is missing",
                           spec.name);
    }
    bool shape_ok = static_cast<std::size_t>(t->rank) == spec.shape.size();
    for (std::size_t d = 0; shape_ok && d < spec.shape.size(); ++d) shape_ok = t->dims[d] == spec.shape[d];
    if (!shape_ok) {
      std::string want, got;
      for (auto d : spec.shape) want += (want.empty() ? "" : "x") + std::to_string(d);
      for (int d = 0; d < t->rank; ++d) {
        got += (got.empty() ? "" : "x") + std::to_string(t->dims[static_cast<std::size_t>(d)]);
      }
      return Status::Error(C::kInvalidArgument,
                           "tensor '{}' (data at offset {}) has shape {}, the architecture needs {}",
                           spec.name, t->file_offset, got, want);
    }
    if (t->dtype != spec.dtype) {
      return Status::Error(C::kInvalidArgument, "tensor '{}' is {}, quant.mode '{}' needs {}",
                           spec.name, DTypeName(t->dtype), a.mode, DTypeName(spec.dtype));
    }
    if (spec.per_channel_scales != !t->scales.empty()) {
      return Status::Error(C::kInvalidArgument, "tensor '{}' must {}have per-channel scales",
                           spec.name, spec.per_channel_scales ? "" : "not ");
    }
  }
  if (tensors_.size() != expected.size()) {
    for (const auto& t : tensors_) {
      const bool known = std::any_of(expected.begin(), expected.end(),
                                     [&](const TensorSpec& s) { return s.name == t.name; });
      if (!known) {
        return Status::Error(C::kInvalidArgument,
                             "tensor '{}' (data at offset {}) is not part of the architecture",
                             t.name, t.file_offset);
      }
    }
  }
  if (a.int8()) {
    std::vector<std::string> keys{"quant.input_scale"};
    for (const auto& layer : LayerNames(a)) keys.push_back("quant." + layer + ".output_scale");
    for (const auto& key : keys) {
      double scale = 0.0;
      VOXTRAV_RETURN_IF_ERROR(meta.Double(key.c_str(), &scale));
      if (!(scale > 0.0)) {
        return Status::Error(C::kInvalidArgument, "metadata '{}' = {} is not > 0", key, scale);
      }
    }
  }
  arch_ = a;
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Writer

void ModelWriter::Set(const std::string& key, MetaValue v) {
  for (auto& m : meta_) {
    if (m.key == key) {
      m.value = std::move(v);
      return;
    }
  }
  MetaEntry e;
  e.key = key;
  e.value = std::move(v);
  meta_.push_back(std::move(e));
}

void ModelWriter::SetInt(const std::string& key, std::int64_t v) {
  MetaValue m;
  m.type = MetaType::kInt;
  m.i = v;
  Set(key, std::move(m));
}
void ModelWriter::SetDouble(const std::string& key, double v) {
  MetaValue m;
  m.type = MetaType::kDouble;
  m.d = v;
  Set(key, std::move(m));
}
void ModelWriter::SetString(const std::string& key, const std::string& v) {
  MetaValue m;
  m.type = MetaType::kString;
  m.s = v;
  Set(key, std::move(m));
}
void ModelWriter::SetInts(const std::string& key, const std::vector<std::int64_t>& v) {
  MetaValue m;
  m.type = MetaType::kInts;
  m.ints = v;
  Set(key, std::move(m));
}
void ModelWriter::SetDoubles(const std::string& key, const std::vector<double>& v) {
  MetaValue m;
  m.type = MetaType::kDoubles;
  m.doubles = v;
  Set(key, std::move(m));
}

void ModelWriter::SetArchitecture(const Architecture& a) {
  const auto ints = [](const std::vector<int>& v) {
    return std::vector<std::int64_t>(v.begin(), v.end());
  };
  SetInts("arch.input.dims", {a.input_dims[0], a.input_dims[1], a.input_dims[2]});
  SetDouble("arch.input.resolution_m", a.resolution_m);
  SetInt("arch.input.channels", a.input_channels);
  SetInts("arch.encoder.channels", ints(a.encoder_channels));
  SetInts("arch.encoder.kernel", ints(a.encoder_kernel));
  SetInts("arch.encoder.stride", ints(a.encoder_stride));
  SetInts("arch.decoder.channels", ints(a.decoder_channels));
  SetInts("arch.decoder.kernel", ints(a.decoder_kernel));
  SetInts("arch.decoder.skip", ints(a.decoder_skip));
  SetDouble("arch.decoder.prune_threshold", a.prune_threshold);
  SetInt("arch.output.channels", a.output_channels);
  SetString("arch.output.meaning", a.output_meaning);
  SetString("arch.activation", a.activation);
  SetString("quant.mode", a.mode);
}

namespace {
template <typename T>
std::vector<std::uint8_t> Bytes(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
  return b;
}
}  // namespace

void ModelWriter::AddF32(const std::string& name, const std::vector<std::uint64_t>& dims,
                         const std::vector<float>& values) {
  tensors_.push_back({name, DType::kF32, dims, Bytes(values), {}});
}
void ModelWriter::AddI8(const std::string& name, const std::vector<std::uint64_t>& dims,
                        const std::vector<std::int8_t>& values, const std::vector<float>& scales) {
  tensors_.push_back({name, DType::kI8, dims, Bytes(values), scales});
}
void ModelWriter::AddI32(const std::string& name, const std::vector<std::uint64_t>& dims,
                         const std::vector<std::int32_t>& values) {
  tensors_.push_back({name, DType::kI32, dims, Bytes(values), {}});
}

Status ModelWriter::Serialize(std::vector<std::uint8_t>* out) const {
  if (tensors_.empty() || tensors_.size() > kMaxEntries || meta_.size() > kMaxEntries) {
    return Status::Error(C::kInvalidArgument, "a model file needs 1..{} tensors and <= {} keys",
                         kMaxEntries, kMaxEntries);
  }
  std::uint64_t header_size = kHeaderBytes;
  for (const auto& m : meta_) {
    if (!ValidName(m.key)) {
      return Status::Error(C::kInvalidArgument, "metadata key '{}' is not [a-z0-9_.]+", Quoted(m.key));
    }
    std::uint64_t vs = 8;
    if (m.value.type == MetaType::kString) vs = m.value.s.size();
    if (m.value.type == MetaType::kInts) vs = 8 * m.value.ints.size();
    if (m.value.type == MetaType::kDoubles) vs = 8 * m.value.doubles.size();
    if (vs > kMaxValueSize) {
      return Status::Error(C::kInvalidArgument, "metadata '{}' value of {} bytes is too large", m.key, vs);
    }
    header_size = Pad(header_size + 8 + m.key.size() + vs, 8);
  }
  for (const auto& t : tensors_) {
    if (!ValidName(t.name)) {
      return Status::Error(C::kInvalidArgument, "tensor name '{}' is not [a-z0-9_.]+", Quoted(t.name));
    }
    std::uint64_t n = 1;
    for (auto d : t.dims) n *= d;
    if (t.dims.empty() || t.dims.size() > 4 || n == 0 || n * DTypeSize(t.dtype) != t.bytes.size()) {
      return Status::Error(C::kInvalidArgument, "tensor '{}': {} dims, {} bytes do not match", t.name,
                           t.dims.size(), t.bytes.size());
    }
    if (!t.scales.empty() && t.scales.size() != t.dims[0]) {
      return Status::Error(C::kInvalidArgument, "tensor '{}': {} scales for dims[0] = {}", t.name,
                           t.scales.size(), t.dims[0]);
    }
    header_size = Pad(header_size + 64 + t.name.size() + 4 * t.scales.size(), 8);
  }
  if (header_size > kMaxHeaderSize) {
    return Status::Error(C::kInvalidArgument, "header of {} bytes exceeds {}", header_size, kMaxHeaderSize);
  }
  const std::uint64_t data_offset = Pad(header_size, kDataAlignment);
  std::uint64_t data_size = 0;
  for (const auto& t : tensors_) data_size += Pad(t.bytes.size(), kDataAlignment);
  out->assign(static_cast<std::size_t>(data_offset + data_size), 0);

  std::memcpy(out->data(), kMagic, sizeof(kMagic));
  Put<std::uint16_t>(out, 8, kFormatMajor);
  Put<std::uint16_t>(out, 10, kFormatMinor);
  Put<std::uint16_t>(out, 12, kQuantMajor);
  Put<std::uint16_t>(out, 14, kQuantMinor);
  Put<std::uint32_t>(out, 16, static_cast<std::uint32_t>(header_size));
  Put<std::uint32_t>(out, 20, static_cast<std::uint32_t>(meta_.size()));
  Put<std::uint32_t>(out, 24, static_cast<std::uint32_t>(tensors_.size()));
  Put<std::uint32_t>(out, 28, 0);
  Put<std::uint64_t>(out, 32, data_offset);
  Put<std::uint64_t>(out, 40, data_size);
  Put<std::uint64_t>(out, 48, data_offset + data_size);

  std::size_t pos = kHeaderBytes;
  for (const auto& m : meta_) {
    std::vector<std::uint8_t> value;
    switch (m.value.type) {
      case MetaType::kInt: value = Bytes(std::vector<std::int64_t>{m.value.i}); break;
      case MetaType::kDouble: value = Bytes(std::vector<double>{m.value.d}); break;
      case MetaType::kString: value.assign(m.value.s.begin(), m.value.s.end()); break;
      case MetaType::kInts: value = Bytes(m.value.ints); break;
      case MetaType::kDoubles: value = Bytes(m.value.doubles); break;
    }
    Put<std::uint16_t>(out, pos, static_cast<std::uint16_t>(m.key.size()));
    (*out)[pos + 2] = static_cast<std::uint8_t>(m.value.type);
    Put<std::uint32_t>(out, pos + 4, static_cast<std::uint32_t>(value.size()));
    std::memcpy(out->data() + pos + 8, m.key.data(), m.key.size());
    if (!value.empty()) std::memcpy(out->data() + pos + 8 + m.key.size(), value.data(), value.size());
    pos = static_cast<std::size_t>(Pad(pos + 8 + m.key.size() + value.size(), 8));
  }
  std::uint64_t data_pos = data_offset;
  for (const auto& t : tensors_) {
    Put<std::uint16_t>(out, pos, static_cast<std::uint16_t>(t.name.size()));
    (*out)[pos + 2] = static_cast<std::uint8_t>(t.dtype);
    (*out)[pos + 3] = static_cast<std::uint8_t>(t.dims.size());
    Put<std::uint32_t>(out, pos + 4, static_cast<std::uint32_t>(t.scales.size()));
    for (std::size_t d = 0; d < t.dims.size(); ++d) Put<std::uint64_t>(out, pos + 8 + 8 * d, t.dims[d]);
    Put<std::uint64_t>(out, pos + 40, data_pos);
    Put<std::uint64_t>(out, pos + 48, t.bytes.size());
    Put<std::uint64_t>(out, pos + 56, XXH64(t.bytes.data(), t.bytes.size(), 0));
    std::memcpy(out->data() + pos + 64, t.name.data(), t.name.size());
    for (std::size_t s = 0; s < t.scales.size(); ++s) {
      Put<float>(out, pos + 64 + t.name.size() + 4 * s, t.scales[s]);
    }
    std::memcpy(out->data() + data_pos, t.bytes.data(), t.bytes.size());
    data_pos += Pad(t.bytes.size(), kDataAlignment);
    pos = static_cast<std::size_t>(Pad(pos + 64 + t.name.size() + 4 * t.scales.size(), 8));
  }
  Put<std::uint64_t>(out, 56, XXH64(out->data(), static_cast<std::size_t>(header_size), 0));
  return Status::Ok();
}

Status ModelWriter::WriteFile(const std::string& path) const {
  std::vector<std::uint8_t> bytes;
  VOXTRAV_RETURN_IF_ERROR(Serialize(&bytes));
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return Status::Error(C::kIoError, "cannot create '{}': {}", tmp, std::strerror(errno));
  }
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return Status::Error(C::kIoError, "cannot write '{}': {}", path, std::strerror(errno));
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Random models

Status GenerateRandomModel(const Architecture& arch, std::uint64_t seed, ModelWriter* w) {
  VOXTRAV_RETURN_IF_ERROR(arch.Validate());
  std::mt19937_64 rng(seed);
  w->SetArchitecture(arch);
  w->SetString("provenance.generator", "voxtrav GenerateRandomModel");
  w->SetInt("provenance.seed", static_cast<std::int64_t>(seed));
  std::normal_distribution<float> normal(0.0f, 1.0f);
  if (arch.int8()) w->SetDouble("quant.input_scale", 1.0 / 127.0);
  for (const TensorSpec& spec : ExpectedTensors(arch)) {
    const std::uint64_t n = std::accumulate(spec.shape.begin(), spec.shape.end(), std::uint64_t{1},
                                            std::multiplies<>());
    const bool weight = spec.name.size() > 7 && spec.name.compare(spec.name.size() - 7, 7, ".weight") == 0;
    const std::uint64_t fan_in = spec.shape.size() == 3 ? spec.shape[1] * spec.shape[2] : 1;
    const float std_dev = weight ? std::sqrt(2.0f / static_cast<float>(fan_in)) : 0.05f;
    if (!arch.int8()) {
      std::vector<float> v(static_cast<std::size_t>(n));
      for (auto& x : v) x = std_dev * normal(rng);
      w->AddF32(spec.name, spec.shape, v);
      continue;
    }
    if (weight) {
      std::vector<std::int8_t> q(static_cast<std::size_t>(n));
      std::uniform_int_distribution<int> qd(-127, 127);
      for (auto& x : q) x = static_cast<std::int8_t>(qd(rng));
      std::vector<float> scales(static_cast<std::size_t>(spec.shape[0]), std_dev * 1.7f / 127.0f);
      w->AddI8(spec.name, spec.shape, q, scales);
      const std::string layer = spec.name.substr(0, spec.name.size() - 7);
      w->SetDouble("quant." + layer + ".output_scale", 4.0 / 127.0);
    } else {
      std::vector<std::int32_t> b(static_cast<std::size_t>(n));
      std::uniform_int_distribution<std::int32_t> bd(-2000, 2000);
      for (auto& x : b) x = bd(rng);
      w->AddI32(spec.name, spec.shape, b);
    }
  }
  return Status::Ok();
}

}  // namespace voxtrav::weights

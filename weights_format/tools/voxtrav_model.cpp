// voxtrav-model: inspect, validate and generate voxtrav model files (weights_format/SPEC.md).
//   voxtrav-model info FILE [--json]   architecture, tensors, sizes and provenance
//   voxtrav-model check FILE           validates; exit 0 if valid, else 1 with the reason
//   voxtrav-model generate OUT [--seed N] [--mode fp32|int8] [--skips m1|m2] [--output total|orientation|motion_direction]
//                                      a random, well-formed model (for tests and benchmarks)
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <numeric>
#include <string>

#include "voxtrav/weights_format/model_file.hpp"

namespace {

using voxtrav::Status;
namespace w = voxtrav::weights;

std::string Join(const std::vector<int>& v) {
  std::string s;
  for (int x : v) s += (s.empty() ? "" : ",") + std::to_string(x);
  return s;
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned>(c));
    } else {
      out += c;
    }
  }
  return out;
}

// Sum of a tensor's real values (scales applied for int8 weights): a cheap fingerprint that the
// Python round-trip test compares.
double RealSum(const w::TensorView& t) {
  double sum = 0.0;
  const std::uint64_t n = t.elements();
  const std::uint64_t per_channel = t.scales.empty() ? n : n / t.dims[0];
  for (std::uint64_t i = 0; i < n; ++i) {
    switch (t.dtype) {
      case w::DType::kF32: sum += t.f32()[i]; break;
      case w::DType::kI32: sum += t.i32()[i]; break;
      case w::DType::kI8:
        sum += t.i8()[i] * (t.scales.empty() ? 1.0 : t.scales[i / per_channel]);
        break;
    }
  }
  return sum;
}

std::string MetaText(const w::MetaValue& v, bool json) {
  switch (v.type) {
    case w::MetaType::kInt: return std::to_string(v.i);
    case w::MetaType::kDouble: return fmt::format("{}", v.d);
    case w::MetaType::kString: return json ? "\"" + Escape(v.s) + "\"" : v.s;
    case w::MetaType::kInts: {
      std::string s;
      for (auto x : v.ints) s += (s.empty() ? "" : ",") + std::to_string(x);
      return "[" + s + "]";
    }
    case w::MetaType::kDoubles: {
      std::string s;
      for (auto x : v.doubles) s += (s.empty() ? "" : ",") + fmt::format("{}", x);
      return "[" + s + "]";
    }
  }
  return "null";
}

int Info(const std::string& path, bool json) {
  std::unique_ptr<w::ModelFile> f;
  if (const Status s = w::ModelFile::Open(path, &f); !s.ok()) {
    std::fprintf(stderr, "voxtrav-model: %s\n", s.message());
    return 1;
  }
  const w::Architecture& a = f->architecture();
  std::uint64_t params = 0;
  for (const auto& t : f->tensors()) params += t.elements();
  if (json) {
    std::string meta, tensors;
    for (const auto& m : f->metadata()) {
      meta += fmt::format("{}\"{}\":{}", meta.empty() ? "" : ",", m.key, MetaText(m.value, true));
    }
    for (const auto& t : f->tensors()) {
      std::string shape;
      for (int d = 0; d < t.rank; ++d) shape += fmt::format("{}{}", shape.empty() ? "" : ",", t.dims[static_cast<std::size_t>(d)]);
      tensors += fmt::format("{}{{\"name\":\"{}\",\"dtype\":\"{}\",\"shape\":[{}],\"offset\":{},"
                             "\"bytes\":{},\"scales\":{},\"sum\":{:.9g}}}",
                             tensors.empty() ? "" : ",", t.name, w::DTypeName(t.dtype), shape,
                             t.file_offset, t.size_bytes, t.scales.size(), RealSum(t));
    }
    fmt::print("{{\"file\":\"{}\",\"format\":\"{}.{}\",\"quant_scheme\":\"{}.{}\",\"bytes\":{},"
               "\"parameters\":{},\"metadata\":{{{}}},\"tensors\":[{}]}}\n",
               Escape(path), f->format_major(), f->format_minor(), f->quant_major(),
               f->quant_minor(), f->file_size(), params, meta, tensors);
    return 0;
  }
  fmt::print("{}: voxtrav model, format {}.{}, quantization scheme {}.{}, {} bytes\n", path,
             f->format_major(), f->format_minor(), f->quant_major(), f->quant_minor(),
             f->file_size());
  fmt::print("architecture ({} mode, {} parameters):\n", a.mode, params);
  fmt::print("  input    {}x{}x{} voxels at {} m, {} channel(s)\n", a.input_dims[0],
             a.input_dims[1], a.input_dims[2], a.resolution_m, a.input_channels);
  fmt::print("  encoder  channels {}  kernel {}  stride {}\n", Join(a.encoder_channels),
             Join(a.encoder_kernel), Join(a.encoder_stride));
  fmt::print("  decoder  channels {}  kernel {}  skip {}  prune threshold {}\n",
             Join(a.decoder_channels), Join(a.decoder_kernel), Join(a.decoder_skip),
             a.prune_threshold);
  fmt::print("  output   {} channel(s), {}, activation {}\n", a.output_channels, a.output_meaning,
             a.activation);
  fmt::print("tensors:\n");
  for (const auto& t : f->tensors()) {
    std::string shape;
    for (int d = 0; d < t.rank; ++d) shape += fmt::format("{}{}", shape.empty() ? "" : "x", t.dims[static_cast<std::size_t>(d)]);
    fmt::print("  {:<22} {:<4} {:<14} {:>9} B at {}{}\n", t.name, w::DTypeName(t.dtype), shape,
               t.size_bytes, t.file_offset,
               t.scales.empty() ? "" : fmt::format("  ({} channel scales)", t.scales.size()));
  }
  fmt::print("metadata:\n");
  for (const auto& m : f->metadata()) {
    if (m.key.rfind("arch.", 0) == 0) continue;
    fmt::print("  {} = {}\n", m.key, MetaText(m.value, false));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"voxtrav-model: inspect, validate and generate voxtrav model files"};
  app.require_subcommand(1);
  std::string path;
  bool json = false;
  auto* info = app.add_subcommand("info", "print the architecture, tensors, sizes and provenance");
  info->add_option("file", path)->required();
  info->add_flag("--json", json, "one JSON object (with a value sum per tensor)");
  auto* check = app.add_subcommand("check", "validate; exit 1 with the reason if invalid");
  check->add_option("file", path)->required();
  auto* gen = app.add_subcommand("generate", "write a random, well-formed model");
  std::uint64_t seed = 1;
  std::string mode = "fp32", skips = "m2", output = "total";
  gen->add_option("out", path)->required();
  gen->add_option("--seed", seed)->capture_default_str();
  gen->add_option("--mode", mode, "fp32 | int8")->capture_default_str();
  gen->add_option("--skips", skips, "m2 (two coarsest levels) | m1 (every level)")->capture_default_str();
  gen->add_option("--output", output, "total | orientation | motion_direction")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (info->parsed()) return Info(path, json);
  if (check->parsed()) {
    std::unique_ptr<w::ModelFile> f;
    const Status s = w::ModelFile::Open(path, &f);
    if (!s.ok()) {
      std::fprintf(stderr, "voxtrav-model: INVALID: %s\n", s.message());
      return 1;
    }
    fmt::print("{}: valid ({} tensors, {} bytes)\n", path, f->tensors().size(), f->file_size());
    return 0;
  }
  w::Architecture a;
  a.mode = mode;
  a.output_meaning = output;
  a.output_channels = output == "orientation" ? 18 : output == "motion_direction" ? 4 : 1;
  if (skips == "m1") {
    a.decoder_skip = {1, 1, 1, 1, 0};
  } else if (skips != "m2") {
    std::fprintf(stderr, "voxtrav-model: --skips must be m1 or m2\n");
    return 2;
  }
  w::ModelWriter writer;
  Status s = w::GenerateRandomModel(a, seed, &writer);
  if (s.ok()) s = writer.WriteFile(path);
  if (!s.ok()) {
    std::fprintf(stderr, "voxtrav-model: %s\n", s.message());
    return 1;
  }
  fmt::print("wrote {}\n", path);
  return 0;
}

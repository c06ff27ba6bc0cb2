// voxtrav-python-constants: prints, as one JSON object, the C++ values of the numbers the Python
// packages mirror (voxtrav_train/constants.py, voxtrav_weights.py), compiled from the headers
// that define them, for test_packages.py to compare. Not installed.
#include <cstdio>
#include <string>
#include <vector>

#include "voxtrav/common/window_geometry.hpp"
#include "voxtrav/sim/labels/labels.hpp"
#include "voxtrav/sim/labels/start_poses.hpp"
#include "voxtrav/sim/labels/trial.hpp"
#include "voxtrav/sim/terrain/terrain.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace {

std::string Ints(const std::vector<int>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

template <typename E>
unsigned long long U(E e) {
  return static_cast<unsigned long long>(e);
}

}  // namespace

int main() {
  namespace w = voxtrav::weights;
  namespace l = voxtrav::sim::labels;
  const w::Architecture a;
  std::printf("{\n");
  std::printf(" \"window\": [%d, %d, %d],\n", voxtrav::kWindowNx, voxtrav::kWindowNy,
              voxtrav::kWindowNz);
  std::printf(" \"window_cells\": %zu,\n", voxtrav::kWindowCells);
  std::printf(" \"weights\": {\"magic\": \"%.8s\", \"format\": [%u, %u], \"quant\": [%u, %u], "
              "\"header_bytes\": %zu, \"data_alignment\": %zu, \"max_header_size\": %u, "
              "\"max_entries\": %u, \"max_value_size\": %u, \"max_elements\": %llu, "
              "\"max_levels\": %d,\n",
              w::kMagic, unsigned{w::kFormatMajor}, unsigned{w::kFormatMinor},
              unsigned{w::kQuantMajor}, unsigned{w::kQuantMinor},
              w::kHeaderBytes, w::kDataAlignment, w::kMaxHeaderSize, w::kMaxEntries,
              w::kMaxValueSize, static_cast<unsigned long long>(w::kMaxElements), w::kMaxLevels);
  std::printf("  \"dtypes\": {\"f32\": %llu, \"i8\": %llu, \"i32\": %llu},\n", U(w::DType::kF32),
              U(w::DType::kI8), U(w::DType::kI32));
  std::printf("  \"meta_types\": {\"int\": %llu, \"double\": %llu, \"string\": %llu, "
              "\"ints\": %llu, \"doubles\": %llu}},\n",
              U(w::MetaType::kInt), U(w::MetaType::kDouble), U(w::MetaType::kString),
              U(w::MetaType::kInts), U(w::MetaType::kDoubles));
  std::printf(" \"architecture\": {\"input_dims\": [%d, %d, %d], \"resolution_m\": %.17g, "
              "\"input_channels\": %d, \"encoder_channels\": %s, \"encoder_kernel\": %s, "
              "\"encoder_stride\": %s, \"decoder_channels\": %s, \"decoder_kernel\": %s, "
              "\"decoder_skip\": %s, \"prune_threshold\": %.17g, \"output_channels\": %d, "
              "\"output_meaning\": \"%s\", \"activation\": \"%s\", \"mode\": \"%s\"},\n",
              a.input_dims[0], a.input_dims[1], a.input_dims[2], a.resolution_m, a.input_channels,
              Ints(a.encoder_channels).c_str(), Ints(a.encoder_kernel).c_str(),
              Ints(a.encoder_stride).c_str(), Ints(a.decoder_channels).c_str(),
              Ints(a.decoder_kernel).c_str(), Ints(a.decoder_skip).c_str(), a.prune_threshold,
              a.output_channels, a.output_meaning.c_str(), a.activation.c_str(), a.mode.c_str());
  std::printf(" \"status\": {\"placed\": %llu, \"stand_failed\": %u, \"prescreened\": %u},\n",
              U(l::PoseReject::kNone), unsigned{l::kStatusStandFailed},
              unsigned{l::kStatusPrescreened});
  std::printf(" \"commands\": {\"count\": %d, \"forward\": %llu, \"backward\": %llu, "
              "\"left\": %llu, \"right\": %llu},\n",
              l::kNumCommands, U(l::Command::kForward), U(l::Command::kBackward),
              U(l::Command::kLeft), U(l::Command::kRight));
  std::printf(" \"object_type\": {\"table\": %llu, \"low_ceiling\": %llu},\n",
              U(l::ObjectType::kTable), U(l::ObjectType::kLowCeiling));
  std::printf(" \"shape\": {\"box\": %llu, \"cylinder\": %llu}\n}\n", U(l::Shape::kBox),
              U(l::Shape::kCylinder));
  return 0;
}

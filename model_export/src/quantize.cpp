#include "voxtrav/model_export/quantize.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace voxtrav::model_export {

Status QuantizeModel(const weights::ModelFile& f, const std::vector<float>& ranges,
                     weights::ModelWriter* out) {
  weights::Architecture arch = f.architecture();
  if (arch.int8()) {
    return Status::Error(StatusCode::kInvalidArgument, "QuantizeModel needs an fp32 model file");
  }
  const std::vector<std::string> layers = weights::LayerNames(arch);
  if (ranges.size() != layers.size()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "{} calibration ranges for {} layers (record them with a "
                         "RangeRecorder)",
                         ranges.size(), layers.size());
  }
  arch.mode = "int8";
  out->SetArchitecture(arch);
  for (const auto& m : f.metadata()) {
    if (m.key.rfind("arch.", 0) == 0 || m.key.rfind("quant.", 0) == 0) continue;
    switch (m.value.type) {
      case weights::MetaType::kInt: out->SetInt(m.key, m.value.i); break;
      case weights::MetaType::kDouble: out->SetDouble(m.key, m.value.d); break;
      case weights::MetaType::kString: out->SetString(m.key, m.value.s); break;
      case weights::MetaType::kInts: out->SetInts(m.key, m.value.ints); break;
      case weights::MetaType::kDoubles: out->SetDoubles(m.key, m.value.doubles); break;
    }
  }
  const double input_scale = 1.0 / 127.0;
  out->SetDouble("quant.input_scale", input_scale);
  std::vector<double> out_scale(layers.size());
  for (std::size_t l = 0; l < layers.size(); ++l) {
    out_scale[l] = std::max(static_cast<double>(ranges[l]), 1e-6) / 127.0;
    out->SetDouble("quant." + layers[l] + ".output_scale", out_scale[l]);
  }
  const int n = arch.levels();
  // Input scale of each layer, following the graph (see network.hpp).
  auto in_scale = [&](std::size_t l) -> double {
    const auto L = static_cast<std::size_t>(n);
    if (l == 0) return input_scale;
    if (l < L) return out_scale[l - 1];                       // enc l <- enc l-1
    if (l == L) return out_scale[L - 1];                      // dec0 <- enc L-1
    if (l == 3 * L) return out_scale[3 * L - 2];              // head <- dec L-1
    const std::size_t j = (l - L) / 2;
    if ((l - L) % 2 == 1) return out_scale[L + 2 * j];        // dec j.prune <- dec j
    return out_scale[L + 2 * (j - 1)];                        // dec j <- dec j-1
  };
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const weights::TensorView* w = f.FindTensor(layers[l] + ".weight");
    const weights::TensorView* b = f.FindTensor(layers[l] + ".bias");
    if (w == nullptr || b == nullptr || w->dtype != weights::DType::kF32) {
      return Status::Error(StatusCode::kInvalidArgument, "layer '{}' has no fp32 weights", layers[l]);
    }
    const auto cout = static_cast<std::size_t>(w->dims[0]);
    const std::size_t per = static_cast<std::size_t>(w->elements()) / cout;
    std::vector<std::int8_t> q(static_cast<std::size_t>(w->elements()));
    std::vector<float> scales(cout);
    std::vector<std::int32_t> bias(cout);
    for (std::size_t o = 0; o < cout; ++o) {
      float max_abs = 0.0f;
      for (std::size_t i = 0; i < per; ++i) max_abs = std::max(max_abs, std::fabs(w->f32()[o * per + i]));
      scales[o] = max_abs > 0.0f ? max_abs / 127.0f : 1.0f;
      for (std::size_t i = 0; i < per; ++i) {
        const long v = std::lround(w->f32()[o * per + i] / scales[o]);
        q[o * per + i] = static_cast<std::int8_t>(std::clamp(v, -127L, 127L));
      }
      const double bq = std::round(static_cast<double>(b->f32()[o]) / (in_scale(l) * scales[o]));
      bias[o] = static_cast<std::int32_t>(std::clamp(bq, -1073741824.0, 1073741824.0));
    }
    out->AddI8(layers[l] + ".weight", {w->dims[0], w->dims[1], w->dims[2]}, q, scales);
    out->AddI32(layers[l] + ".bias", {b->dims[0]}, bias);
  }
  return Status::Ok();
}

}  // namespace voxtrav::model_export

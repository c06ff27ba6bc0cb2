#include "voxtrav/model_export/calibration.hpp"

#include <algorithm>
#include <cmath>

namespace voxtrav::model_export {

RangeRecorder::RangeRecorder(const weights::Architecture& arch)
    : ranges_(weights::LayerNames(arch).size(), 0.0f) {}

void RangeRecorder::OnLayerOutput(std::size_t layer, const float* values, std::size_t count) noexcept {
  if (layer >= ranges_.size()) return;
  float m = ranges_[layer];
  for (std::size_t i = 0; i < count; ++i) m = std::max(m, std::fabs(values[i]));
  ranges_[layer] = m;
}

}  // namespace voxtrav::model_export

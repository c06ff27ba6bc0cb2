// Calibration of an fp32 network for int8 export: the largest |value| of every layer's output over
// the Runs it observes (post-ELU features, skip sums, pruning and head logits), in
// weights::LayerNames order, which QuantizeModel (quantize.hpp) turns into activation scales.
//
// Usage: RangeRecorder r(net->architecture()); net->SetObserver(&r); Run representative inputs;
// net->SetObserver(nullptr); QuantizeModel(file, r.ranges(), &writer).
// The constructor allocates the table; observing does not allocate. Used on the Run's thread only.
#pragma once

#include <cstddef>
#include <vector>

#include "voxtrav/runtime/network/network.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace voxtrav::model_export {

class RangeRecorder final : public network::LayerObserver {
 public:
  explicit RangeRecorder(const weights::Architecture& arch);
  void OnLayerOutput(std::size_t layer, const float* values, std::size_t count) noexcept override;
  // Max |value| per layer so far (0 for a layer not yet seen).
  const std::vector<float>& ranges() const noexcept { return ranges_; }

 private:
  std::vector<float> ranges_;
};

}  // namespace voxtrav::model_export

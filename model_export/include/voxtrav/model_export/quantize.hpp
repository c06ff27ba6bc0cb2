// Post-training quantization of an fp32 model file into the int8 scheme (weights_format/SPEC.md
// section 4.1, kernels/quant.hpp):
//   weights  symmetric per output channel, s_w[o] = max |W[o]| / 127 (1 for an all-zero channel)
//   biases   i32 in units of s_in * s_w[o], s_in = the layer's input activation scale
//   scales   quant.input_scale = 1 / 127 (occupancy 1.0 -> 127); every layer's output_scale =
//            its calibrated max |output| / 127 (a RangeRecorder, calibration.hpp, over representative
//            inputs)
// Set-up code (allocates). Fails if the file is not fp32 or the ranges do not fit its layers.
#pragma once

#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace voxtrav::model_export {

Status QuantizeModel(const weights::ModelFile& fp32, const std::vector<float>& ranges,
                     weights::ModelWriter* out);

}  // namespace voxtrav::model_export

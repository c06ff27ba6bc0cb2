// Scalar variant: the reference every other variant must reproduce (int8 bit for bit). Kept
// deliberately simple: natural weight layout [kvol][cout][cin], one pair at a time.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "sparse_conv_ops.hpp"

namespace voxtrav::kernels::detail::scalar {
namespace {

std::int32_t CoutPad(std::int32_t cout) { return cout; }

std::size_t I8WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * cin * cout;
}
void PackI8(const std::int8_t* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  std::memcpy(dst, w, I8WeightBytes(kvol, cin, cout));
}
std::size_t ScratchBytes(std::int32_t) { return 0; }

std::size_t F32WeightBytes(std::int32_t kvol, std::int32_t cin, std::int32_t cout) {
  return static_cast<std::size_t>(kvol) * cin * cout * sizeof(float);
}
void PackF32(const float* w, std::int32_t kvol, std::int32_t cin, std::int32_t cout, void* dst) {
  std::memcpy(dst, w, F32WeightBytes(kvol, cin, cout));
}

// quant.hpp's Requantize, restated here so this unit depends on nothing else.
std::int8_t RequantizeOne(std::int32_t acc, std::int32_t multiplier, std::int32_t shift) {
  const int t = 31 - shift;
  const std::int64_t p = static_cast<std::int64_t>(acc) * multiplier + (std::int64_t{1} << (t - 1));
  const std::int64_t r = p >> t;
  return static_cast<std::int8_t>(r < -128 ? -128 : (r > 127 ? 127 : r));
}

void ConvI8(const ConvI8Job& j) {
  const std::int32_t cin = j.cin, cout = j.cout;
  const auto* w = static_cast<const std::int8_t*>(j.weights);
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    std::memcpy(j.acc + static_cast<std::size_t>(o) * cout, j.bias, static_cast<std::size_t>(cout) * 4);
  }
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const std::int8_t* wk = w + static_cast<std::size_t>(k) * cout * cin;
    for (std::int32_t p = j.rb.begin[k]; p < j.rb.end[k]; ++p) {
      const std::int8_t* xi = j.x + static_cast<std::size_t>(j.rb.in[p]) * cin;
      std::int32_t* acc = j.acc + static_cast<std::size_t>(j.rb.out[p]) * cout;
      for (std::int32_t co = 0; co < cout; ++co) {
        const std::int8_t* wr = wk + static_cast<std::size_t>(co) * cin;
        std::int32_t s = 0;
        for (std::int32_t ci = 0; ci < cin; ++ci) s += static_cast<std::int32_t>(wr[ci]) * xi[ci];
        acc[co] += s;
      }
    }
  }
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    const std::int32_t* acc = j.acc + static_cast<std::size_t>(o) * cout;
    std::int8_t* y = j.y + static_cast<std::size_t>(o) * cout;
    for (std::int32_t co = 0; co < cout; ++co) {
      const std::int8_t q = RequantizeOne(acc[co], j.multiplier[co], j.shift[co]);
      y[co] = j.lut != nullptr ? j.lut[q + 128] : q;
    }
  }
  *j.ran = kSelf;
}

void ConvF32(const ConvF32Job& j) {
  const std::int32_t cin = j.cin, cout = j.cout;
  const auto* w = static_cast<const float*>(j.weights);
  for (std::int32_t o = j.row_begin; o < j.row_end; ++o) {
    std::memcpy(j.y + static_cast<std::size_t>(o) * cout, j.bias, static_cast<std::size_t>(cout) * sizeof(float));
  }
  for (std::int32_t k = 0; k < j.rb.kvol; ++k) {
    const float* wk = w + static_cast<std::size_t>(k) * cout * cin;
    for (std::int32_t p = j.rb.begin[k]; p < j.rb.end[k]; ++p) {
      const float* xi = j.x + static_cast<std::size_t>(j.rb.in[p]) * cin;
      float* y = j.y + static_cast<std::size_t>(j.rb.out[p]) * cout;
      for (std::int32_t co = 0; co < cout; ++co) {
        const float* wr = wk + static_cast<std::size_t>(co) * cin;
        float s = 0.0f;
        for (std::int32_t ci = 0; ci < cin; ++ci) s += wr[ci] * xi[ci];
        y[co] += s;
      }
    }
  }
  *j.ran = kSelf;
}

constexpr SparseConvOps kOps = {CoutPad, I8WeightBytes, PackI8, ScratchBytes, ConvI8,
                                CoutPad, F32WeightBytes, PackF32, ScratchBytes, ConvF32};

}  // namespace

const SparseConvOps* SparseConv() noexcept { return &kOps; }

}  // namespace voxtrav::kernels::detail::scalar

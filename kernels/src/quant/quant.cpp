#include "voxtrav/kernels/quant.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdlib>

#include "voxtrav/kernels/activation.hpp"
#include "voxtrav/kernels/dispatch.hpp"

namespace voxtrav::kernels {

namespace {
std::int8_t Clamp8(std::int64_t v) noexcept {
  return static_cast<std::int8_t>(v < -128 ? -128 : (v > 127 ? 127 : v));
}
}  // namespace

QuantMultiplier QuantizeMultiplier(double real) noexcept {
  if (!(real > 0.0)) return {};
  int exp = 0;
  const double frac = std::frexp(real, &exp);  // real = frac * 2^exp, frac in [0.5, 1)
  std::int64_t m = std::llround(frac * 2147483648.0);
  if (m == (std::int64_t{1} << 31)) {
    m >>= 1;
    ++exp;
  }
  if (exp < -31) return {};
  if (exp > 30) return {2147483647, 30};
  return {static_cast<std::int32_t>(m), exp};
}

std::int8_t Requantize(std::int32_t acc, QuantMultiplier m) noexcept {
  const int t = 31 - m.shift;
  const std::int64_t p = static_cast<std::int64_t>(acc) * m.multiplier + (std::int64_t{1} << (t - 1));
  return Clamp8(p >> t);
}

namespace {
// The activation kernels of `v`. Scalar and ActiveVariant() are always compiled in and runnable,
// so resolving them cannot fail.
ActivationKernel Kernel(Variant v) noexcept {
  ActivationKernel k;
  const Status st = ResolveActivation(v, &k);
  assert(st.ok());
  (void)st;  // builds without asserts
  return k;
}

ActivationFn Fn(const ActivationKernel& k, Activation act) noexcept {
  return act == Activation::kElu ? k.elu : k.sigmoid;
}
}  // namespace

float ApplyActivation(Activation act, float x) noexcept {
  if (act == Activation::kNone) return x;
  static const ActivationKernel scalar = Kernel(Variant::kScalar);
  Fn(scalar, act)(&x, 1, nullptr);
  return x;
}

void ApplyActivation(Activation act, float* x, std::size_t n) noexcept {
  if (act == Activation::kNone) return;
  static const ActivationKernel active = Kernel(ActiveVariant());
  Fn(active, act)(x, n, nullptr);
}

std::array<std::int8_t, 256> BuildActivationLut(Activation act, float in_scale, float out_scale) {
  std::array<std::int8_t, 256> lut{};
  for (int q = -128; q < 128; ++q) {
    const double x = static_cast<double>(q) * in_scale;
    double f = x;
    if (act == Activation::kElu) f = x > 0.0 ? x : std::expm1(x);
    if (act == Activation::kSigmoid) f = 1.0 / (1.0 + std::exp(-x));
    lut[static_cast<std::size_t>(q + 128)] = Clamp8(std::llround(f / out_scale));
  }
  return lut;
}

std::int8_t QuantizeValue(float v, float scale) noexcept {
  const double r = static_cast<double>(v) / scale;
  if (!(r > -129.0)) return -128;
  if (!(r < 128.0)) return 127;
  return Clamp8(std::llround(r));
}

void QuantizeTensor(const float* x, std::size_t n, float scale, std::int8_t* q) noexcept {
  for (std::size_t i = 0; i < n; ++i) q[i] = QuantizeValue(x[i], scale);
}

void DequantizeTensor(const std::int8_t* q, std::size_t n, float scale, float* x) noexcept {
  for (std::size_t i = 0; i < n; ++i) x[i] = static_cast<float>(q[i]) * scale;
}

void FoldBatchNorm(float* w, float* bias, int kvol, int cin, int cout, const float* gamma,
                   const float* beta, const float* mean, const float* var, float eps) noexcept {
  for (int c = 0; c < cout; ++c) {
    const float g = gamma[c] / std::sqrt(var[c] + eps);
    for (int k = 0; k < kvol; ++k) {
      float* row = w + (static_cast<std::size_t>(k) * cout + c) * cin;
      for (int i = 0; i < cin; ++i) row[i] *= g;
    }
    bias[c] = (bias[c] - mean[c]) * g + beta[c];
  }
}

Status QuantizeConv(const float* w, const float* bias, int kvol, int cin, int cout, float in_scale,
                    float out_scale, QuantizedConv* q) {
  if (kvol < 1 || cin < 1 || cout < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "conv shape kvol {} cin {} cout {}", kvol, cin, cout);
  }
  if (!(in_scale > 0.0f) || !(out_scale > 0.0f)) {
    return Status::Error(StatusCode::kInvalidArgument, "scales must be > 0 (in {}, out {})", in_scale,
                         out_scale);
  }
  q->kvol = kvol;
  q->cin = cin;
  q->cout = cout;
  q->in_scale = in_scale;
  q->out_scale = out_scale;
  q->weights.assign(static_cast<std::size_t>(kvol) * cin * cout, 0);
  q->bias.assign(static_cast<std::size_t>(cout), 0);
  q->requant.assign(static_cast<std::size_t>(cout), QuantMultiplier{});
  q->weight_scale.assign(static_cast<std::size_t>(cout), 1.0f);
  for (int c = 0; c < cout; ++c) {
    float maxabs = 0.0f;
    for (int k = 0; k < kvol; ++k) {
      const float* row = w + (static_cast<std::size_t>(k) * cout + c) * cin;
      for (int i = 0; i < cin; ++i) maxabs = std::fmax(maxabs, std::fabs(row[i]));
    }
    const float sw = maxabs > 0.0f ? maxabs / 127.0f : 1.0f;
    q->weight_scale[static_cast<std::size_t>(c)] = sw;
    for (int k = 0; k < kvol; ++k) {
      const std::size_t base = (static_cast<std::size_t>(k) * cout + c) * cin;
      for (int i = 0; i < cin; ++i) {
        const long r = std::lround(static_cast<double>(w[base + static_cast<std::size_t>(i)]) / sw);
        q->weights[base + static_cast<std::size_t>(i)] =
            static_cast<std::int8_t>(r < -127 ? -127 : (r > 127 ? 127 : r));
      }
    }
    const double acc_scale = static_cast<double>(in_scale) * sw;
    const double b = bias != nullptr ? static_cast<double>(bias[c]) / acc_scale : 0.0;
    const double bmax = 1073741823.0;
    q->bias[static_cast<std::size_t>(c)] =
        static_cast<std::int32_t>(std::llround(b < -bmax ? -bmax : (b > bmax ? bmax : b)));
    q->requant[static_cast<std::size_t>(c)] = QuantizeMultiplier(acc_scale / out_scale);
  }
  return Status::Ok();
}

namespace {
// First row of a strictly increasing map whose target is >= u.
std::int32_t FirstAtOrAfter(const std::int32_t* map, std::int32_t n, std::int32_t u) noexcept {
  return u == 0 ? 0 : static_cast<std::int32_t>(std::lower_bound(map, map + n, u) - map);
}
}  // namespace

void UnionAddF32(const float* a, const std::int32_t* map_a, std::int32_t n_a, const float* b,
                 const std::int32_t* map_b, std::int32_t n_b, std::int32_t c, float* out, std::int32_t u_begin,
                 std::int32_t u_end) noexcept {
  std::int32_t i = FirstAtOrAfter(map_a, n_a, u_begin), j = FirstAtOrAfter(map_b, n_b, u_begin);
  for (std::int32_t u = u_begin; u < u_end; ++u) {
    float* o = out + static_cast<std::size_t>(u) * c;
    const float* ra = (i < n_a && map_a[i] == u) ? a + static_cast<std::size_t>(i++) * c : nullptr;
    const float* rb = (j < n_b && map_b[j] == u) ? b + static_cast<std::size_t>(j++) * c : nullptr;
    for (std::int32_t k = 0; k < c; ++k) o[k] = (ra ? ra[k] : 0.0f) + (rb ? rb[k] : 0.0f);
  }
}

AddRequant MakeAddRequant(float s_a, float s_b, float s_out) noexcept {
  AddRequant r;
  const double ra = static_cast<double>(s_a) / s_out;
  const double rb = static_cast<double>(s_b) / s_out;
  const double big = ra > rb ? ra : rb;
  if (!(big > 0.0)) return r;
  int exp = 0;
  std::frexp(big, &exp);  // big in [2^(exp-1), 2^exp)
  int t = 31 - exp;       // big * 2^t in [2^30, 2^31)
  t = t < 1 ? 1 : (t > 62 ? 62 : t);
  r.t = t;
  r.ma = std::llround(std::ldexp(ra, t));
  r.mb = std::llround(std::ldexp(rb, t));
  return r;
}

void UnionAddI8(const std::int8_t* a, const std::int32_t* map_a, std::int32_t n_a, const std::int8_t* b,
                const std::int32_t* map_b, std::int32_t n_b, std::int32_t c, const AddRequant& rq,
                std::int8_t* out, std::int32_t u_begin, std::int32_t u_end) noexcept {
  const std::int64_t round = std::int64_t{1} << (rq.t - 1);
  std::int32_t i = FirstAtOrAfter(map_a, n_a, u_begin), j = FirstAtOrAfter(map_b, n_b, u_begin);
  for (std::int32_t u = u_begin; u < u_end; ++u) {
    std::int8_t* o = out + static_cast<std::size_t>(u) * c;
    const std::int8_t* ra = (i < n_a && map_a[i] == u) ? a + static_cast<std::size_t>(i++) * c : nullptr;
    const std::int8_t* rb = (j < n_b && map_b[j] == u) ? b + static_cast<std::size_t>(j++) * c : nullptr;
    for (std::int32_t k = 0; k < c; ++k) {
      const std::int64_t va = ra ? ra[k] : 0;
      const std::int64_t vb = rb ? rb[k] : 0;
      o[k] = Clamp8((va * rq.ma + vb * rq.mb + round) >> rq.t);
    }
  }
}

void GatherRows(const float* src, std::int32_t c, const std::int32_t* rows, std::int32_t n, float* dst) noexcept {
  for (std::int32_t j = 0; j < n; ++j) {
    const float* s = src + static_cast<std::size_t>(rows[j]) * c;
    float* d = dst + static_cast<std::size_t>(j) * c;
    for (std::int32_t k = 0; k < c; ++k) d[k] = s[k];
  }
}

void GatherRows(const std::int8_t* src, std::int32_t c, const std::int32_t* rows, std::int32_t n,
                std::int8_t* dst) noexcept {
  for (std::int32_t j = 0; j < n; ++j) {
    const std::int8_t* s = src + static_cast<std::size_t>(rows[j]) * c;
    std::int8_t* d = dst + static_cast<std::size_t>(j) * c;
    for (std::int32_t k = 0; k < c; ++k) d[k] = s[k];
  }
}

}  // namespace voxtrav::kernels

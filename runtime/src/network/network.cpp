#include "voxtrav/runtime/network/network.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "voxtrav/kernels/quant.hpp"
#include "voxtrav/kernels/rulebook.hpp"
#include "voxtrav/kernels/sparse_conv.hpp"

namespace voxtrav::network {
namespace {

namespace k = voxtrav::kernels;
using C = StatusCode;

// Scale of the head's int8 output after the sigmoid table: traversability = q / 127.
constexpr float kSigmoidScale = 1.0f / 127.0f;

// A layer's weights from the file, reordered [out][kvol][in] -> [kvol][out][in] (the kernels').
struct LayerWeights {
  int kvol = 0, cin = 0, cout = 0;
  std::vector<float> w;              // fp32 files
  std::vector<float> b;
  std::vector<std::int8_t> wq;       // int8 files
  std::vector<std::int32_t> bq;
  std::vector<float> w_scale;
  float out_scale = 1.0f;
};

template <typename T>
std::vector<T> Reorder(const T* src, int cout, int kvol, int cin) {
  std::vector<T> dst(static_cast<std::size_t>(cout) * static_cast<std::size_t>(kvol) *
                     static_cast<std::size_t>(cin));
  for (int o = 0; o < cout; ++o) {
    for (int kk = 0; kk < kvol; ++kk) {
      for (int i = 0; i < cin; ++i) {
        dst[(static_cast<std::size_t>(kk) * static_cast<std::size_t>(cout) + static_cast<std::size_t>(o)) *
                static_cast<std::size_t>(cin) + static_cast<std::size_t>(i)] =
            src[(static_cast<std::size_t>(o) * static_cast<std::size_t>(kvol) + static_cast<std::size_t>(kk)) *
                    static_cast<std::size_t>(cin) + static_cast<std::size_t>(i)];
      }
    }
  }
  return dst;
}

// One convolution of the graph in either precision.
struct Conv {
  LayerWeights weights;
  k::SparseConvF32 f32;
  k::SparseConvI8 i8;
};

template <typename T>
struct Features {
  std::vector<T> data;  // rows x channels, capacity fixed at Plan
  T* get() noexcept { return data.data(); }
};

}  // namespace

struct Network::Impl {
  weights::Architecture arch;
  bool q = false;
  float input_scale = 1.0f;
  NetworkConfig config;
  bool planned = false;
  k::GridBounds bounds;
  std::unique_ptr<k::RulebookBuilder> builder;

  std::vector<Conv> enc, dec, prune;
  Conv head;

  // Level sets: enc_sets[0] = input, enc_sets[i + 1] = output of enc i.
  std::vector<k::CoordSet> enc_sets;
  std::vector<k::Rulebook> enc_rb, dec_rb, dec_sub_rb;
  std::vector<k::CoordSet> dec_sets, union_sets, kept_sets;
  k::Rulebook head_rb;
  std::vector<std::int32_t> map_a, map_b, kept_rows;
  std::vector<std::uint8_t> keep;

  // Per-level features (fp32 or int8, whichever the file needs), sized at Plan.
  std::vector<Features<float>> enc_f, dec_f, union_f, kept_f;
  std::vector<Features<std::int8_t>> enc_q, dec_q, union_q, kept_q;
  Features<float> logits_f, out_f;
  Features<std::int8_t> logits_q, out_q;
  std::vector<float> traversability;

  std::vector<LayerTiming> timings;

  // Calibration: max |value| of each layer's output over the recorded runs, in LayerNames order
  // (enc0..encL-1, then dec j at L + 2j and its pruning logits at L + 2j + 1, head logits at 3L).
  bool record = false;
  std::vector<float> ranges;
  void Note(std::size_t layer, const float* v, std::size_t n) noexcept {
    if (!record) return;
    float m = ranges[layer];
    for (std::size_t i = 0; i < n; ++i) m = std::max(m, std::fabs(v[i]));
    ranges[layer] = m;
  }

  Status LoadLayer(const weights::ModelFile& file, const std::string& name, Conv* conv);
  Status PlanConv(Conv* conv, k::Activation act, float in_scale, std::int32_t max_out);
  Status Forward(const k::Coord* input, std::int32_t n, bool plan_run) noexcept;
  std::int32_t MaxCells(int level) const noexcept {
    const k::GridBounds g = bounds.AtLevel(level);
    return g.nx * g.ny * g.nz;
  }
};

Network::Network() : impl_(new Impl()) {}
Network::~Network() = default;

const weights::Architecture& Network::architecture() const noexcept { return impl_->arch; }
bool Network::int8() const noexcept { return impl_->q; }
const std::vector<LayerTiming>& Network::timings() const noexcept { return impl_->timings; }

void Network::RecordRanges(bool on) {
  impl_->record = on && !impl_->q;
  if (impl_->record && impl_->ranges.empty()) {
    impl_->ranges.assign(3 * static_cast<std::size_t>(impl_->arch.levels()) + 1, 0.0f);
  }
}
const std::vector<float>& Network::ranges() const noexcept { return impl_->ranges; }

Status Network::Impl::LoadLayer(const weights::ModelFile& file, const std::string& name,
                                Conv* conv) {
  const weights::TensorView* w = file.FindTensor(name + ".weight");
  const weights::TensorView* b = file.FindTensor(name + ".bias");
  if (w == nullptr || b == nullptr) {
    return Status::Error(C::kInvalidArgument, "layer '{}' has no weight or bias tensor", name);
  }
  LayerWeights& lw = conv->weights;
  lw.cout = static_cast<int>(w->dims[0]);
  lw.kvol = static_cast<int>(w->dims[1]);
  lw.cin = static_cast<int>(w->dims[2]);
  if (!q) {
    lw.w = Reorder(w->f32(), lw.cout, lw.kvol, lw.cin);
    lw.b.assign(b->f32(), b->f32() + lw.cout);
    return Status::Ok();
  }
  lw.wq = Reorder(w->i8(), lw.cout, lw.kvol, lw.cin);
  lw.bq.assign(b->i32(), b->i32() + lw.cout);
  lw.w_scale = w->scales;
  const weights::MetaValue* s = file.FindMeta("quant." + name + ".output_scale");
  if (s == nullptr) return Status::Error(C::kInvalidArgument, "quant.{}.output_scale missing", name);
  lw.out_scale = static_cast<float>(s->d);
  return Status::Ok();
}

Status Network::Load(const weights::ModelFile& file, std::unique_ptr<Network>* out) {
  std::unique_ptr<Network> net(new Network());
  Impl& m = *net->impl_;
  m.arch = file.architecture();
  VOXTRAV_RETURN_IF_ERROR(m.arch.Validate());
  if (m.arch.levels() > k::kMaxLevel) {
    return Status::Error(C::kUnsupported, "{} levels exceed the kernels' {}", m.arch.levels(),
                         k::kMaxLevel);
  }
  m.q = m.arch.int8();
  if (m.q) {
    const weights::MetaValue* s = file.FindMeta("quant.input_scale");
    if (s == nullptr) return Status::Error(C::kInvalidArgument, "quant.input_scale missing");
    m.input_scale = static_cast<float>(s->d);
  }
  const int n = m.arch.levels();
  m.enc.resize(static_cast<std::size_t>(n));
  m.dec.resize(static_cast<std::size_t>(n));
  m.prune.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    VOXTRAV_RETURN_IF_ERROR(m.LoadLayer(file, "enc" + std::to_string(i), &m.enc[static_cast<std::size_t>(i)]));
    m.timings.push_back({"enc" + std::to_string(i), 0, 0});
  }
  for (int j = 0; j < n; ++j) {
    VOXTRAV_RETURN_IF_ERROR(m.LoadLayer(file, "dec" + std::to_string(j), &m.dec[static_cast<std::size_t>(j)]));
    VOXTRAV_RETURN_IF_ERROR(
        m.LoadLayer(file, "dec" + std::to_string(j) + ".prune", &m.prune[static_cast<std::size_t>(j)]));
    m.timings.push_back({"dec" + std::to_string(j), 0, 0});
  }
  VOXTRAV_RETURN_IF_ERROR(m.LoadLayer(file, "head", &m.head));
  m.timings.push_back({"head", 0, 0});
  m.bounds = {m.arch.input_dims[0], m.arch.input_dims[1], m.arch.input_dims[2]};
  *out = std::move(net);
  return Status::Ok();
}

Status Network::Impl::PlanConv(Conv* conv, k::Activation act, float in_scale, std::int32_t max_out) {
  const LayerWeights& lw = conv->weights;
  if (!q) {
    return conv->f32.Plan(lw.w.data(), lw.b.data(), lw.kvol, lw.cin, lw.cout, act, max_out);
  }
  k::QuantizedConv qc;
  qc.kvol = lw.kvol;
  qc.cin = lw.cin;
  qc.cout = lw.cout;
  qc.weights = lw.wq;
  qc.bias = lw.bq;
  qc.weight_scale = lw.w_scale;
  qc.in_scale = in_scale;
  qc.out_scale = lw.out_scale;
  for (int c = 0; c < lw.cout; ++c) {
    qc.requant.push_back(k::QuantizeMultiplier(static_cast<double>(in_scale) *
                                               static_cast<double>(lw.w_scale[static_cast<std::size_t>(c)]) /
                                               static_cast<double>(lw.out_scale)));
  }
  if (act == k::Activation::kElu) {
    qc.has_lut = true;
    qc.lut = k::BuildActivationLut(act, lw.out_scale, lw.out_scale);
  } else if (act == k::Activation::kSigmoid) {
    qc.has_lut = true;
    qc.lut = k::BuildActivationLut(act, lw.out_scale, kSigmoidScale);
  }
  return conv->i8.Plan(qc, max_out);
}

Status Network::Plan(const NetworkConfig& config) {
  Impl& m = *impl_;
  if (config.max_input_voxels < 1 || config.max_input_voxels > m.MaxCells(0)) {
    return Status::Error(C::kInvalidArgument, "max_input_voxels {} is outside 1..{} (the window)",
                         config.max_input_voxels, m.MaxCells(0));
  }
  m.config = config;
  const int n = m.arch.levels();
  const auto L = static_cast<std::size_t>(n);
  m.builder = std::make_unique<k::RulebookBuilder>(m.bounds, config.max_input_voxels);
  m.enc_sets.assign(L + 1, {});
  m.enc_rb.assign(L, {});
  m.dec_rb.assign(L, {});
  m.dec_sub_rb.assign(L, {});
  m.dec_sets.assign(L, {});
  m.union_sets.assign(L, {});
  m.kept_sets.assign(L, {});

  // Worst-case rows per level: the whole level of the window.
  auto rows = [&](int level) { return static_cast<std::size_t>(m.MaxCells(level)); };
  auto size_f = [&](Features<float>* f, std::size_t r, int c) {
    f->data.assign(r * static_cast<std::size_t>(c), 0.0f);
  };
  auto size_q = [&](Features<std::int8_t>* f, std::size_t r, int c) {
    f->data.assign(r * static_cast<std::size_t>(c), 0);
  };
  m.enc_f.assign(L + 1, {});
  m.enc_q.assign(L + 1, {});
  m.dec_f.assign(L, {});
  m.dec_q.assign(L, {});
  m.union_f.assign(L, {});
  m.union_q.assign(L, {});
  m.kept_f.assign(L, {});
  m.kept_q.assign(L, {});
  for (int i = 0; i <= n; ++i) {
    const int c = i == 0 ? m.arch.input_channels : m.arch.encoder_channels[static_cast<std::size_t>(i - 1)];
    if (m.q) size_q(&m.enc_q[static_cast<std::size_t>(i)], rows(i), c);
    else size_f(&m.enc_f[static_cast<std::size_t>(i)], rows(i), c);
  }
  for (int j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const int level = n - 1 - j;
    const int c = m.arch.decoder_channels[u];
    if (m.q) {
      size_q(&m.dec_q[u], rows(level), c);
      size_q(&m.union_q[u], rows(level), c);
      size_q(&m.kept_q[u], rows(level), c);
    } else {
      size_f(&m.dec_f[u], rows(level), c);
      size_f(&m.union_f[u], rows(level), c);
      size_f(&m.kept_f[u], rows(level), c);
    }
  }
  if (m.q) {
    size_q(&m.logits_q, rows(0), 1);
    size_q(&m.out_q, rows(0), m.arch.output_channels);
  } else {
    size_f(&m.logits_f, rows(0), 1);
    size_f(&m.out_f, rows(0), m.arch.output_channels);
  }
  m.traversability.assign(rows(0) * static_cast<std::size_t>(m.arch.output_channels), 0.0f);
  m.keep.assign(rows(0), 0);
  m.map_a.reserve(rows(0));
  m.map_b.reserve(rows(0));
  m.kept_rows.reserve(rows(0));

  // Kernels, planned for the worst case of their output level; activation scales chain.
  float in_scale = m.input_scale;
  for (int i = 0; i < n; ++i) {
    Conv& c = m.enc[static_cast<std::size_t>(i)];
    VOXTRAV_RETURN_IF_ERROR(
        m.PlanConv(&c, k::Activation::kElu, in_scale, static_cast<std::int32_t>(rows(i + 1)))
            .WithContext("enc" + std::to_string(i)));
    in_scale = c.weights.out_scale;
  }
  for (int j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const auto r = static_cast<std::int32_t>(rows(n - 1 - j));
    VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.dec[u], k::Activation::kElu, in_scale, r)
                                .WithContext("dec" + std::to_string(j)));
    in_scale = m.dec[u].weights.out_scale;
    VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.prune[u], k::Activation::kNone, in_scale, r)
                                .WithContext("dec" + std::to_string(j) + ".prune"));
  }
  // fp32 applies the sigmoid itself after the head, so calibration can see the logits.
  VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.head, m.q ? k::Activation::kSigmoid : k::Activation::kNone, in_scale,
                                     static_cast<std::int32_t>(rows(0)))
                              .WithContext("head"));

  // Grow every set, rulebook and scratch buffer to its maximum: the full window, all kept.
  std::vector<k::Coord> full;
  full.reserve(rows(0));
  for (std::int32_t x = 0; x < m.bounds.nx; ++x) {
    for (std::int32_t y = 0; y < m.bounds.ny; ++y) {
      for (std::int32_t z = 0; z < m.bounds.nz; ++z) full.push_back({x, y, z});
    }
  }
  m.planned = true;
  const Status s = m.Forward(full.data(), static_cast<std::int32_t>(full.size()), true);
  if (!s.ok()) {
    m.planned = false;
    return s.WithContext("plan run on the full window");
  }
  return Status::Ok();
}

std::size_t Network::planned_bytes() const noexcept {
  const Impl& m = *impl_;
  std::size_t bytes = 0;
  auto add_sets = [&](const std::vector<k::CoordSet>& v) {
    for (const auto& s : v) bytes += s.coords.capacity() * sizeof(k::Coord);
  };
  auto add_rb = [&](const k::Rulebook& rb) {
    bytes += (rb.in.capacity() + rb.out.capacity() + rb.offset_begin.capacity()) * sizeof(std::int32_t);
  };
  add_sets(m.enc_sets);
  add_sets(m.dec_sets);
  add_sets(m.union_sets);
  add_sets(m.kept_sets);
  for (const auto& rb : m.enc_rb) add_rb(rb);
  for (const auto& rb : m.dec_rb) add_rb(rb);
  for (const auto& rb : m.dec_sub_rb) add_rb(rb);
  add_rb(m.head_rb);
  for (const auto* v : {&m.enc_f, &m.dec_f, &m.union_f, &m.kept_f}) {
    for (const auto& f : *v) bytes += f.data.capacity() * sizeof(float);
  }
  for (const auto* v : {&m.enc_q, &m.dec_q, &m.union_q, &m.kept_q}) {
    for (const auto& f : *v) bytes += f.data.capacity();
  }
  bytes += (m.logits_f.data.capacity() + m.out_f.data.capacity() + m.traversability.capacity()) *
           sizeof(float);
  bytes += m.logits_q.data.capacity() + m.out_q.data.capacity() + m.keep.capacity();
  bytes += (m.map_a.capacity() + m.map_b.capacity() + m.kept_rows.capacity()) * sizeof(std::int32_t);
  return bytes;
}

Status Network::Run(const k::Coord* input, std::int32_t n, NetworkOutput* out) noexcept {
  Impl& m = *impl_;
  if (!m.planned) return Status::Error(C::kInvalidArgument, "Network::Run before Plan");
  if (n < 0 || n > m.config.max_input_voxels) {
    return Status::Error(C::kBudgetExceeded, "{} input voxels exceed the budget of {}", n,
                         m.config.max_input_voxels);
  }
  VOXTRAV_RETURN_IF_ERROR(m.Forward(input, n, false));
  const auto& final_set = m.kept_sets.back();
  out->size = final_set.size();
  out->channels = m.arch.output_channels;
  out->coords = final_set.coords.data();
  out->traversability = m.traversability.data();
  return Status::Ok();
}

Status Network::Impl::Forward(const k::Coord* input, std::int32_t n, bool plan_run) noexcept {
  using Clock = std::chrono::steady_clock;
  const int levels = arch.levels();
  std::size_t t = 0;
  auto tick = Clock::now();
  auto lap = [&](std::int32_t voxels) {
    const auto now = Clock::now();
    timings[t].ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now - tick).count();
    timings[t].out_voxels = voxels;
    ++t;
    tick = now;
  };

  // Input set and its features. The capacity was reserved by Plan's run over the full window, so
  // assign never reallocates here.
  k::CoordSet& in_set = enc_sets[0];
  in_set.level = 0;
  in_set.coords.assign(input, input + n);
  VOXTRAV_RETURN_IF_ERROR(k::ValidateCoordSet(in_set, bounds));
  const auto cin = static_cast<std::size_t>(arch.input_channels);
  if (q) {
    const std::int8_t one = k::QuantizeValue(1.0f, input_scale);
    std::fill(enc_q[0].data.begin(), enc_q[0].data.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(n) * cin), one);
  } else {
    std::fill(enc_f[0].data.begin(), enc_f[0].data.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(n) * cin), 1.0f);
  }

  for (int i = 0; i < levels; ++i) {
    const auto u = static_cast<std::size_t>(i);
    VOXTRAV_RETURN_IF_ERROR(builder->Strided(enc_sets[u], arch.encoder_kernel[u], &enc_sets[u + 1], &enc_rb[u]));
    if (q) {
      VOXTRAV_RETURN_IF_ERROR(enc[u].i8.Run(enc_rb[u], enc_q[u].get(), enc_q[u + 1].get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(enc[u].f32.Run(enc_rb[u], enc_f[u].get(), enc_f[u + 1].get()));
      Note(u, enc_f[u + 1].get(),
           static_cast<std::size_t>(enc_sets[u + 1].size()) * static_cast<std::size_t>(enc[u].weights.cout));
    }
    lap(enc_sets[u + 1].size());
  }

  const k::CoordSet* cur = &enc_sets[static_cast<std::size_t>(levels)];
  float* cur_f = q ? nullptr : enc_f[static_cast<std::size_t>(levels)].get();
  std::int8_t* cur_q = q ? enc_q[static_cast<std::size_t>(levels)].get() : nullptr;
  for (int j = 0; j < levels; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const int level = levels - 1 - j;
    const int c = arch.decoder_channels[u];
    VOXTRAV_RETURN_IF_ERROR(builder->Transposed(*cur, arch.decoder_kernel[u], &dec_sets[u], &dec_rb[u]));
    if (q) {
      VOXTRAV_RETURN_IF_ERROR(dec[u].i8.Run(dec_rb[u], cur_q, dec_q[u].get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(dec[u].f32.Run(dec_rb[u], cur_f, dec_f[u].get()));
      Note(static_cast<std::size_t>(levels) + 2 * u, dec_f[u].get(),
           static_cast<std::size_t>(dec_sets[u].size()) * static_cast<std::size_t>(c));
    }
    const float dec_scale = dec[u].weights.out_scale;
    // Skip addition on the union of the decoder's and the partner encoder level's voxels.
    const k::CoordSet* set = &dec_sets[u];
    float* f = q ? nullptr : dec_f[u].get();
    std::int8_t* fq = q ? dec_q[u].get() : nullptr;
    const k::CoordSet& partner = enc_sets[static_cast<std::size_t>(level)];
    if (arch.decoder_skip[u] == 1) {
      VOXTRAV_RETURN_IF_ERROR(k::UnionCoords(dec_sets[u], partner, &union_sets[u], &map_a, &map_b));
      if (q) {
        const float enc_scale = enc[static_cast<std::size_t>(level - 1)].weights.out_scale;
        const k::AddRequant rq = k::MakeAddRequant(dec_scale, enc_scale, dec_scale);
        k::UnionAddI8(dec_q[u].get(), map_a.data(), dec_sets[u].size(), enc_q[static_cast<std::size_t>(level)].get(),
                      map_b.data(), partner.size(), c, rq, union_q[u].get(), union_sets[u].size());
        fq = union_q[u].get();
      } else {
        k::UnionAddF32(dec_f[u].get(), map_a.data(), dec_sets[u].size(), enc_f[static_cast<std::size_t>(level)].get(),
                       map_b.data(), partner.size(), c, union_f[u].get(), union_sets[u].size());
        f = union_f[u].get();
        Note(static_cast<std::size_t>(levels) + 2 * u, f,
             static_cast<std::size_t>(union_sets[u].size()) * static_cast<std::size_t>(c));
      }
      set = &union_sets[u];
    }
    // Pruning: the 1x1x1 head's logit against the threshold (or, for benchmarks and the plan run,
    // a fixed keep rule).
    VOXTRAV_RETURN_IF_ERROR(builder->Submanifold(*set, 1, &dec_sub_rb[u]));
    const std::int32_t rows = set->size();
    if (plan_run) {
      std::fill(keep.begin(), keep.begin() + rows, std::uint8_t{1});
    } else if (config.keep_encoder_sets) {
      // Both sets are sorted: a merge walk marks the rows whose coordinate the partner has.
      std::int32_t p = 0;
      for (std::int32_t r = 0; r < rows; ++r) {
        const k::Coord& cr = set->coords[static_cast<std::size_t>(r)];
        while (p < partner.size() && partner.coords[static_cast<std::size_t>(p)] < cr) ++p;
        keep[static_cast<std::size_t>(r)] =
            p < partner.size() && partner.coords[static_cast<std::size_t>(p)] == cr ? 1 : 0;
      }
    }
    if (q) {
      VOXTRAV_RETURN_IF_ERROR(prune[u].i8.Run(dec_sub_rb[u], fq, logits_q.get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(prune[u].f32.Run(dec_sub_rb[u], f, logits_f.get()));
      Note(static_cast<std::size_t>(levels) + 2 * u + 1, logits_f.get(), static_cast<std::size_t>(rows));
    }
    if (!plan_run && !config.keep_encoder_sets) {
      const float prune_scale = prune[u].weights.out_scale;
      const auto threshold = static_cast<float>(arch.prune_threshold);
      for (std::int32_t r = 0; r < rows; ++r) {
        const float logit = q ? static_cast<float>(logits_q.data[static_cast<std::size_t>(r)]) * prune_scale
                              : logits_f.data[static_cast<std::size_t>(r)];
        keep[static_cast<std::size_t>(r)] = logit > threshold ? 1 : 0;
      }
    }
    VOXTRAV_RETURN_IF_ERROR(k::PruneCoords(*set, keep.data(), &kept_sets[u], &kept_rows));
    if (q) {
      k::GatherRows(fq, c, kept_rows.data(), kept_sets[u].size(), kept_q[u].get());
      cur_q = kept_q[u].get();
    } else {
      k::GatherRows(f, c, kept_rows.data(), kept_sets[u].size(), kept_f[u].get());
      cur_f = kept_f[u].get();
    }
    cur = &kept_sets[u];
    lap(cur->size());
  }

  VOXTRAV_RETURN_IF_ERROR(builder->Submanifold(*cur, 1, &head_rb));
  const std::size_t values = static_cast<std::size_t>(cur->size()) * static_cast<std::size_t>(arch.output_channels);
  if (q) {
    VOXTRAV_RETURN_IF_ERROR(head.i8.Run(head_rb, cur_q, out_q.get()));
    for (std::size_t i = 0; i < values; ++i) {
      traversability[i] = std::max(0.0f, static_cast<float>(out_q.data[i]) * kSigmoidScale);
    }
  } else {
    VOXTRAV_RETURN_IF_ERROR(head.f32.Run(head_rb, cur_f, out_f.get()));
    Note(3 * static_cast<std::size_t>(levels), out_f.get(), values);
    std::copy(out_f.data.begin(), out_f.data.begin() + static_cast<std::ptrdiff_t>(values), traversability.begin());
    k::ApplyActivation(k::Activation::kSigmoid, traversability.data(), values);
  }
  lap(cur->size());
  return Status::Ok();
}

}  // namespace voxtrav::network

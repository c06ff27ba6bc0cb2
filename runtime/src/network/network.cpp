#include "voxtrav/runtime/network/network.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "voxtrav/common/arena.hpp"
#include "voxtrav/kernels/quant.hpp"
#include "voxtrav/kernels/rulebook.hpp"
#include "voxtrav/kernels/sparse_conv.hpp"
#include "voxtrav/kernels/worker_pool.hpp"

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
  FixedBuffer<T> data;  // rows x channels: an arena span carved at Plan
  T* get() noexcept { return data.data(); }
};

// Worst-case size of every set (voxels) and rulebook (pairs) of one Run, for the configured
// max_input_voxels (see MemoryPlan). Decoder j works at level L-1-j; `level` sets are indexed
// like the Impl's buffers of the same name.
struct Sizes {
  std::vector<std::size_t> enc_sets, enc_pairs;             // L + 1 sets, L rulebooks
  std::vector<std::size_t> dec_sets, dec_pairs, kept_sets;  // L each; kept = the set after the skip
  std::size_t max_rows = 0;   // largest decoder-level set (keep mask, logits, prune maps)
  std::size_t max_pairs = 0;  // largest rulebook (the builder's candidate scratch)
};

// fn(r0, r1) over [0, rows) in chunks of kRowChunk rows, on the pool's participants (or this
// thread): the row loops of Forward, whose rows are independent.
constexpr std::int32_t kRowChunk = 2048;
template <typename Fn>
void ForRows(k::WorkerPool* pool, std::int32_t rows, Fn&& fn) noexcept {
  const std::int32_t chunks = (rows + kRowChunk - 1) / kRowChunk;
  if (pool == nullptr || chunks <= 1) {
    fn(std::int32_t{0}, rows);
    return;
  }
  auto chunk = [&](std::int32_t c, int) noexcept { fn(c * kRowChunk, std::min(rows, (c + 1) * kRowChunk)); };
  pool->ForEachChunk(chunks, chunk);
}

}  // namespace

struct Network::Impl {
  weights::Architecture arch;
  bool q = false;
  float input_scale = 1.0f;
  NetworkConfig config;
  bool planned = false;
  k::GridBounds bounds;
  std::unique_ptr<k::RulebookBuilder> builder;
  // The convolutions' workers (config.threads participants); nullptr with one thread.
  std::unique_ptr<k::WorkerPool> pool;

  std::vector<Conv> enc, dec, prune;
  Conv head;

  // Level sets: enc_sets[0] = input, enc_sets[i + 1] = output of enc i.
  std::vector<k::CoordSet> enc_sets;
  std::vector<k::Rulebook> enc_rb, dec_rb, dec_sub_rb;
  std::vector<k::CoordSet> dec_sets, union_sets, kept_sets;
  k::Rulebook head_rb;
  FixedBuffer<std::int32_t> map_a, map_b, kept_rows;
  FixedBuffer<std::uint8_t> keep;
  // int8 with one input channel: enc0 runs on its offset masks (its input rows are all the
  // quantized 1.0), one per level-1 voxel, and has no rulebook (SparseConvI8::RunConstantInput).
  bool constant_input = false;
  FixedBuffer<std::uint64_t> enc0_masks;

  // Per-level features (fp32 or int8, whichever the file needs), sized at Plan.
  std::vector<Features<float>> enc_f, dec_f, union_f, kept_f;
  std::vector<Features<std::int8_t>> enc_q, dec_q, union_q, kept_q;
  Features<float> logits_f, out_f;
  Features<std::int8_t> logits_q, out_q;
  FixedBuffer<float> traversability;

  // The memory plan and the one block every buffer above (sets, rulebooks, maps, features) is a
  // span of; the per-frame state of Run lives nowhere else but in the builder's fixed scratch.
  Sizes sizes;
  Arena arena;

  std::vector<LayerTiming> timings;

  // fp32 only: sees every layer's output (LayerObserver's order and contract).
  LayerObserver* observer = nullptr;
  void Note(std::size_t layer, const float* v, std::size_t n) noexcept {
    if (observer != nullptr) observer->OnLayerOutput(layer, v, n);
  }

  Status LoadLayer(const weights::ModelFile& file, const std::string& name, Conv* conv);
  Status PlanConv(Conv* conv, k::Activation act, float in_scale, std::int32_t max_out);
  Status Forward(const k::Coord* input, std::int32_t n, bool plan_run) noexcept;
  Sizes MemoryPlan() const;
  void Carve(ArenaCarver* a);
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

void Network::SetObserver(LayerObserver* observer) noexcept { impl_->observer = impl_->q ? nullptr : observer; }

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
  m.constant_input = m.q && m.arch.input_channels == 1;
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
    return conv->f32.Plan(lw.w.data(), lw.b.data(), lw.kvol, lw.cin, lw.cout, act, max_out, k::ActiveVariant(),
                          config.threads);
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
  return conv->i8.Plan(qc, max_out, k::ActiveVariant(), config.threads);
}

Status Network::Plan(const NetworkConfig& config) {
  Impl& m = *impl_;
  if (config.max_input_voxels < 1 || config.max_input_voxels > m.MaxCells(0)) {
    return Status::Error(C::kInvalidArgument, "max_input_voxels {} is outside 1..{} (the window)",
                         config.max_input_voxels, m.MaxCells(0));
  }
  if (config.threads < 1 || config.threads > NetworkConfig::kMaxThreads) {
    return Status::Error(C::kInvalidArgument, "inference threads {} is outside 1..{}", config.threads,
                         NetworkConfig::kMaxThreads);
  }
  m.planned = false;  // until this plan completes: after a failed re-plan Run refuses
  m.config = config;
  m.pool.reset();
  if (config.threads > 1) {
    m.pool = std::make_unique<k::WorkerPool>();
    VOXTRAV_RETURN_IF_ERROR(m.pool->Start(config.threads, "vt-inf-w").WithContext("network plan"));
  }
  const int n = m.arch.levels();
  const auto L = static_cast<std::size_t>(n);
  m.sizes = m.MemoryPlan();
  m.builder = std::make_unique<k::RulebookBuilder>(m.bounds, config.max_input_voxels, m.sizes.max_pairs);
  m.builder->SetPool(m.pool.get());
  m.enc_sets.clear();
  m.enc_sets.resize(L + 1);
  for (auto* v : {&m.dec_sets, &m.union_sets, &m.kept_sets}) {
    v->clear();
    v->resize(L);
  }
  for (auto* v : {&m.enc_rb, &m.dec_rb, &m.dec_sub_rb}) {
    v->clear();
    v->resize(L);
  }
  for (auto* v : {&m.enc_f, &m.dec_f, &m.union_f, &m.kept_f}) {
    v->clear();
    v->resize(v == &m.enc_f ? L + 1 : L);
  }
  for (auto* v : {&m.enc_q, &m.dec_q, &m.union_q, &m.kept_q}) {
    v->clear();
    v->resize(v == &m.enc_q ? L + 1 : L);
  }
  // Measure, allocate once, carve (arena.hpp).
  ArenaCarver measure;
  m.Carve(&measure);
  m.arena.Allocate(measure.bytes());
  ArenaCarver carve(&m.arena);
  m.Carve(&carve);
  if (carve.overflowed()) return Status::Error(C::kInternal, "network arena carved past its measured size");

  // Kernels, planned for the worst case of their output set; activation scales chain.
  auto i32 = [](std::size_t v) { return static_cast<std::int32_t>(v); };
  float in_scale = m.input_scale;
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    Conv& c = m.enc[u];
    VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&c, k::Activation::kElu, in_scale, i32(m.sizes.enc_sets[u + 1]))
                                .WithContext("enc" + std::to_string(i)));
    in_scale = c.weights.out_scale;
  }
  for (int j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.dec[u], k::Activation::kElu, in_scale, i32(m.sizes.dec_sets[u]))
                                .WithContext("dec" + std::to_string(j)));
    in_scale = m.dec[u].weights.out_scale;
    VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.prune[u], k::Activation::kNone, in_scale, i32(m.sizes.kept_sets[u]))
                                .WithContext("dec" + std::to_string(j) + ".prune"));
  }
  // fp32 applies the sigmoid itself after the head, so calibration can see the logits.
  VOXTRAV_RETURN_IF_ERROR(m.PlanConv(&m.head, m.q ? k::Activation::kSigmoid : k::Activation::kNone, in_scale,
                                     i32(m.sizes.kept_sets.back()))
                              .WithContext("head"));

  // A check of the plan (and the first touch of the arena's pages): the first max_input_voxels
  // cells of the window, every decoder voxel kept. A failure here is a bug in MemoryPlan.
  const auto want = static_cast<std::size_t>(config.max_input_voxels);
  std::vector<k::Coord> block;
  block.reserve(want);
  for (std::int32_t x = 0; x < m.bounds.nx; ++x) {
    for (std::int32_t y = 0; y < m.bounds.ny; ++y) {
      for (std::int32_t z = 0; z < m.bounds.nz && block.size() < want; ++z) block.push_back({x, y, z});
    }
  }
  m.planned = true;
  const Status s = m.Forward(block.data(), static_cast<std::int32_t>(block.size()), true);
  if (!s.ok()) {
    m.planned = false;
    return s.WithContext("plan check run");
  }
  return Status::Ok();
}

Sizes Network::Impl::MemoryPlan() const {
  const int n = arch.levels();
  const auto L = static_cast<std::size_t>(n);
  auto cells = [&](int level) { return static_cast<std::size_t>(MaxCells(level)); };
  Sizes z;
  z.enc_sets.assign(L + 1, 0);
  z.enc_pairs.assign(L, 0);
  z.dec_sets.assign(L, 0);
  z.dec_pairs.assign(L, 0);
  z.kept_sets.assign(L, 0);
  z.enc_sets[0] = static_cast<std::size_t>(config.max_input_voxels);
  for (std::size_t i = 0; i < L; ++i) {
    const k::MapCapacity c = k::StridedCapacity(z.enc_sets[i], arch.encoder_kernel[i], cells(static_cast<int>(i) + 1));
    z.enc_sets[i + 1] = c.out_voxels;
    z.enc_pairs[i] = c.pairs;
    if (i == 0 && constant_input) continue;  // no rulebook: offset masks
    z.max_pairs = std::max(z.max_pairs, c.pairs);
  }
  std::size_t cur = z.enc_sets[L];
  for (std::size_t j = 0; j < L; ++j) {
    const int level = n - 1 - static_cast<int>(j);
    const k::MapCapacity c = k::TransposedCapacity(cur, arch.decoder_kernel[j], cells(level));
    z.dec_sets[j] = c.out_voxels;
    z.dec_pairs[j] = c.pairs;
    // The skip's union adds the partner encoder level's voxels; pruning keeps at most all of them.
    z.kept_sets[j] = arch.decoder_skip[j] == 1
                         ? std::min(cells(level), c.out_voxels + z.enc_sets[static_cast<std::size_t>(level)])
                         : c.out_voxels;
    cur = z.kept_sets[j];
    z.max_rows = std::max(z.max_rows, cur);
    z.max_pairs = std::max({z.max_pairs, c.pairs, cur});
  }
  return z;
}

void Network::Impl::Carve(ArenaCarver* a) {
  const int n = arch.levels();
  const auto L = static_cast<std::size_t>(n);
  auto features = [&](std::size_t rows, int channels, std::size_t at, std::vector<Features<float>>* f,
                      std::vector<Features<std::int8_t>>* fq) {
    const std::size_t count = rows * static_cast<std::size_t>(channels);
    if (q) (*fq)[at].data = a->Take<std::int8_t>(count);
    else (*f)[at].data = a->Take<float>(count);
  };
  auto rulebook = [&](k::Rulebook* rb, std::size_t pairs) {
    rb->in = a->Take<std::int32_t>(pairs);
    rb->out = a->Take<std::int32_t>(pairs);
  };
  for (std::size_t i = 0; i <= L; ++i) {
    enc_sets[i].coords = a->Take<k::Coord>(sizes.enc_sets[i]);
    features(sizes.enc_sets[i], i == 0 ? arch.input_channels : arch.encoder_channels[i - 1], i, &enc_f, &enc_q);
    if (i == 0 && constant_input) {
      enc0_masks = a->Take<std::uint64_t>(sizes.enc_sets[1]);
    } else if (i < L) {
      rulebook(&enc_rb[i], sizes.enc_pairs[i]);
    }
  }
  std::size_t map_b_rows = 0;
  for (std::size_t j = 0; j < L; ++j) {
    const int c = arch.decoder_channels[j];
    dec_sets[j].coords = a->Take<k::Coord>(sizes.dec_sets[j]);
    features(sizes.dec_sets[j], c, j, &dec_f, &dec_q);
    rulebook(&dec_rb[j], sizes.dec_pairs[j]);
    if (arch.decoder_skip[j] == 1) {
      union_sets[j].coords = a->Take<k::Coord>(sizes.kept_sets[j]);
      features(sizes.kept_sets[j], c, j, &union_f, &union_q);
      map_b_rows = std::max(map_b_rows, sizes.enc_sets[L - 1 - j]);
    }
    rulebook(&dec_sub_rb[j], sizes.kept_sets[j]);
    kept_sets[j].coords = a->Take<k::Coord>(sizes.kept_sets[j]);
    features(sizes.kept_sets[j], c, j, &kept_f, &kept_q);
  }
  const std::size_t out_rows = sizes.kept_sets.back();
  const auto out_values = out_rows * static_cast<std::size_t>(arch.output_channels);
  rulebook(&head_rb, out_rows);
  map_a = a->Take<std::int32_t>(*std::max_element(sizes.dec_sets.begin(), sizes.dec_sets.end()));
  map_b = a->Take<std::int32_t>(map_b_rows);
  kept_rows = a->Take<std::int32_t>(sizes.max_rows);
  keep = a->Take<std::uint8_t>(sizes.max_rows);
  if (q) {
    logits_q.data = a->Take<std::int8_t>(sizes.max_rows);
    out_q.data = a->Take<std::int8_t>(out_values);
  } else {
    logits_f.data = a->Take<float>(sizes.max_rows);
    out_f.data = a->Take<float>(out_values);
  }
  traversability = a->Take<float>(out_values);
}

std::size_t Network::planned_bytes() const noexcept {
  const Impl& m = *impl_;
  // The arena, plus the builder's candidate scratch (one uint8 offset and two int32 rows a pair).
  return m.arena.bytes() + (m.builder ? m.builder->max_pairs() * (1 + 2 * sizeof(std::int32_t)) : 0);
}

Status Network::Run(const k::Coord* input, std::int32_t n, NetworkOutput* out) noexcept {
  Impl& m = *impl_;
  if (!m.planned) return Status::Error(C::kInvalidArgument, "Network::Run before Plan");
  if (n < 0 || n > m.config.max_input_voxels) {
    return Status::Error(C::kBudgetExceeded, "{} input voxels exceed the budget of {}", n,
                         m.config.max_input_voxels);
  }
  if (m.pool) m.pool->Wake();  // the workers' wake-up overlaps the input copy and first build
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

  // Input set and its features (Run checked n against the input set's capacity, max_input_voxels).
  k::CoordSet& in_set = enc_sets[0];
  in_set.level = 0;
  if (!in_set.coords.Assign(input, static_cast<std::size_t>(n))) {
    return Status::Error(C::kBudgetExceeded, "{} input voxels exceed the planned {}", n, in_set.coords.capacity());
  }
  // The first map's builder call validates the input set (sorted, unique, inside the window).
  const auto cin = static_cast<std::size_t>(arch.input_channels);
  if (q) {
    const std::int8_t one = k::QuantizeValue(1.0f, input_scale);
    std::fill(enc_q[0].data.begin(), enc_q[0].data.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(n) * cin), one);
  } else {
    std::fill(enc_f[0].data.begin(), enc_f[0].data.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(n) * cin), 1.0f);
  }

  for (int i = 0; i < levels; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (i == 0 && constant_input) {
      VOXTRAV_RETURN_IF_ERROR(builder->StridedOffsetMasks(enc_sets[0], arch.encoder_kernel[0],
                                                          &enc_sets[1], &enc0_masks));
      VOXTRAV_RETURN_IF_ERROR(enc[0].i8.RunConstantInput(enc0_masks.data(), enc_sets[1].size(),
                                                         k::QuantizeValue(1.0f, input_scale), enc_q[1].get(),
                                                         pool.get()));
      lap(enc_sets[1].size());
      continue;
    }
    VOXTRAV_RETURN_IF_ERROR(builder->Strided(enc_sets[u], arch.encoder_kernel[u], &enc_sets[u + 1], &enc_rb[u]));
    if (q) {
      VOXTRAV_RETURN_IF_ERROR(enc[u].i8.Run(enc_rb[u], enc_q[u].get(), enc_q[u + 1].get(), pool.get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(enc[u].f32.Run(enc_rb[u], enc_f[u].get(), enc_f[u + 1].get(), pool.get()));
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
      VOXTRAV_RETURN_IF_ERROR(dec[u].i8.Run(dec_rb[u], cur_q, dec_q[u].get(), pool.get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(dec[u].f32.Run(dec_rb[u], cur_f, dec_f[u].get(), pool.get()));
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
      VOXTRAV_RETURN_IF_ERROR(k::UnionCoords(dec_sets[u], partner, &union_sets[u], &map_a, &map_b, pool.get()));
      const std::size_t e = static_cast<std::size_t>(level);
      if (q) {
        const float enc_scale = enc[static_cast<std::size_t>(level - 1)].weights.out_scale;
        const k::AddRequant rq = k::MakeAddRequant(dec_scale, enc_scale, dec_scale);
        ForRows(pool.get(), union_sets[u].size(), [&](std::int32_t r0, std::int32_t r1) noexcept {
          k::UnionAddI8(dec_q[u].get(), map_a.data(), dec_sets[u].size(), enc_q[e].get(), map_b.data(),
                        partner.size(), c, rq, union_q[u].get(), r0, r1);
        });
        fq = union_q[u].get();
      } else {
        ForRows(pool.get(), union_sets[u].size(), [&](std::int32_t r0, std::int32_t r1) noexcept {
          k::UnionAddF32(dec_f[u].get(), map_a.data(), dec_sets[u].size(), enc_f[e].get(), map_b.data(),
                         partner.size(), c, union_f[u].get(), r0, r1);
        });
        f = union_f[u].get();
        Note(static_cast<std::size_t>(levels) + 2 * u, f,
             static_cast<std::size_t>(union_sets[u].size()) * static_cast<std::size_t>(c));
      }
      set = &union_sets[u];
    }
    // Pruning: the 1x1x1 head's logit against the threshold (or, for benchmarks and the plan check,
    // a fixed keep rule).
    VOXTRAV_RETURN_IF_ERROR(builder->Submanifold(*set, 1, &dec_sub_rb[u]));
    const std::int32_t rows = set->size();
    if (plan_run) {
      std::fill(keep.begin(), keep.begin() + rows, std::uint8_t{1});
    } else if (config.keep_encoder_sets) {
      // Both sets are sorted: a merge walk marks the rows whose coordinate the partner has (each
      // chunk starts its walk at its first row's place in the partner).
      const k::Coord* pc = partner.coords.data();
      const std::int32_t pn = partner.size();
      ForRows(pool.get(), rows, [&](std::int32_t r0, std::int32_t r1) noexcept {
        std::int32_t p = r0 < r1 ? static_cast<std::int32_t>(
                                       std::lower_bound(pc, pc + pn, set->coords[static_cast<std::size_t>(r0)]) - pc)
                                 : pn;
        for (std::int32_t r = r0; r < r1; ++r) {
          const k::Coord& cr = set->coords[static_cast<std::size_t>(r)];
          while (p < pn && pc[p] < cr) ++p;
          keep[static_cast<std::size_t>(r)] = p < pn && pc[p] == cr ? 1 : 0;
        }
      });
    }
    if (q) {
      VOXTRAV_RETURN_IF_ERROR(prune[u].i8.Run(dec_sub_rb[u], fq, logits_q.get(), pool.get()));
    } else {
      VOXTRAV_RETURN_IF_ERROR(prune[u].f32.Run(dec_sub_rb[u], f, logits_f.get(), pool.get()));
      Note(static_cast<std::size_t>(levels) + 2 * u + 1, logits_f.get(), static_cast<std::size_t>(rows));
    }
    if (!plan_run && !config.keep_encoder_sets) {
      const float prune_scale = prune[u].weights.out_scale;
      const auto threshold = static_cast<float>(arch.prune_threshold);
      ForRows(pool.get(), rows, [&](std::int32_t r0, std::int32_t r1) noexcept {
        for (std::int32_t r = r0; r < r1; ++r) {
          const float logit = q ? static_cast<float>(logits_q.data[static_cast<std::size_t>(r)]) * prune_scale
                                : logits_f.data[static_cast<std::size_t>(r)];
          keep[static_cast<std::size_t>(r)] = logit > threshold ? 1 : 0;
        }
      });
    }
    VOXTRAV_RETURN_IF_ERROR(k::PruneCoords(*set, keep.data(), &kept_sets[u], &kept_rows, pool.get()));
    const auto cs = static_cast<std::size_t>(c);
    ForRows(pool.get(), kept_sets[u].size(), [&](std::int32_t r0, std::int32_t r1) noexcept {
      const std::int32_t* rows_from = kept_rows.data() + r0;
      const auto at = static_cast<std::size_t>(r0) * cs;
      if (q) {
        k::GatherRows(fq, c, rows_from, r1 - r0, kept_q[u].get() + at);
      } else {
        k::GatherRows(f, c, rows_from, r1 - r0, kept_f[u].get() + at);
      }
    });
    if (q) {
      cur_q = kept_q[u].get();
    } else {
      cur_f = kept_f[u].get();
    }
    cur = &kept_sets[u];
    lap(cur->size());
  }

  VOXTRAV_RETURN_IF_ERROR(builder->Submanifold(*cur, 1, &head_rb));
  const std::size_t values = static_cast<std::size_t>(cur->size()) * static_cast<std::size_t>(arch.output_channels);
  if (q) {
    VOXTRAV_RETURN_IF_ERROR(head.i8.Run(head_rb, cur_q, out_q.get(), pool.get()));
    const auto ch = static_cast<std::size_t>(arch.output_channels);
    ForRows(pool.get(), cur->size(), [&](std::int32_t r0, std::int32_t r1) noexcept {
      for (std::size_t i = static_cast<std::size_t>(r0) * ch; i < static_cast<std::size_t>(r1) * ch; ++i) {
        traversability[i] = std::max(0.0f, static_cast<float>(out_q.data[i]) * kSigmoidScale);
      }
    });
  } else {
    VOXTRAV_RETURN_IF_ERROR(head.f32.Run(head_rb, cur_f, out_f.get(), pool.get()));
    Note(3 * static_cast<std::size_t>(levels), out_f.get(), values);
    std::copy(out_f.data.begin(), out_f.data.begin() + values, traversability.begin());
    k::ApplyActivation(k::Activation::kSigmoid, traversability.data(), values);
  }
  lap(cur->size());
  return Status::Ok();
}

}  // namespace voxtrav::network

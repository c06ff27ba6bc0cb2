// Sparse convolution front end: Plan (checks, packing through the variant's table) and Run.
#include "voxtrav/kernels/sparse_conv.hpp"

#include <algorithm>
#include <cstring>

#include "sparse_conv_ops.hpp"
#include "voxtrav/kernels/worker_pool.hpp"

namespace voxtrav::kernels {

namespace detail {
VOXTRAV_KERNEL_FAMILY_TABLE(SparseConv)
}  // namespace detail

namespace {

std::size_t Lines(std::size_t bytes) { return (bytes + sizeof(detail::CacheLine) - 1) / sizeof(detail::CacheLine); }

Status ResolveOps(Variant variant, const detail::SparseConvOps** ops) {
  const detail::SparseConvOps* o = detail::SparseConvOpsFor(variant);
  if (o == nullptr || !VariantRunnable(variant, DetectCpuFeatures())) {
    return Status::Error(StatusCode::kUnsupported, "kernel variant {} is not {} ", VariantName(variant),
                         o == nullptr ? "compiled in" : "supported by this CPU");
  }
  *ops = o;
  return Status::Ok();
}

Status CheckRulebook(const Rulebook& rb, int kvol, std::int32_t max_out) noexcept {
  if (rb.kvol != kvol || kvol > kMaxKernelVolume) {
    return Status::Error(StatusCode::kInvalidArgument, "rulebook has {} offsets, layer has {}", rb.kvol, kvol);
  }
  if (rb.in.size() != rb.out.size() || rb.in.size() != static_cast<std::size_t>(rb.offset_begin[kvol])) {
    return Status::Error(StatusCode::kInvalidArgument, "rulebook pair arrays ({} in, {} out) disagree with its {} "
                         "offset groups' {} pairs", rb.in.size(), rb.out.size(), kvol, rb.offset_begin[kvol]);
  }
  if (rb.n_out > max_out) {
    return Status::Error(StatusCode::kBudgetExceeded, "rulebook has {} output rows, Plan sized {}", rb.n_out,
                         max_out);
  }
  return Status::Ok();
}

// ConvI8Job::pointwise: one offset whose pairs are (p, p) for every output row p.
bool Pointwise(const Rulebook& rb) noexcept {
  if (rb.kvol != 1 || rb.pairs() != rb.n_out || rb.n_in < rb.n_out) return false;
  // Branch-free over every pair (int, not bool: clang's -Wbitwise-instead-of-logical).
  int identity = 1;
  for (std::int32_t p = 0; p < rb.n_out; ++p) {
    const auto u = static_cast<std::size_t>(p);
    identity &= static_cast<int>(rb.in[u] == p) & static_cast<int>(rb.out[u] == p);
  }
  return identity != 0;
}

// RunConstantInput's weight sums: rows of cout rounded up to whole chunks (zeros past cout).
constexpr std::size_t kSumChunk = 8;
std::size_t SumWidth(int cout) { return (static_cast<std::size_t>(cout) + kSumChunk - 1) / kSumChunk * kSumChunk; }

detail::RulebookView View(const Rulebook& rb) noexcept {
  return detail::RulebookView{rb.offset_begin.data(), rb.offset_begin.data() + 1, rb.in.data(), rb.out.data(),
                              rb.kvol};
}

// Theory of operation (Run with a pool): the output rows are cut into chunks of ChunkRows(rb) rows
// (the last one shorter), claimed through the pool's per-thread shares (worker_pool.hpp). Within an
// offset, pairs are in strictly ascending output row order (rulebook.hpp), so the pairs feeding
// chunk [r0, r1) are one contiguous run per offset, found by binary search: [lower_bound(r0),
// lower_bound(r1)). A chunk initializes, accumulates (offset by offset, in rulebook order),
// requantizes and writes its own rows only, so every row sees exactly the same operations in the
// same order as in a one-thread Run: the result is bit-identical for any pool size and any chunk
// size, int8 and fp32 alike.
constexpr std::int32_t kChunkRows = 512;

std::int32_t Chunks(std::int32_t rows, std::int32_t chunk_rows = kChunkRows) noexcept {
  return (rows + chunk_rows - 1) / chunk_rows;
}

// Rows per chunk of a map: about kChunkPairs pairs, so that a layer whose rows have many pairs (a
// strided kernel-4 map: up to 64 a row) still splits into enough chunks to balance, and rows of one
// or two pairs (transposed and 1x1x1 maps) come kChunkRows at a time. Between kMinChunkRows and
// kChunkRows, a multiple of 16 (the kernels' row blocks).
constexpr std::int64_t kChunkPairs = 4096;
constexpr std::int32_t kMinChunkRows = 32;
std::int32_t ChunkRows(const Rulebook& rb) noexcept {
  if (rb.n_out <= 0) return kChunkRows;
  const std::int64_t per_row = std::max<std::int64_t>(1, static_cast<std::int64_t>(rb.pairs()) / rb.n_out);
  const auto rows = static_cast<std::int32_t>(std::clamp<std::int64_t>(kChunkPairs / per_row, kMinChunkRows, kChunkRows));
  return rows / 16 * 16;
}

// The view of rb restricted to output rows [r0, r1), its offset ranges written to begin / end.
detail::RulebookView ChunkView(const Rulebook& rb, bool pointwise, std::int32_t r0, std::int32_t r1,
                               std::int32_t* begin, std::int32_t* end) noexcept {
  if (pointwise) {  // pair p is (p, p)
    begin[0] = r0;
    end[0] = r1;
  } else {
    const std::int32_t* out = rb.out.data();
    for (int k = 0; k < rb.kvol; ++k) {
      const std::int32_t* lo = out + rb.offset_begin[static_cast<std::size_t>(k)];
      const std::int32_t* hi = out + rb.offset_begin[static_cast<std::size_t>(k) + 1];
      const std::int32_t* b = std::lower_bound(lo, hi, r0);
      begin[k] = static_cast<std::int32_t>(b - out);
      end[k] = static_cast<std::int32_t>(std::lower_bound(b, hi, r1) - out);
    }
  }
  return detail::RulebookView{begin, end, rb.in.data(), rb.out.data(), rb.kvol};
}

Status CheckPool(const WorkerPool* pool, int planned) noexcept {
  if (pool != nullptr && pool->size() > planned) {
    return Status::Error(StatusCode::kInvalidArgument, "a pool of {} threads, Plan sized scratch for {}",
                         pool->size(), planned);
  }
  return Status::Ok();
}

// A ran slot no chunk wrote (not a variant).
constexpr Variant kNotRun = static_cast<Variant>(kVariantCount);

// The variant that ran: every participant that ran a chunk wrote its slot (all the same code).
Variant Ran(const std::vector<Variant>& slots, Variant fallback) noexcept {
  for (Variant v : slots) {
    if (v != kNotRun) return v;
  }
  return fallback;
}

// Runs `conv` (a variant's conv_i8 / conv_f32) over every chunk of job's rows on the pool, each
// chunk with its own pair ranges, participant scratch and ran slot, then after(part) on the same
// participant; returns the variant that ran.
template <typename Job, typename After>
Variant RunChunks(WorkerPool* pool, const Rulebook& rb, bool pointwise, const Job& job, void (*conv)(const Job&),
                  detail::CacheLine* scratch, std::size_t scratch_lines, std::vector<Variant>* ran_slots,
                  Variant ran, After&& after) noexcept {
  std::fill(ran_slots->begin(), ran_slots->end(), kNotRun);
  const std::int32_t chunk_rows = ChunkRows(rb);
  auto chunk = [&](std::int32_t c, int t) noexcept {
    std::int32_t begin[kMaxKernelVolume], end[kMaxKernelVolume];
    Job part = job;
    part.row_begin = c * chunk_rows;
    part.row_end = std::min(rb.n_out, part.row_begin + chunk_rows);
    part.rb = ChunkView(rb, pointwise, part.row_begin, part.row_end, begin, end);
    part.scratch = scratch + static_cast<std::size_t>(t) * scratch_lines;
    part.ran = &(*ran_slots)[static_cast<std::size_t>(t)];
    conv(part);
    after(part);
  };
  pool->ForEachChunk(Chunks(rb.n_out, chunk_rows), chunk);
  return Ran(*ran_slots, ran);
}

}  // namespace

Status SparseConvI8::Plan(const QuantizedConv& q, std::int32_t max_out_voxels, Variant variant, int threads) {
  VOXTRAV_RETURN_IF_ERROR(ResolveOps(variant, &ops_));
  if (q.kvol < 1 || q.cin < 1 || q.cout < 1 || max_out_voxels < 0 || threads < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "conv shape kvol {} cin {} cout {} max_out {}", q.kvol,
                         q.cin, q.cout, max_out_voxels);
  }
  const std::size_t nw = static_cast<std::size_t>(q.kvol) * q.cin * q.cout;
  if (q.weights.size() != nw || q.bias.size() != static_cast<std::size_t>(q.cout) ||
      q.requant.size() != static_cast<std::size_t>(q.cout)) {
    return Status::Error(StatusCode::kInvalidArgument, "quantized conv arrays do not match its shape");
  }
  for (std::int8_t w : q.weights) {
    if (w == -128) return Status::Error(StatusCode::kInvalidArgument, "int8 weight -128 (must be in [-127, 127])");
  }
  // |acc| <= |bias| + kvol * cin * 128 * 127 must stay below 2^31.
  const std::int64_t worst = static_cast<std::int64_t>(q.kvol) * q.cin * 128 * 127;
  for (int c = 0; c < q.cout; ++c) {
    const std::int64_t b = q.bias[static_cast<std::size_t>(c)];
    if (worst + (b < 0 ? -b : b) >= (std::int64_t{1} << 31)) {
      return Status::Error(StatusCode::kInvalidArgument, "channel {}: int32 accumulator could overflow", c);
    }
    const QuantMultiplier& m = q.requant[static_cast<std::size_t>(c)];
    if (m.shift < -31 || m.shift > 30 || m.multiplier < 0) {
      return Status::Error(StatusCode::kInvalidArgument, "channel {}: multiplier {} shift {} out of range", c,
                           m.multiplier, m.shift);
    }
  }
  variant_ = variant;
  ran_ = variant;
  kvol_ = q.kvol;
  cin_ = q.cin;
  cout_ = q.cout;
  cout_pad_ = ops_->cout_pad(q.cout);
  max_out_ = max_out_voxels;
  weights_.assign(Lines(ops_->i8_weight_bytes(kvol_, cin_, cout_)), detail::CacheLine{});
  ops_->pack_i8(q.weights.data(), kvol_, cin_, cout_, weights_.data());
  acc_.assign(Lines(static_cast<std::size_t>(max_out_) * cout_pad_ * sizeof(std::int32_t)) + 1, detail::CacheLine{});
  threads_ = threads;
  scratch_lines_ = Lines(ops_->i8_scratch_bytes(cin_)) + 1;
  scratch_.assign(scratch_lines_ * static_cast<std::size_t>(threads), detail::CacheLine{});
  ran_slots_.assign(static_cast<std::size_t>(threads), kNotRun);
  bias_.assign(static_cast<std::size_t>(cout_pad_), 0);
  // Padding channels: multiplier 0 (output 0) with the smallest shift, so that they never keep a
  // variant off a fast path that requires small multipliers.
  mult_.assign(static_cast<std::size_t>(cout_pad_), 0);
  shift_.assign(static_cast<std::size_t>(cout_pad_), -31);
  for (int c = 0; c < cout_; ++c) {
    bias_[static_cast<std::size_t>(c)] = q.bias[static_cast<std::size_t>(c)];
    mult_[static_cast<std::size_t>(c)] = q.requant[static_cast<std::size_t>(c)].multiplier;
    shift_[static_cast<std::size_t>(c)] = q.requant[static_cast<std::size_t>(c)].shift;
  }
  has_lut_ = q.has_lut;
  std::memcpy(lut_, q.lut.data(), sizeof(lut_));
  nibble_sums_.clear();
  if (cin_ == 1) {
    const int nibbles = (kvol_ + 3) / 4;
    const std::size_t width = SumWidth(cout_);
    nibble_sums_.assign(static_cast<std::size_t>(nibbles) * 16 * width, 0);
    for (int n = 0; n < nibbles; ++n) {
      for (int v = 0; v < 16; ++v) {
        std::int32_t* sums =
            nibble_sums_.data() +
            (static_cast<std::size_t>(n) * 16 + static_cast<std::size_t>(v)) * width;
        for (int b = 0; b < 4; ++b) {
          const int k = 4 * n + b;
          if ((v >> b & 1) == 0 || k >= kvol_) continue;
          for (int c = 0; c < cout_; ++c) sums[c] += q.weights[static_cast<std::size_t>(k) * cout_ + c];
        }
      }
    }
  }
  return Status::Ok();
}

Status SparseConvI8::RunConstantInput(const std::uint64_t* masks, std::int32_t n_out, std::int8_t x,
                                      std::int8_t* y, WorkerPool* pool) noexcept {
  if (ops_ == nullptr) return Status::Error(StatusCode::kInvalidArgument, "Run before a successful Plan");
  if (cin_ != 1) {
    return Status::Error(StatusCode::kInvalidArgument, "a constant-input run needs 1 input channel, the layer has {}",
                         cin_);
  }
  if (n_out < 0 || n_out > max_out_) {
    return Status::Error(StatusCode::kBudgetExceeded, "{} output rows, Plan sized {}", n_out, max_out_);
  }
  auto rows = [&](std::int32_t c, int) noexcept {
    ConstantInputRows(masks, c * kChunkRows, std::min(n_out, (c + 1) * kChunkRows), x, y);
  };
  if (pool != nullptr) {
    pool->ForEachChunk(Chunks(n_out), rows);
  } else {
    ConstantInputRows(masks, 0, n_out, x, y);
  }
  return Status::Ok();
}

void SparseConvI8::ConstantInputRows(const std::uint64_t* masks, std::int32_t r0, std::int32_t r1, std::int8_t x,
                                     std::int8_t* y) const noexcept {
  const int nibbles = (kvol_ + 3) / 4;
  const std::size_t width = SumWidth(cout_);
  const auto cout = static_cast<std::size_t>(cout_);
  for (std::int32_t o = r0; o < r1; ++o) {
    const std::uint64_t m = masks[o];
    std::int8_t* yo = y + static_cast<std::size_t>(o) * cout;
    for (std::size_t c0 = 0; c0 < cout; c0 += kSumChunk) {
      std::int32_t sum[kSumChunk] = {};  // a fixed-width chunk: stays in vector registers
      for (int n = 0; n < nibbles; ++n) {
        const std::int32_t* t = nibble_sums_.data() +
                                (static_cast<std::size_t>(n) * 16 + ((m >> (4 * n)) & 15)) * width +
                                c0;
        for (std::size_t c = 0; c < kSumChunk; ++c) sum[c] += t[c];
      }
      const std::size_t end = std::min(cout - c0, kSumChunk);
      for (std::size_t c = 0; c < end; ++c) {
        // Requantize (quant.hpp) restated inline: the out-of-line call per value cost this path
        // about a tenth of its time. The tests hold it equal to every variant's Run.
        const int rs = 31 - shift_[c0 + c];
        const std::int64_t p =
            static_cast<std::int64_t>(bias_[c0 + c] + x * sum[c]) * mult_[c0 + c] +
            (std::int64_t{1} << (rs - 1));
        const std::int64_t v = p >> rs;
        const auto r = static_cast<std::int8_t>(v < -128 ? -128 : (v > 127 ? 127 : v));
        yo[c0 + c] = has_lut_ ? lut_[r + 128] : r;
      }
    }
  }
}

Status SparseConvI8::Run(const Rulebook& rb, const std::int8_t* x, std::int8_t* y, WorkerPool* pool) noexcept {
  if (ops_ == nullptr) return Status::Error(StatusCode::kInvalidArgument, "Run before a successful Plan");
  VOXTRAV_RETURN_IF_ERROR(CheckRulebook(rb, kvol_, max_out_));
  VOXTRAV_RETURN_IF_ERROR(CheckPool(pool, threads_));
  detail::ConvI8Job job{};
  job.x = x;
  job.cin = cin_;
  job.rb = View(rb);
  job.weights = weights_.data();
  job.cout = cout_;
  job.cout_pad = cout_pad_;
  job.bias = bias_.data();
  job.multiplier = mult_.data();
  job.shift = shift_.data();
  job.lut = has_lut_ ? lut_ : nullptr;
  job.acc = reinterpret_cast<std::int32_t*>(acc_.data());
  job.scratch = scratch_.data();
  job.y = y;
  job.row_begin = 0;
  job.row_end = rb.n_out;
  job.pointwise = Pointwise(rb);
  job.ran = &ran_;
  if (pool == nullptr || pool->size() == 1 || Chunks(rb.n_out, ChunkRows(rb)) <= 1) {
    ops_->conv_i8(job);
    return Status::Ok();
  }
  ran_ = RunChunks(pool, rb, job.pointwise, job, ops_->conv_i8, scratch_.data(), scratch_lines_, &ran_slots_, ran_,
                   [](const detail::ConvI8Job&) noexcept {});
  return Status::Ok();
}

Status SparseConvF32::Plan(const float* w, const float* bias, int kvol, int cin, int cout, Activation act,
                           std::int32_t max_out_voxels, Variant variant, int threads) {
  VOXTRAV_RETURN_IF_ERROR(ResolveOps(variant, &ops_));
  if (kvol < 1 || cin < 1 || cout < 1 || max_out_voxels < 0 || threads < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "conv shape kvol {} cin {} cout {} max_out {}", kvol,
                         cin, cout, max_out_voxels);
  }
  act_fn_ = nullptr;
  if (act != Activation::kNone) {
    ActivationKernel k;
    VOXTRAV_RETURN_IF_ERROR(ResolveActivation(variant, &k));
    act_fn_ = act == Activation::kElu ? k.elu : k.sigmoid;
  }
  variant_ = variant;
  ran_ = variant;
  kvol_ = kvol;
  cin_ = cin;
  cout_ = cout;
  cout_pad_ = ops_->f32_cout_pad(cout);
  max_out_ = max_out_voxels;
  weights_.assign(Lines(ops_->f32_weight_bytes(kvol, cin, cout)), detail::CacheLine{});
  ops_->pack_f32(w, kvol, cin, cout, weights_.data());
  acc_.assign(Lines(static_cast<std::size_t>(max_out_) * cout_pad_ * sizeof(float)) + 1, detail::CacheLine{});
  threads_ = threads;
  scratch_lines_ = Lines(ops_->f32_scratch_bytes(cin)) + 1;
  scratch_.assign(scratch_lines_ * static_cast<std::size_t>(threads), detail::CacheLine{});
  ran_slots_.assign(static_cast<std::size_t>(threads), kNotRun);
  bias_.assign(static_cast<std::size_t>(cout_pad_), 0.0f);
  for (int c = 0; c < cout; ++c) bias_[static_cast<std::size_t>(c)] = bias != nullptr ? bias[c] : 0.0f;
  return Status::Ok();
}

Status SparseConvF32::Run(const Rulebook& rb, const float* x, float* y, WorkerPool* pool) noexcept {
  if (ops_ == nullptr) return Status::Error(StatusCode::kInvalidArgument, "Run before a successful Plan");
  VOXTRAV_RETURN_IF_ERROR(CheckRulebook(rb, kvol_, max_out_));
  VOXTRAV_RETURN_IF_ERROR(CheckPool(pool, threads_));
  detail::ConvF32Job job{};
  job.x = x;
  job.cin = cin_;
  job.rb = View(rb);
  job.weights = weights_.data();
  job.cout = cout_;
  job.cout_pad = cout_pad_;
  job.bias = bias_.data();
  job.acc = reinterpret_cast<float*>(acc_.data());
  job.scratch = scratch_.data();
  job.y = y;
  job.row_begin = 0;
  job.row_end = rb.n_out;
  job.ran = &ran_;
  const auto cout = static_cast<std::size_t>(cout_);
  if (pool == nullptr || pool->size() == 1 || Chunks(rb.n_out, ChunkRows(rb)) <= 1) {
    ops_->conv_f32(job);
    if (act_fn_ != nullptr) act_fn_(y, static_cast<std::size_t>(rb.n_out) * cout, nullptr);
    return Status::Ok();
  }
  // The activation is elementwise and position-independent (activation.hpp): per chunk it gives
  // the same bits as over the whole output.
  ran_ = RunChunks(pool, rb, false, job, ops_->conv_f32, scratch_.data(), scratch_lines_, &ran_slots_, ran_,
                   [&](const detail::ConvF32Job& part) noexcept {
                     if (act_fn_ == nullptr) return;
                     act_fn_(y + static_cast<std::size_t>(part.row_begin) * cout,
                             static_cast<std::size_t>(part.row_end - part.row_begin) * cout, nullptr);
                   });
  return Status::Ok();
}

}  // namespace voxtrav::kernels

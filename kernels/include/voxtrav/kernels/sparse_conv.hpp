// Sparse convolution layers, int8 and fp32, over a Rulebook (see rulebook.hpp).
//
//   y[o] = act(bias + sum over pairs (k, i, o) of W[k] x[i])
//
// Layouts: input x is n_in x cin row-major (row i = coords[i] of the rulebook's input set), output
// y is n_out x cout row-major. Weights are given as [kvol][cout][cin] in the rulebook's offset order
// and packed by Plan into the chosen variant's layout.
//
// Computation (all variants): gather -> GEMM -> scatter fused per kernel offset. For offset k the
// pairs are taken in blocks of 4; the 4 input rows are gathered into a small zero-padded tile, a
// 4 x cout register-blocked GEMM with W[k] produces their contributions, and those are added to the
// 4 output rows of an int32 (fp32) accumulator matrix that starts at the bias. Within one offset
// an output row occurs at most once, so blocks never conflict. After all offsets, int8 requantizes
// each accumulator (quant.hpp) and applies the activation LUT; fp32 copies and applies the
// activation with the same variant's activation kernel (activation.hpp, resolved at Plan).
// (Tiling the outputs so that a tile's accumulators stay in L1 was tried on the narrow decoder
// layers and gave no measurable gain: they are bound by per-block overhead, not by accumulator
// traffic.) Integer accumulation is exact, so every int8 variant equals the scalar reference bit
// for bit; fp32 variants differ from it only by summation order (FMA, blocking).
//
// Threads: Run with a WorkerPool (worker_pool.hpp) splits the output rows into fixed chunks of 512
// claimed by the pool's participants; each chunk computes its own rows from its own pairs (a
// binary search per offset: within an offset, pairs ascend in output row) with its own scratch, in
// the same order as a one-thread Run, so results are bit-identical for any pool size, int8 and
// fp32 alike (theory of operation in sparse_conv.cpp). Without a pool, or with one output chunk,
// Run stays on the calling thread.
//
// Lifecycle: Plan (allocates: packed weights, accumulators for up to max_out_voxels rows, scratch
// for `threads` participants) once per layer; then Run per frame. Run never allocates, locks or
// throws: it returns kBudgetExceeded if the rulebook has more output rows than Plan sized for,
// and kInvalidArgument if the rulebook does not match the layer or the pool has more threads than
// Plan's `threads`.
// Thread-safety: one layer object is used by one owner thread at a time (Run writes its
// accumulators; the pool's workers only run inside that Run); distinct objects may run
// concurrently and may share a Rulebook.
#pragma once

#include <cstdint>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/activation.hpp"
#include "voxtrav/kernels/dispatch.hpp"
#include "voxtrav/kernels/quant.hpp"
#include "voxtrav/kernels/rulebook.hpp"

namespace voxtrav::kernels {

class WorkerPool;

namespace detail {
struct SparseConvOps;
// 64-byte aligned storage unit for Plan-owned buffers.
struct alignas(64) CacheLine {
  unsigned char bytes[64];
};
}  // namespace detail

class SparseConvI8 {
 public:
  // Packs `q` for `variant` (default: the process-wide ActiveVariant()). Fails with kUnsupported if
  // the variant is not compiled or the CPU cannot run it, kInvalidArgument for a malformed layer
  // (weights outside [-127, 127], shift outside [-31, 30], accumulator overflow possible).
  // `threads`: the largest pool Run will be given.
  Status Plan(const QuantizedConv& q, std::int32_t max_out_voxels, Variant variant = ActiveVariant(),
              int threads = 1);

  // x: rb.n_in x cin int8; y: rb.n_out x cout int8. pool: nullptr (this thread) or at most Plan's
  // `threads`. Never allocates, locks or throws.
  Status Run(const Rulebook& rb, const std::int8_t* x, std::int8_t* y, WorkerPool* pool = nullptr) noexcept;

  // The layer on a constant input: cin == 1 and every input row holds `x` (the network's quantized
  // 1.0 occupancy). masks[o] (n_out entries) has bit k set iff output o reads an input through
  // offset k (RulebookBuilder::StridedOffsetMasks). Equals Run on the matching rulebook and such
  // rows bit for bit, whatever the variant: the accumulator bias + x * (sum of W[k] over the mask)
  // is the same exact integer, requantized by Requantize (quant.hpp). Portable front-end code,
  // shared by every variant: it does not change last_ran(). kInvalidArgument unless Plan saw
  // cin == 1, kBudgetExceeded past Plan's max_out_voxels. y: n_out x cout. Never allocates, locks
  // or throws; with a pool, rows are split in the same chunks as Run.
  Status RunConstantInput(const std::uint64_t* masks, std::int32_t n_out, std::int8_t x, std::int8_t* y,
                          WorkerPool* pool = nullptr) noexcept;

  Variant variant() const noexcept { return variant_; }
  // The variant whose code executed the last successful Run (reported by that code itself).
  Variant last_ran() const noexcept { return ran_; }
  int cin() const noexcept { return cin_; }
  int cout() const noexcept { return cout_; }

 private:
  void ConstantInputRows(const std::uint64_t* masks, std::int32_t r0, std::int32_t r1, std::int8_t x,
                         std::int8_t* y) const noexcept;

  const detail::SparseConvOps* ops_ = nullptr;
  Variant variant_ = Variant::kScalar;
  Variant ran_ = Variant::kScalar;
  int kvol_ = 0, cin_ = 0, cout_ = 0, cout_pad_ = 0;
  std::int32_t max_out_ = 0;
  int threads_ = 1;
  std::size_t scratch_lines_ = 0;  // per participant
  std::vector<detail::CacheLine> weights_, acc_, scratch_;
  std::vector<Variant> ran_slots_;  // per participant: the variant its chunks reported
  std::vector<std::int32_t> bias_, mult_, shift_;
  bool has_lut_ = false;
  std::int8_t lut_[256] = {};
  // cin == 1 only, for RunConstantInput: [kvol / 4 rounded up][16][cout rounded up to 8], entry
  // (n, v, c) = the sum of W[4n + b][c] over the bits b of v (offsets past kvol, channels past
  // cout count 0).
  std::vector<std::int32_t> nibble_sums_;
};

class SparseConvF32 {
 public:
  // w: [kvol][cout][cin], bias: [cout] or nullptr (zeros). Same failure modes as SparseConvI8.
  Status Plan(const float* w, const float* bias, int kvol, int cin, int cout, Activation act,
              std::int32_t max_out_voxels, Variant variant = ActiveVariant(), int threads = 1);

  // x: rb.n_in x cin; y: rb.n_out x cout; pool as for SparseConvI8::Run. Never allocates, locks or
  // throws.
  Status Run(const Rulebook& rb, const float* x, float* y, WorkerPool* pool = nullptr) noexcept;

  Variant variant() const noexcept { return variant_; }
  Variant last_ran() const noexcept { return ran_; }

 private:
  const detail::SparseConvOps* ops_ = nullptr;
  Variant variant_ = Variant::kScalar;
  Variant ran_ = Variant::kScalar;
  ActivationFn act_fn_ = nullptr;  // `variant`'s activation code (activation.hpp), none for kNone
  int kvol_ = 0, cin_ = 0, cout_ = 0, cout_pad_ = 0;
  std::int32_t max_out_ = 0;
  int threads_ = 1;
  std::size_t scratch_lines_ = 0;
  std::vector<detail::CacheLine> weights_, acc_, scratch_;
  std::vector<Variant> ran_slots_;
  std::vector<float> bias_;
};

}  // namespace voxtrav::kernels

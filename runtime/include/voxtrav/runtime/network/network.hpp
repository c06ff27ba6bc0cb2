// Network: the traversability network built from a model file's metadata alone (weights_format/
// SPEC.md), run on the sparse occupied voxels of the robot-centric window.
//
// Graph (nothing hard-coded; levels, channels, kernels, skips and the output come from the file):
//   input            occupied level-0 voxels of the window, one feature = 1.0 (occupancy)
//   enc i            strided stride-2 sparse conv (batch norm folded) + ELU     -> level i+1
//   dec j            generative transposed stride-2 conv (folded BN) + ELU       -> level L-1-j
//                    + the encoder features of that level where arch.decoder.skip[j] (union add)
//                    1x1x1 pruning head; keep the voxels whose logit > prune_threshold
//   head             1x1x1 conv to C channels + sigmoid = traversability in [0, 1]
// Coordinates are integer cells of the window grid (kernels/coords.hpp: level-0 cell (x, y, z) of
// the arch.input.dims window; the window's frame and sampling are the map's, see the map header).
//
// Precision follows the file: an fp32 file runs the fp32 kernels, an int8 file the int8 kernels
// (symmetric int8 activations at the file's quant.*.output_scale, requantized once per layer).
// An int8 file with one input channel runs enc0 from its offset masks instead of a rulebook (every
// input row is the quantized 1.0; SparseConvI8::RunConstantInput, bit for bit the same result).
//
// Load -> Plan -> Run:
//   Load  validates the architecture against the kernels' limits and copies / reorders every weight
//         into the kernels' layout (allocates).
//   Plan  computes a memory plan: the worst-case voxels of every set and pairs of every rulebook
//         for max_input_voxels inputs and every decoder voxel kept (each map's bound from
//         kernels/rulebook.hpp, clipped to its level's cells), allocates one arena of that size and
//         carves it into fixed spans for every set, rulebook, map and feature buffer
//         (common/arena.hpp); then runs once on max_input_voxels cells as a check (allocates;
//         reports planned_bytes()).
//   Run   uses those spans only: they cannot grow, so it cannot allocate by construction; no locks,
//         no throws; bounded loops; deterministic (same input, same output, bit for bit, for any
//         NetworkConfig::threads: the convolutions' output rows, the builder's data-parallel passes
//         (1x1x1 maps included), the skip unions and their additions, the pruning compaction and
//         the row loops between layers are split over the Plan-started worker pool, each piece
//         computing its own rows; the strided maps' output sets and small layers stay on the
//         calling thread). Fails
//         with kBudgetExceeded for more than max_input_voxels inputs and kInvalidArgument for
//         unsorted, duplicate or out-of-window coordinates.
// Thread-safety: one Network is run by one thread at a time (its pool's workers only run inside
// that thread's Run).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"
#include "voxtrav/kernels/coords.hpp"
#include "voxtrav/kernels/worker_pool.hpp"
#include "voxtrav/weights_format/model_file.hpp"

namespace voxtrav::network {

struct NetworkConfig {
  // Most occupied input voxels per frame (Run fails above it).
  std::int32_t max_input_voxels = 40000;
  // Benchmark aid for random weights (where pruning is meaningless): each decoder level keeps
  // exactly the encoder's (or, at level 0, the input's) occupied set at its resolution, as a
  // trained network would, instead of applying its pruning head.
  bool keep_encoder_sets = false;
  // Threads a Run uses (see Run above): the calling thread plus threads - 1 workers ("vt-inf-w<i>",
  // started by Plan, parked when idle; kernels/worker_pool.hpp). Results are bit-identical for
  // any count (kernels/sparse_conv.hpp, rulebook.hpp). 1..kMaxThreads.
  int threads = 1;
  static constexpr int kMaxThreads = kernels::WorkerPool::kMaxThreads;  // 16
};

// The result of the last Run; valid until the next Run. Borrowed from the Network.
struct NetworkOutput {
  std::int32_t size = 0;                   // kept voxels
  int channels = 0;                        // arch.output.channels
  const kernels::Coord* coords = nullptr;  // level-0 window cells, sorted
  const float* traversability = nullptr;   // size x channels, each in [0, 1] (1 = traversable)

  // Risk of voxel i, channel c: 1 - traversability.
  float Risk(std::int32_t i, int c) const noexcept {
    return 1.0f - traversability[static_cast<std::size_t>(i) * static_cast<std::size_t>(channels) +
                                 static_cast<std::size_t>(c)];
  }
};

// Wall time of each layer in the last Run (rulebook construction included), for benchmarks.
struct LayerTiming {
  std::string name;           // "enc0", ..., "dec0", ..., "head"
  std::int64_t ns = 0;
  std::int32_t out_voxels = 0;
};

// Sees every fp32 layer output of a Run, on the Run's thread, right after the layer: `layer` in
// weights::LayerNames order (enc0..encL-1 post-ELU; dec j's features after its skip at L + 2j and
// its pruning logits at L + 2j + 1; the head's logits at 3L), `count` values. Called inside Run:
// must not allocate, lock or throw.
class LayerObserver {
 public:
  virtual ~LayerObserver() = default;
  virtual void OnLayerOutput(std::size_t layer, const float* values, std::size_t count) noexcept = 0;
};

class Network {
 public:
  static Status Load(const weights::ModelFile& file, std::unique_ptr<Network>* out);
  ~Network();
  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;

  Status Plan(const NetworkConfig& config);
  // `input`: n sorted unique level-0 coordinates inside the window.
  Status Run(const kernels::Coord* input, std::int32_t n, NetworkOutput* out) noexcept;

  const weights::Architecture& architecture() const noexcept;
  bool int8() const noexcept;
  // Bytes held for Run: the arena (sets, rulebooks, maps, features) and the builder's scratch.
  std::size_t planned_bytes() const noexcept;
  const std::vector<LayerTiming>& timings() const noexcept;

  // Observes the layer outputs of an fp32 network's Runs (calibration for int8 export is one,
  // model_export/calibration.hpp). Borrowed; nullptr stops; ignored by int8 networks.
  void SetObserver(LayerObserver* observer) noexcept;

  struct Impl;

 private:
  Network();
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxtrav::network

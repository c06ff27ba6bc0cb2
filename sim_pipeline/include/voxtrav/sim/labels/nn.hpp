// Small neural networks run in C++ (Eigen, float32): the locomotion policy (an MLP) and the
// actuator network (a stacked LSTM followed by a linear layer), read from the JSON files in
// sim_pipeline/assets/policies/<name>/ (format: that folder's POLICY.md).
//
// Life cycle: Load*() parses and validates (allocates). The networks are then immutable and may be
// shared by any number of threads. Everything that changes while running lives in a caller-owned
// workspace / state object sized by MakeWorkspace() / MakeState() (allocates once); Run() and Step()
// never allocate, lock or throw.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "voxtrav/common/status.hpp"

namespace voxtrav::sim::labels {

// Multi-layer perceptron: y = L_n(act(L_{n-1}(... act(L_1(x))))), act = ELU (alpha 1) after every
// layer but the last.
class Mlp {
 public:
  struct Workspace {
    Eigen::VectorXf a;
    Eigen::VectorXf b;
  };

  // Reads {"layers": [{"in", "out", "weight_row_major", "bias"}, ...]}. Checks that consecutive
  // layers chain (out of one == in of the next) and that every array has the declared size.
  static Status LoadJson(const std::string& path, Mlp* out);

  int input_size() const noexcept { return layers_.empty() ? 0 : static_cast<int>(layers_.front().w.cols()); }
  int output_size() const noexcept { return layers_.empty() ? 0 : static_cast<int>(layers_.back().w.rows()); }
  Workspace MakeWorkspace() const;
  // in: input_size() floats; out: output_size() floats (may not alias in). Allocation-free.
  void Run(const float* in, float* out, Workspace* ws) const noexcept;
  // FNV-1a hash of every weight and bias (identifies the policy in label files).
  std::uint64_t hash() const noexcept { return hash_; }

 private:
  struct Layer {
    Eigen::MatrixXf w;  // out x in
    Eigen::VectorXf b;
  };
  std::vector<Layer> layers_;
  int max_width_ = 0;
  std::uint64_t hash_ = 0;
};

// Stacked LSTM (PyTorch gate order i, f, g, o; bias = b_ih + b_hh) with a linear head on the last
// layer's hidden state. Inputs are multiplied by in_scale, the head's output by out_scale.
// For the ANYdrive network: input (position error rad, joint velocity rad/s), output torque N m.
class LstmNet {
 public:
  // Hidden and cell state of one instance (e.g. one joint): layers x hidden each, start at zero.
  struct State {
    Eigen::MatrixXf h;      // hidden x layers
    Eigen::MatrixXf c;      // hidden x layers
    Eigen::VectorXf gates;  // 4 * hidden scratch
    Eigen::VectorXf x;      // max(input, hidden) scratch
    void Reset() noexcept {
      h.setZero();
      c.setZero();
    }
  };

  static Status LoadJson(const std::string& path, LstmNet* out);

  int input_size() const noexcept { return input_; }
  int output_size() const noexcept { return output_; }
  State MakeState() const;
  // One time step: in (input_size() floats, unscaled) -> out (output_size() floats, scaled).
  // Advances *state. Allocation-free.
  void Step(const float* in, float* out, State* state) const noexcept;
  std::uint64_t hash() const noexcept { return hash_; }

 private:
  struct Layer {
    Eigen::MatrixXf w_ih;  // 4H x in
    Eigen::MatrixXf w_hh;  // 4H x H
    Eigen::VectorXf b;     // 4H
  };
  std::vector<Layer> layers_;
  Eigen::MatrixXf head_w;  // out x H
  Eigen::VectorXf head_b;
  Eigen::VectorXf in_scale_;
  Eigen::VectorXf out_scale_;
  int input_ = 0;
  int hidden_ = 0;
  int output_ = 0;
  std::uint64_t hash_ = 0;
};

}  // namespace voxtrav::sim::labels

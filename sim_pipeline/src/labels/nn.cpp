#include "voxtrav/sim/labels/nn.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>

namespace voxtrav::sim::labels {
namespace {

using nlohmann::json;

Status ReadJson(const std::string& path, json* out) {
  std::ifstream in(path);
  if (!in) return Status::Error(StatusCode::kNotFound, "cannot open {}", path);
  try {
    *out = json::parse(in);
  } catch (const std::exception& e) {
    return Status::Error(StatusCode::kCorrupt, "{}: not valid JSON: {}", path, e.what());
  }
  return Status::Ok();
}

void HashFloats(const float* v, std::size_t n, std::uint64_t* h) {
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v[i], sizeof(bits));
    for (int k = 0; k < 4; ++k) {
      *h ^= (bits >> (8 * k)) & 0xFFu;
      *h *= 1099511628211ull;
    }
  }
}

// Reads a float array of exactly n values from j[key] (or j[key]["row_major"] when it is an object).
Status FloatArray(const json& j, const char* key, std::size_t n, float* dst) {
  if (!j.contains(key)) return Status::Error(StatusCode::kCorrupt, "missing '{}'", key);
  const json* arr = &j.at(key);
  if (arr->is_object()) {
    if (!arr->contains("row_major")) {
      return Status::Error(StatusCode::kCorrupt, "'{}' has no row_major", key);
    }
    arr = &arr->at("row_major");
  }
  if (!arr->is_array() || arr->size() != n) {
    return Status::Error(StatusCode::kCorrupt, "'{}' must hold {} numbers, has {}", key, n,
                         arr->is_array() ? arr->size() : 0);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!(*arr)[i].is_number()) return Status::Error(StatusCode::kCorrupt, "'{}'[{}] is not a number", key, i);
    dst[i] = (*arr)[i].get<float>();
    if (!std::isfinite(dst[i])) return Status::Error(StatusCode::kCorrupt, "'{}'[{}] not finite", key, i);
  }
  return Status::Ok();
}

Status ReadRowMajor(const json& j, const char* key, int rows, int cols, Eigen::MatrixXf* m) {
  std::vector<float> tmp(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  VOXTRAV_RETURN_IF_ERROR(FloatArray(j, key, tmp.size(), tmp.data()));
  m->resize(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) (*m)(r, c) = tmp[static_cast<std::size_t>(r * cols + c)];
  }
  return Status::Ok();
}

inline float Sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

}  // namespace

Status Mlp::LoadJson(const std::string& path, Mlp* out) {
  json j;
  VOXTRAV_RETURN_IF_ERROR(ReadJson(path, &j));
  if (!j.contains("layers") || !j["layers"].is_array() || j["layers"].empty()) {
    return Status::Error(StatusCode::kCorrupt, "{}: no 'layers' array", path);
  }
  Mlp m;
  std::uint64_t h = 1469598103934665603ull;
  int prev_out = -1;
  for (const json& l : j["layers"]) {
    if (!l.contains("in") || !l.contains("out")) {
      return Status::Error(StatusCode::kCorrupt, "{}: layer without in/out", path);
    }
    const int in = l["in"].get<int>();
    const int o = l["out"].get<int>();
    if (in <= 0 || o <= 0 || in > 65536 || o > 65536) {
      return Status::Error(StatusCode::kCorrupt, "{}: layer size {} x {} invalid", path, o, in);
    }
    if (prev_out >= 0 && prev_out != in) {
      return Status::Error(StatusCode::kCorrupt, "{}: layer input {} does not match previous output {}",
                           path, in, prev_out);
    }
    Layer layer;
    VOXTRAV_RETURN_IF_ERROR(ReadRowMajor(l, "weight_row_major", o, in, &layer.w).WithContext(path));
    layer.b.resize(o);
    VOXTRAV_RETURN_IF_ERROR(FloatArray(l, "bias", static_cast<std::size_t>(o), layer.b.data()).WithContext(path));
    HashFloats(layer.w.data(), static_cast<std::size_t>(layer.w.size()), &h);
    HashFloats(layer.b.data(), static_cast<std::size_t>(layer.b.size()), &h);
    m.max_width_ = std::max({m.max_width_, in, o});
    m.layers_.push_back(std::move(layer));
    prev_out = o;
  }
  m.hash_ = h;
  *out = std::move(m);
  return Status::Ok();
}

Mlp::Workspace Mlp::MakeWorkspace() const {
  Workspace ws;
  ws.a = Eigen::VectorXf::Zero(max_width_);
  ws.b = Eigen::VectorXf::Zero(max_width_);
  return ws;
}

void Mlp::Run(const float* in, float* out, Workspace* ws) const noexcept {
  const int n_in = input_size();
  ws->a.head(n_in) = Eigen::Map<const Eigen::VectorXf>(in, n_in);
  Eigen::VectorXf* cur = &ws->a;
  Eigen::VectorXf* nxt = &ws->b;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const Layer& l = layers_[i];
    const Eigen::Index o = l.w.rows();
    nxt->head(o).noalias() = l.w * cur->head(l.w.cols());
    nxt->head(o) += l.b;
    if (i + 1 < layers_.size()) {
      for (Eigen::Index k = 0; k < o; ++k) {
        const float v = (*nxt)[k];
        (*nxt)[k] = v > 0.0f ? v : std::expm1(v);
      }
    }
    std::swap(cur, nxt);
  }
  std::memcpy(out, cur->data(), sizeof(float) * static_cast<std::size_t>(output_size()));
}

Status LstmNet::LoadJson(const std::string& path, LstmNet* out) {
  json j;
  VOXTRAV_RETURN_IF_ERROR(ReadJson(path, &j));
  for (const char* k : {"layers", "hidden", "input"}) {
    if (!j.contains(k) || !j[k].is_number_integer()) {
      return Status::Error(StatusCode::kCorrupt, "{}: missing integer '{}'", path, k);
    }
  }
  LstmNet n;
  const int layers = j["layers"].get<int>();
  n.hidden_ = j["hidden"].get<int>();
  n.input_ = j["input"].get<int>();
  if (layers < 1 || layers > 8 || n.hidden_ < 1 || n.hidden_ > 1024 || n.input_ < 1 || n.input_ > 1024) {
    return Status::Error(StatusCode::kCorrupt, "{}: sizes out of range", path);
  }
  std::uint64_t h = 1469598103934665603ull;
  const int g = 4 * n.hidden_;
  for (int l = 0; l < layers; ++l) {
    Layer layer;
    const int in = l == 0 ? n.input_ : n.hidden_;
    const std::string sfx = "_l" + std::to_string(l);
    VOXTRAV_RETURN_IF_ERROR(ReadRowMajor(j, ("weight_ih" + sfx).c_str(), g, in, &layer.w_ih).WithContext(path));
    VOXTRAV_RETURN_IF_ERROR(ReadRowMajor(j, ("weight_hh" + sfx).c_str(), g, n.hidden_, &layer.w_hh).WithContext(path));
    Eigen::VectorXf bih(g), bhh(g);
    VOXTRAV_RETURN_IF_ERROR(FloatArray(j, ("bias_ih" + sfx).c_str(), static_cast<std::size_t>(g), bih.data()).WithContext(path));
    VOXTRAV_RETURN_IF_ERROR(FloatArray(j, ("bias_hh" + sfx).c_str(), static_cast<std::size_t>(g), bhh.data()).WithContext(path));
    layer.b = bih + bhh;
    HashFloats(layer.w_ih.data(), static_cast<std::size_t>(layer.w_ih.size()), &h);
    HashFloats(layer.w_hh.data(), static_cast<std::size_t>(layer.w_hh.size()), &h);
    HashFloats(layer.b.data(), static_cast<std::size_t>(layer.b.size()), &h);
    n.layers_.push_back(std::move(layer));
  }
  if (!j.contains("linear_weight") || !j["linear_weight"].contains("shape") ||
      j["linear_weight"]["shape"].size() != 2) {
    return Status::Error(StatusCode::kCorrupt, "{}: missing linear_weight.shape", path);
  }
  n.output_ = j["linear_weight"]["shape"][0].get<int>();
  if (n.output_ < 1 || n.output_ > 1024 || j["linear_weight"]["shape"][1].get<int>() != n.hidden_) {
    return Status::Error(StatusCode::kCorrupt, "{}: linear_weight shape mismatch", path);
  }
  VOXTRAV_RETURN_IF_ERROR(ReadRowMajor(j, "linear_weight", n.output_, n.hidden_, &n.head_w).WithContext(path));
  n.head_b.resize(n.output_);
  VOXTRAV_RETURN_IF_ERROR(FloatArray(j, "linear_bias", static_cast<std::size_t>(n.output_), n.head_b.data()).WithContext(path));
  n.in_scale_ = Eigen::VectorXf::Ones(n.input_);
  n.out_scale_ = Eigen::VectorXf::Ones(n.output_);
  if (j.contains("in_scale")) {
    VOXTRAV_RETURN_IF_ERROR(FloatArray(j, "in_scale", static_cast<std::size_t>(n.input_), n.in_scale_.data()).WithContext(path));
  }
  if (j.contains("out_scale")) {
    VOXTRAV_RETURN_IF_ERROR(FloatArray(j, "out_scale", static_cast<std::size_t>(n.output_), n.out_scale_.data()).WithContext(path));
  }
  HashFloats(n.head_w.data(), static_cast<std::size_t>(n.head_w.size()), &h);
  HashFloats(n.head_b.data(), static_cast<std::size_t>(n.head_b.size()), &h);
  HashFloats(n.in_scale_.data(), static_cast<std::size_t>(n.in_scale_.size()), &h);
  HashFloats(n.out_scale_.data(), static_cast<std::size_t>(n.out_scale_.size()), &h);
  n.hash_ = h;
  *out = std::move(n);
  return Status::Ok();
}

LstmNet::State LstmNet::MakeState() const {
  State s;
  const int layers = static_cast<int>(layers_.size());
  s.h = Eigen::MatrixXf::Zero(hidden_, layers);
  s.c = Eigen::MatrixXf::Zero(hidden_, layers);
  s.gates = Eigen::VectorXf::Zero(4 * hidden_);
  s.x = Eigen::VectorXf::Zero(std::max(input_, hidden_));
  return s;
}

void LstmNet::Step(const float* in, float* out, State* s) const noexcept {
  const int H = hidden_;
  for (int i = 0; i < input_; ++i) s->x[i] = in[i] * in_scale_[i];
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const Layer& L = layers_[l];
    const Eigen::Index li = static_cast<Eigen::Index>(l);
    s->gates.noalias() = L.w_ih * s->x.head(L.w_ih.cols());
    s->gates.noalias() += L.w_hh * s->h.col(li);
    s->gates += L.b;
    for (int k = 0; k < H; ++k) {
      const float ig = Sigmoid(s->gates[k]);
      const float fg = Sigmoid(s->gates[H + k]);
      const float gg = std::tanh(s->gates[2 * H + k]);
      const float og = Sigmoid(s->gates[3 * H + k]);
      const float c = fg * s->c(k, li) + ig * gg;
      s->c(k, li) = c;
      s->h(k, li) = og * std::tanh(c);
    }
    s->x.head(H) = s->h.col(li);
  }
  for (int o = 0; o < output_; ++o) {
    out[o] = (head_w.row(o).dot(s->x.head(H)) + head_b[o]) * out_scale_[o];
  }
}

}  // namespace voxtrav::sim::labels

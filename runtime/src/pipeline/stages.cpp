#include "voxtrav/runtime/pipeline/stages.hpp"

#include <cmath>
#include <cstring>
#include <new>


namespace voxtrav::pipeline {

Status Window::Plan() {
  try {
    coords.reset(new kernels::Coord[map::kWindowCells]());
  } catch (const std::bad_alloc&) {
    return Status::Error(StatusCode::kUnavailable, "window: out of memory");
  }
  count = 0;
  return Status::Ok();
}

Status MapStage::Plan(const PipelineConfig& config) {
  VOXTRAV_RETURN_IF_ERROR(map_.Plan(config.map).WithContext("map"));
  return extractor_.Plan();
}

Status MapStage::Run(const input::Scan& scan, Window* out) noexcept {
  out->count = 0;
  last_stats_ = map::ScanStats{};
  VOXTRAV_RETURN_IF_ERROR(map_.Integrate(scan.rays.get(), scan.count, scan.p_odom_base, &last_stats_));
  VOXTRAV_RETURN_IF_ERROR(extractor_.Extract(map_, scan.p_odom_base, scan.yaw));
  const std::uint32_t* packed = extractor_.data();
  const std::size_t n = extractor_.size();
  for (std::size_t i = 0; i < n; ++i) {
    out->coords[i] = kernels::Coord{static_cast<std::int32_t>(map::WindowI(packed[i])),
                                    static_cast<std::int32_t>(map::WindowJ(packed[i])),
                                    static_cast<std::int32_t>(map::WindowK(packed[i]))};
  }
  out->count = n;
  out->resolution_m = map_.resolution();
  out->stamp_ns = scan.stamp_ns;
  out->newest_point_ns = scan.newest_point_ns;
  out->pose_ns = scan.pose_ns;
  out->p_odom_base = scan.p_odom_base;
  out->yaw = scan.yaw;
  out->first_receive_ns = scan.first_receive_ns;
  return Status::Ok();
}

Status InferenceStage::Load(const PipelineConfig& config, std::unique_ptr<InferenceStage>* out) {
  if (config.model_path.empty()) {
    return Status::Error(StatusCode::kNotFound,
                         "no model file: set model.path in the configuration or pass --model FILE");
  }
  std::unique_ptr<InferenceStage> st(new InferenceStage());
  const std::string context = "model '" + config.model_path + "'";
  VOXTRAV_RETURN_IF_ERROR(weights::ModelFile::Open(config.model_path, &st->file_).WithContext(context));
  const weights::Architecture& arch = st->file_->architecture();
  if (arch.input_dims[0] != map::kWindowNx || arch.input_dims[1] != map::kWindowNy ||
      arch.input_dims[2] != map::kWindowNz) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "{}: arch.input.dims is {}x{}x{}, the runtime window is {}x{}x{}",
                         config.model_path, arch.input_dims[0], arch.input_dims[1],
                         arch.input_dims[2], map::kWindowNx, map::kWindowNy, map::kWindowNz);
  }
  if (std::fabs(arch.resolution_m - config.map.resolution_m) > 1e-9) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "{}: arch.input.resolution_m is {} m, map.resolution_m is {} m",
                         config.model_path, arch.resolution_m, config.map.resolution_m);
  }
  VOXTRAV_RETURN_IF_ERROR(network::Network::Load(*st->file_, &st->network_).WithContext(context));
  network::NetworkConfig nc;
  nc.max_input_voxels = config.max_input_voxels;
  nc.keep_encoder_sets = config.keep_encoder_sets;
  nc.threads = config.inference_threads > 0 ? config.inference_threads : AutoInferenceThreads(AvailableCpus());
  VOXTRAV_RETURN_IF_ERROR(st->network_->Plan(nc).WithContext(context));

  const int c = arch.output_channels;
  for (int i = 0; i < c; ++i) {
    st->channel_names_.push_back(c == 1 ? std::string("risk")
                                        : "risk_" + arch.output_meaning + "_" + std::to_string(i));
  }
  st->identity_.path = config.model_path;
  st->identity_.mode = arch.mode;
  st->identity_.output_meaning = arch.output_meaning;
  st->identity_.output_channels = c;
  st->identity_.file_size = st->file_->file_size();
  for (const weights::MetaEntry& e : st->file_->metadata()) {
    if (e.key.rfind("provenance.", 0) != 0) continue;
    if (!st->identity_.provenance.empty()) st->identity_.provenance += ",";
    std::string v;
    switch (e.value.type) {
      case weights::MetaType::kString: v = e.value.s; break;
      case weights::MetaType::kInt: v = std::to_string(e.value.i); break;
      case weights::MetaType::kDouble: v = std::to_string(e.value.d); break;
      default: v = "[...]"; break;
    }
    st->identity_.provenance += e.key.substr(11) + "=" + v;
  }
  *out = std::move(st);
  return Status::Ok();
}

Status InferenceStage::PlanFrame(postprocess::RiskFrame* frame) const {
  return frame->Plan(kMaxOutputVoxels, static_cast<int>(channel_names_.size()));
}

Status InferenceStage::Run(const Window& window, postprocess::RiskFrame* frame) noexcept {
  network::NetworkOutput out;
  frame->count = 0;
  VOXTRAV_RETURN_IF_ERROR(
      network_->Run(window.coords.get(), static_cast<std::int32_t>(window.count), &out));
  if (static_cast<std::size_t>(out.size) > frame->capacity || out.channels != frame->channels) {
    return Status::Error(StatusCode::kBudgetExceeded,
                         "risk frame: {} voxels x {} channels exceed the plan", out.size,
                         out.channels);
  }
  // Window cell -> map voxel: the expressions of map/window.cpp (same rounding).
  const double r = window.resolution_m;
  const Eigen::Vector3d b = window.p_odom_base / r;
  const double c = std::cos(window.yaw), s = std::sin(window.yaw);
  const double z0 = std::floor(b.z() + 0.5 - map::kWindowNz / 2);
  const int channels = out.channels;
  for (std::int32_t i = 0; i < out.size; ++i) {
    const kernels::Coord& q = out.coords[i];
    const double u = q.x + 0.5 - map::kWindowNx / 2;
    const double v = q.y + 0.5 - map::kWindowNy / 2;
    frame->cells[i] = q;
    frame->keys[i] = postprocess::VoxelKey{static_cast<std::int32_t>(std::floor(b.x() + c * u - s * v)),
                                           static_cast<std::int32_t>(std::floor(b.y() + s * u + c * v)),
                                           static_cast<std::int32_t>(z0) + q.z};
    for (int ch = 0; ch < channels; ++ch) frame->Risk(i, ch) = out.Risk(i, ch);
  }
  frame->count = out.size;
  frame->resolution_m = r;
  frame->pose_ns = window.pose_ns;
  frame->p_odom_base = window.p_odom_base;
  frame->yaw = window.yaw;
  return Status::Ok();
}

}  // namespace voxtrav::pipeline

#include "voxtrav/runtime/postprocess/postprocessor.hpp"

namespace voxtrav::postprocess {

Status Postprocessor::Plan(const FusionConfig& fusion, const IslandConfig& islands, int channels,
                           std::size_t max_voxels) {
  fusion_on_ = fusion.enabled;
  fusion_planned_ = fusion_on_;
  islands_on_ = islands.enabled;
  if (fusion_on_) {
    VOXTRAV_RETURN_IF_ERROR(fusion_.Plan(fusion, channels).WithContext("postprocess.fusion"));
  }
  return islands_.Plan(islands, max_voxels).WithContext("postprocess.islands");
}

void Postprocessor::Apply(RiskFrame* frame) noexcept {
  if (fusion_on_) fusion_.Apply(frame);
  if (islands_on_) islands_.Apply(frame);
}

void Postprocessor::ResetFusion() noexcept {
  if (fusion_on_) fusion_.Reset();
}

Status Postprocessor::Retune(const FusionConfig& fusion, const IslandConfig& islands) noexcept {
  if (fusion.enabled && !fusion_planned_) {
    return Status::Error(StatusCode::kUnsupported,
                         "postprocess.fusion.enabled: fusion was off at start, its table is not "
                         "planned (needs a restart)");
  }
  if (fusion_planned_) fusion_.Retune(fusion);
  if (fusion.enabled && !fusion_on_) fusion_.Reset();
  fusion_on_ = fusion.enabled;
  islands_.Retune(islands);
  islands_on_ = islands.enabled;
  return Status::Ok();
}

}  // namespace voxtrav::postprocess

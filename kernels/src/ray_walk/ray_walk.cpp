// Ray walk front end: the table of a kernel variant's ray-walk code, checked to run here.
#include "voxtrav/kernels/ray_walk.hpp"

#include "ray_walk_ops.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::kernels {

namespace detail {
VOXTRAV_KERNEL_FAMILY_TABLE(RayWalk)
}  // namespace detail

Status ResolveRayWalk(Variant requested, RayWalkKernel* out) noexcept {
  const detail::RayWalkOps* ops = detail::RayWalkOpsFor(requested);
  if (ops == nullptr || !VariantRunnable(requested, DetectCpuFeatures())) {
    return Status::Error(StatusCode::kUnsupported, "kernel variant {} is not {}",
                         VariantName(requested),
                         ops == nullptr ? "compiled in" : "supported by this CPU");
  }
  RayWalkKernel k;
  k.variant = FamilyVariant(Family::kRayWalk, requested);
  k.mark = ops->mark;
  k.prep = ops->prep;
  *out = k;
  return Status::Ok();
}

}  // namespace voxtrav::kernels

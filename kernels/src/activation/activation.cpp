// Activation front end: the table of a kernel variant's activation code, checked to run here.
#include "voxtrav/kernels/activation.hpp"

#include "activation_ops.hpp"
#include "voxtrav/common/status.hpp"

namespace voxtrav::kernels {

namespace detail {
VOXTRAV_KERNEL_FAMILY_TABLE(Activation)
}  // namespace detail

Status ResolveActivation(Variant requested, ActivationKernel* out) noexcept {
  const detail::ActivationOps* ops = detail::ActivationOpsFor(requested);
  if (ops == nullptr || !VariantRunnable(requested, DetectCpuFeatures())) {
    return Status::Error(StatusCode::kUnsupported, "kernel variant {} is not {}",
                         VariantName(requested),
                         ops == nullptr ? "compiled in" : "supported by this CPU");
  }
  ActivationKernel k;
  k.variant = FamilyVariant(Family::kActivation, requested);
  k.expm1 = ops->expm1;
  k.elu = ops->elu;
  k.sigmoid = ops->sigmoid;
  *out = k;
  return Status::Ok();
}

}  // namespace voxtrav::kernels

// Ray walk front end: maps a kernel variant to its ray-walk code and checks it can run here.
#include "voxtrav/kernels/ray_walk.hpp"

#include "voxtrav/common/status.hpp"
#include "walk_variants.hpp"

namespace voxtrav::kernels {

Variant RayWalkVariantFor(Variant v) noexcept {
  switch (v) {
    case Variant::kAvx2:
    case Variant::kAvx512Vnni:
#if defined(VOXTRAV_KERNELS_HAVE_AVX2)
      return Variant::kAvx2;
#else
      return Variant::kScalar;
#endif
    case Variant::kNeon:
    case Variant::kNeonDot:
#if defined(VOXTRAV_KERNELS_HAVE_NEON)
      return Variant::kNeon;
#else
      return Variant::kScalar;
#endif
    default: return Variant::kScalar;
  }
}

Variant RayPrepVariantFor(Variant v) noexcept { return RayWalkVariantFor(v); }

Status ResolveRayWalk(Variant requested, RayWalkKernel* out) noexcept {
  if (!VariantRunnable(requested, DetectCpuFeatures())) {
    return Status::Error(StatusCode::kUnsupported, "kernel variant {} is not {}",
                         VariantName(requested),
                         VariantCompiled(requested) ? "supported by this CPU" : "compiled in");
  }
  const Variant v = RayWalkVariantFor(requested);
  RayWalkKernel k;
  k.variant = v;
  switch (v) {
#if defined(VOXTRAV_KERNELS_HAVE_AVX2)
    case Variant::kAvx2:
      k.mark = &detail::avx2::MarkChains;
      k.prep = &detail::avx2::PrepChains;
      break;
#endif
#if defined(VOXTRAV_KERNELS_HAVE_NEON)
    case Variant::kNeon:
      k.mark = &detail::neon::MarkChains;
      k.prep = &detail::neon::PrepChains;
      break;
#endif
    default:
      k.mark = &detail::scalar::MarkChains;
      k.prep = &detail::scalar::PrepChains;
      break;
  }
  *out = k;
  return Status::Ok();
}

}  // namespace voxtrav::kernels

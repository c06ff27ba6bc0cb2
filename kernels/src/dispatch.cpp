#include "voxtrav/kernels/dispatch.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sparse_conv/variant_ops.hpp"

namespace voxtrav::kernels {

const char* VariantName(Variant v) noexcept {
  switch (v) {
    case Variant::kScalar: return "scalar";
    case Variant::kAvx2: return "avx2";
    case Variant::kAvx512Vnni: return "avx512vnni";
    case Variant::kNeon: return "neon";
    case Variant::kNeonDot: return "neondot";
  }
  return "unknown";
}

bool ParseVariant(const char* name, Variant* out) noexcept {
  if (name == nullptr) return false;
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    if (std::strcmp(name, VariantName(v)) == 0) {
      *out = v;
      return true;
    }
  }
  return false;
}

bool VariantCompiled(Variant v) noexcept { return detail::OpsFor(v) != nullptr; }

bool VariantRunnable(Variant v, const CpuFeatures& cpu) noexcept {
  if (!VariantCompiled(v)) return false;
  switch (v) {
    case Variant::kScalar: return true;
    case Variant::kAvx2: return cpu.avx2 && cpu.fma;
    case Variant::kAvx512Vnni: return cpu.avx512_vnni && cpu.avx2 && cpu.fma;
    case Variant::kNeon: return cpu.neon;
    case Variant::kNeonDot: return cpu.neon && cpu.neon_dotprod;
  }
  return false;
}

DispatchChoice ChooseVariant(const CpuFeatures& cpu, const char* env) noexcept {
  DispatchChoice c;
  if (env != nullptr && env[0] != '\0') {
    Variant forced = Variant::kScalar;
    if (ParseVariant(env, &forced) && VariantRunnable(forced, cpu)) {
      c.variant = forced;
      c.forced = true;
      return c;
    }
    c.forced_ignored = true;
  }
  static constexpr Variant kPreference[] = {Variant::kNeonDot, Variant::kNeon, Variant::kAvx512Vnni,
                                            Variant::kAvx2, Variant::kScalar};
  for (Variant v : kPreference) {
    if (VariantRunnable(v, cpu)) {
      c.variant = v;
      return c;
    }
  }
  return c;
}

namespace {
DispatchChoice ChooseAndLog() noexcept {
  const CpuFeatures cpu = DetectCpuFeatures();
  const char* env = std::getenv("VOXTRAV_KERNELS");
  const DispatchChoice c = ChooseVariant(cpu, env);
  char compiled[96] = {};
  for (int i = 0; i < kVariantCount; ++i) {
    const auto v = static_cast<Variant>(i);
    if (!VariantCompiled(v)) continue;
    if (compiled[0] != '\0') std::strncat(compiled, ",", sizeof(compiled) - std::strlen(compiled) - 1);
    std::strncat(compiled, VariantName(v), sizeof(compiled) - std::strlen(compiled) - 1);
  }
  const char* how = c.forced ? "forced by VOXTRAV_KERNELS"
                    : c.forced_ignored ? "VOXTRAV_KERNELS value not runnable here, ignored; automatic"
                                       : "automatic";
  std::fprintf(stderr,
               "voxtrav.kernels: variant=%s (%s; compiled: %s; cpu: avx2=%d fma=%d avx512vnni=%d "
               "neon=%d dotprod=%d%s%s)\n",
               VariantName(c.variant), how, compiled, cpu.avx2, cpu.fma, cpu.avx512_vnni, cpu.neon,
               cpu.neon_dotprod, env != nullptr ? "; VOXTRAV_KERNELS=" : "",
               env != nullptr ? env : "");
  return c;
}
}  // namespace

const DispatchChoice& ActiveDispatch() noexcept {
  static const DispatchChoice choice = ChooseAndLog();
  return choice;
}

Variant ActiveVariant() noexcept { return ActiveDispatch().variant; }

}  // namespace voxtrav::kernels

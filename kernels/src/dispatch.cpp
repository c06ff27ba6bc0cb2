// Variant names, what is compiled in and runnable, each family's variant and the process-wide
// choice, all read from the kernel registry (registry.inc, kernel_implementations.inc).
#include "voxtrav/kernels/dispatch.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "registry.hpp"

namespace voxtrav::kernels {

namespace detail {

std::uint32_t CpuFeatureBits(const CpuFeatures& cpu) noexcept {
  return (cpu.avx2 ? kCpuAvx2 : 0u) | (cpu.fma ? kCpuFma : 0u) |
         (cpu.avx512_vnni ? kCpuAvx512Vnni : 0u) | (cpu.neon ? kCpuNeon : 0u) |
         (cpu.neon_dotprod ? kCpuNeonDotprod : 0u);
}

namespace {

// One registry line built for this processor.
struct Line {
  Family family;
  Variant variant;
  std::uint32_t cpu;  // CpuFeatureBit mask
};

#define VOXTRAV_KERNEL_LINE(F, variant, Enumerator, bits) \
  Line{Family::k##F, Variant::Enumerator, (bits)},
constexpr Line kLines[] = {VOXTRAV_KERNEL_IMPLEMENTATIONS(VOXTRAV_KERNEL_LINE)};
#undef VOXTRAV_KERNEL_LINE

constexpr const char* kNames[] = {
#define VOXTRAV_KERNEL_NAME(name, Enumerator) #name,
    VOXTRAV_KERNEL_VARIANTS(VOXTRAV_KERNEL_NAME)
#undef VOXTRAV_KERNEL_NAME
};

// The union of the CPU features of v's built lines.
std::uint32_t Needs(Variant v) noexcept {
  std::uint32_t bits = 0;
  for (const Line& l : kLines) {
    if (l.variant == v) bits |= l.cpu;
  }
  return bits;
}

}  // namespace
}  // namespace detail

using detail::kLines;
using detail::Line;
using detail::kNames;
using detail::Needs;

const char* VariantName(Variant v) noexcept {
  const auto i = static_cast<std::size_t>(v);
  return i < sizeof(kNames) / sizeof(kNames[0]) ? kNames[i] : "unknown";
}

bool ParseVariant(const char* name, Variant* out) noexcept {
  if (name == nullptr) return false;
  for (int i = 0; i < kVariantCount; ++i) {
    if (std::strcmp(name, kNames[i]) == 0) {
      *out = static_cast<Variant>(i);
      return true;
    }
  }
  return false;
}

bool VariantCompiled(Variant v) noexcept {
  for (const Line& l : kLines) {
    if (l.variant == v) return true;
  }
  return false;
}

bool VariantRunnable(Variant v, const CpuFeatures& cpu) noexcept {
  const std::uint32_t needs = Needs(v);
  return VariantCompiled(v) && (detail::CpuFeatureBits(cpu) & needs) == needs;
}

Variant FamilyVariant(Family f, Variant v) noexcept {
  const std::uint32_t needs = Needs(v);
  Variant best = Variant::kScalar;
  for (const Line& l : kLines) {
    if (l.family != f || l.variant > v || (l.cpu & ~needs) != 0) continue;
    if (l.variant == v) return v;
    if (l.variant > best) best = l.variant;
  }
  return best;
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
  for (int i = kVariantCount - 1; i >= 0; --i) {
    if (VariantRunnable(static_cast<Variant>(i), cpu)) {
      c.variant = static_cast<Variant>(i);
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

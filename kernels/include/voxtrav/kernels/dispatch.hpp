// Kernel variant dispatch: which ISA variant of the compute kernels this process uses.
//
// The choice is made once, on the first call of ActiveVariant() (or ActiveDispatch()), from what
// was compiled in (VariantCompiled) and what the CPU reports (DetectCpuFeatures). The environment
// variable VOXTRAV_KERNELS=scalar|avx2|avx512vnni|neon|neondot forces one; a forced variant that is
// unknown, not compiled or not executable on this CPU is ignored (logged, and `forced_ignored` is
// set) and the automatic choice is used instead. The choice is logged once to stderr as
//   voxtrav.kernels: variant=<name> (<reason>)
// and stays queryable through ActiveDispatch().
//
// Automatic preference, best first: neondot, neon, avx512vnni, avx2, scalar.
//
// This header holds declarations only (no inline functions): it is included by the per-ISA
// translation units, and an inline function compiled with different ISA flags in two units could
// be merged by the linker into the wrong one.
//
// Thread-safety: every function here may be called from any thread. ActiveVariant() and
// ActiveDispatch() take a one-time initialisation guard on their first call only; call them at
// start-up or Plan time, never on a Run path.
#pragma once

#include <cstdint>

#include "voxtrav/kernels/cpu_features.hpp"

namespace voxtrav::kernels {

enum class Variant : std::uint8_t {
  kScalar = 0,  // portable C++: the reference and the specification of every result
  kAvx2,        // x86-64 AVX2 + FMA (int8: sign-extend to int16 + VPMADDWD, exact)
  kAvx512Vnni,  // x86-64 AVX-512 VNNI (optional; not built yet)
  kNeon,        // aarch64 Advanced SIMD without dotprod (int8: SMULL/SMLAL + SADALP; Xavier)
  kNeonDot,     // aarch64 with dotprod (int8: SDOT; Orin)
};
constexpr int kVariantCount = 5;

// Stable lowercase name ("scalar", "avx2", "avx512vnni", "neon", "neondot"). Never null.
const char* VariantName(Variant v) noexcept;

// Parses a name as printed by VariantName. Returns false (and leaves *out alone) if unknown.
bool ParseVariant(const char* name, Variant* out) noexcept;

// True if this build contains the variant's code.
bool VariantCompiled(Variant v) noexcept;

// True if the variant is compiled in and `cpu` can execute it.
bool VariantRunnable(Variant v, const CpuFeatures& cpu) noexcept;

struct DispatchChoice {
  Variant variant = Variant::kScalar;
  bool forced = false;          // VOXTRAV_KERNELS named this variant and it was honoured
  bool forced_ignored = false;  // VOXTRAV_KERNELS was set but unknown or not runnable
};

// Pure decision function: the variant for `cpu` given the value of VOXTRAV_KERNELS (`env`,
// nullptr or empty = automatic). ActiveVariant() is ChooseVariant(DetectCpuFeatures(), getenv()).
DispatchChoice ChooseVariant(const CpuFeatures& cpu, const char* env) noexcept;

// The process-wide choice (made and logged on first call, then constant).
const DispatchChoice& ActiveDispatch() noexcept;
Variant ActiveVariant() noexcept;

}  // namespace voxtrav::kernels

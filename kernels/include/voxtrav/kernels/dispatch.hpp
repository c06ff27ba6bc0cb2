// Kernel variant dispatch: which ISA variant of the compute kernels this process uses.
//
// The variants and kernel families come from the kernel registry (kernels/CMakeLists.txt, one line
// per family x variant with the CPU features it needs; registry.inc is generated from it). A
// variant is compiled in if any family has a line for it built for this processor; it is runnable
// on a CPU that has every CPU feature of all its lines. Each family runs, for a variant, its own
// implementation of that variant if it has one, else the best of its implementations that needs
// no CPU feature the variant lacks (FamilyVariant): e.g. the ray walk has no avx512vnni code and
// runs its avx2 code under avx512vnni.
//
// The choice is made once, on the first call of ActiveVariant() (or ActiveDispatch()), from what
// was compiled in (VariantCompiled) and what the CPU reports (DetectCpuFeatures). The environment
// variable VOXTRAV_KERNELS=<variant name> (scalar|avx2|avx512vnni|neon|neondot) forces one; a
// forced variant that is unknown, not compiled or not executable on this CPU is ignored (logged,
// and `forced_ignored` is set) and the automatic choice is used instead. The choice is logged once
// to stderr as
//   voxtrav.kernels: variant=<name> (<reason>)
// and stays queryable through ActiveDispatch().
//
// Automatic preference: the last runnable variant in registry order, i.e. best first: neondot,
// neon, avx512vnni, avx2, scalar.
//
// This header holds declarations and constants only (no inline functions): it is included by the
// per-ISA translation units, and an inline function compiled with different ISA flags in two units
// could be merged by the linker into the wrong one.
//
// Thread-safety: every function here may be called from any thread. ActiveVariant() and
// ActiveDispatch() take a one-time initialisation guard on their first call only; call them at
// start-up or Plan time, never on a Run path.
#pragma once

#include <cstdint>

#include "voxtrav/kernels/cpu_features.hpp"
#include "voxtrav/kernels/registry.inc"

namespace voxtrav::kernels {

// One enumerator per variant of the registry, in registry order: kScalar (portable C++, the
// reference and the specification of every result), kAvx2, kAvx512vnni, kNeon, kNeondot, ...
enum class Variant : std::uint8_t {
#define VOXTRAV_KERNEL_VARIANT_ENUMERATOR(name, Enumerator) Enumerator,
  VOXTRAV_KERNEL_VARIANTS(VOXTRAV_KERNEL_VARIANT_ENUMERATOR)
#undef VOXTRAV_KERNEL_VARIANT_ENUMERATOR
};
#define VOXTRAV_KERNEL_COUNT_ONE(...) +1
constexpr int kVariantCount = 0 VOXTRAV_KERNEL_VARIANTS(VOXTRAV_KERNEL_COUNT_ONE);

// One enumerator per kernel family of the registry: kSparseConv, kRayWalk, ...
enum class Family : std::uint8_t {
#define VOXTRAV_KERNEL_FAMILY_ENUMERATOR(name, Name) k##Name,
  VOXTRAV_KERNEL_FAMILIES(VOXTRAV_KERNEL_FAMILY_ENUMERATOR)
#undef VOXTRAV_KERNEL_FAMILY_ENUMERATOR
};
constexpr int kFamilyCount = 0 VOXTRAV_KERNEL_FAMILIES(VOXTRAV_KERNEL_COUNT_ONE);
#undef VOXTRAV_KERNEL_COUNT_ONE

// Stable lowercase name, as in the registry ("scalar", "avx2", "avx512vnni", ...). Never null.
const char* VariantName(Variant v) noexcept;

// Parses a name as printed by VariantName. Returns false (and leaves *out alone) if unknown.
bool ParseVariant(const char* name, Variant* out) noexcept;

// True if this build contains the variant's code.
bool VariantCompiled(Variant v) noexcept;

// True if the variant is compiled in and `cpu` has every CPU feature of all its registry lines
// (then it can execute every family's code for the variant, FamilyVariant included).
bool VariantRunnable(Variant v, const CpuFeatures& cpu) noexcept;

// The variant whose code family `f` runs when variant `v` is requested: `v` if the family has a
// registry line for it built here, else the latest of the family's built lines that comes before
// `v` in registry order and needs no CPU feature `v`'s lines do not (at worst scalar). The code
// that runs reports this variant (SparseConv*::last_ran, WalkBitmaps::ran, ...).
Variant FamilyVariant(Family f, Variant v) noexcept;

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

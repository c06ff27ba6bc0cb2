// What the CPU this process runs on can execute, read once from the OS / the CPU itself
// (cpuid + xgetbv on x86-64, getauxval(AT_HWCAP) on aarch64). Kernel dispatch chooses a variant
// from this and from what was compiled in.
//
// Thread-safety: DetectCpuFeatures() is safe to call from any thread; it does not allocate.
#pragma once

namespace voxtrav::kernels {

struct CpuFeatures {
  // x86-64
  bool avx2 = false;         // AVX2 with OS support for YMM state
  bool fma = false;          // FMA3 (the fp32 AVX2 kernels need it together with avx2)
  bool avx512_vnni = false;  // AVX-512 F/BW/VL + VNNI with OS support for ZMM state
  // aarch64
  bool neon = false;         // Advanced SIMD (always present on ARMv8-A Linux)
  bool neon_dotprod = false; // SDOT/UDOT (ARMv8.2-A optional, Orin yes, Xavier Carmel no)
};

CpuFeatures DetectCpuFeatures() noexcept;

}  // namespace voxtrav::kernels

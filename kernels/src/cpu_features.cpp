#include "voxtrav/kernels/cpu_features.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#include <immintrin.h>

#include <cstdint>
#elif defined(__aarch64__)
#include <sys/auxv.h>
#ifndef HWCAP_ASIMD
#define HWCAP_ASIMD (1 << 1)
#endif
#ifndef HWCAP_ASIMDDP
#define HWCAP_ASIMDDP (1 << 20)
#endif
#endif

namespace voxtrav::kernels {

#if defined(__x86_64__) || defined(__i386__)
namespace {
// XCR0: which register states the OS saves. Only called after CPUID reported OSXSAVE.
std::uint64_t ReadXcr0() noexcept { return _xgetbv(0); }
}  // namespace

CpuFeatures DetectCpuFeatures() noexcept {
  CpuFeatures f;
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (__get_cpuid(1, &a, &b, &c, &d) == 0) return f;
  const bool osxsave = (c & (1u << 27)) != 0;
  if (!osxsave) return f;
  const bool fma3 = (c & (1u << 12)) != 0;
  const std::uint64_t xcr0 = ReadXcr0();
  const bool ymm = (xcr0 & 0x6) == 0x6;
  f.fma = ymm && fma3;
  const bool zmm = (xcr0 & 0xe6) == 0xe6;
  if (__get_cpuid_count(7, 0, &a, &b, &c, &d) == 0) return f;
  f.avx2 = ymm && (b & (1u << 5)) != 0;
  const bool avx512f = (b & (1u << 16)) != 0;
  const bool avx512bw = (b & (1u << 30)) != 0;
  const bool avx512vl = (b & (1u << 31)) != 0;
  const bool vnni = (c & (1u << 11)) != 0;
  f.avx512_vnni = zmm && avx512f && avx512bw && avx512vl && vnni;
  return f;
}
#elif defined(__aarch64__)
CpuFeatures DetectCpuFeatures() noexcept {
  CpuFeatures f;
  const unsigned long hw = getauxval(AT_HWCAP);
  f.neon = (hw & HWCAP_ASIMD) != 0;
  f.neon_dotprod = (hw & HWCAP_ASIMDDP) != 0;
  return f;
}
#else
CpuFeatures DetectCpuFeatures() noexcept { return CpuFeatures{}; }
#endif

}  // namespace voxtrav::kernels

# Toolchain file: cross-compile for 64-bit ARM Linux with Debian's g++-aarch64-linux-gnu
# (scripts/setup-cross-deps installs it). Target libraries and headers come from the cross
# toolchain's sysroot /usr/aarch64-linux-gnu. No -march here: the baseline ARMv8-A (plain NEON)
# runs on every aarch64 core, and ISA extensions are enabled per source file (kernels/).
# Executables built with it run on the build machine through qemu-aarch64 (qemu-user), which
# CMake / ctest use as CMAKE_CROSSCOMPILING_EMULATOR; select the emulated core with QEMU_CPU. The
# guest's library path is pinned to the sysroot's lib (-E LD_LIBRARY_PATH): otherwise, once
# Debian's arm64 libc is installed too (scripts/setup-arm64-deps), the sysroot's loader finds that
# newer libc in /lib/aarch64-linux-gnu first, and with the mismatched pair every thread creation
# hangs under qemu 7.2.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(VOXTRAV_AARCH64_SYSROOT /usr/aarch64-linux-gnu CACHE PATH "aarch64 target libraries (qemu -L)")
set(CMAKE_FIND_ROOT_PATH ${VOXTRAV_AARCH64_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

find_program(VOXTRAV_QEMU_AARCH64 qemu-aarch64)
if(VOXTRAV_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${VOXTRAV_QEMU_AARCH64} -L ${VOXTRAV_AARCH64_SYSROOT}
      -E LD_LIBRARY_PATH=${VOXTRAV_AARCH64_SYSROOT}/lib)
endif()

# Toolchain file: cross-compile for a stock Jetson (JetPack 5 = Ubuntu 20.04, glibc 2.31; JetPack 6)
# against the private Debian 11 root that scripts/jetpack-root assembles (issue 20): its compiler
# (Debian 11's aarch64-linux-gnu-g++-10, GCC 10.2), its glibc 2.31 and GCC 10 libstdc++ (the cross
# sysroot <root>/usr/aarch64-linux-gnu) and its arm64 -dev packages (<root>/usr/lib/aarch64-linux-gnu,
# <root>/usr/include). --sysroot=<root> (CMAKE_SYSROOT) makes the compiler and the linker search
# only the root: neither the host's /usr/include nor the Debian 12 arm64 multiarch packages a
# machine set up for scripts/cross-build (cmake/aarch64-linux-gnu-multiarch.cmake) has in
# /usr/lib/aarch64-linux-gnu are seen. No -march: the baseline ARMv8-A runs on Xavier and Orin;
# kernels enable ISA extensions per source file. Programs (fastddsgen, Java) are the host's.
#
# Executables run on the build machine through qemu-aarch64 (CMAKE_CROSSCOMPILING_EMULATOR) with
# -L <root> (the root's dynamic loader and libc6:arm64) and the root's library dirs as the guest's
# LD_LIBRARY_PATH, as absolute paths: qemu's -L falls back to the host's file when the root lacks
# one, and ld.so's default /lib/aarch64-linux-gnu would otherwise find the host's Debian 12 arm64
# libstdc++ before the root's /usr/lib/aarch64-linux-gnu one. QEMU_CPU selects the emulated core.
#   -DVOXTRAV_JETPACK_ROOT=dir (or the environment variable): the root (default build/jetpack-root)
# System, processor, find-root modes and qemu-aarch64 as the plain aarch64 toolchain file has them;
# compilers, roots and the emulator's arguments are replaced below.
include(${CMAKE_CURRENT_LIST_DIR}/aarch64-linux-gnu.cmake)

# Passed on to try_compile projects, which re-read this file without the cache.
if(NOT DEFINED VOXTRAV_JETPACK_ROOT)
  if(DEFINED ENV{VOXTRAV_JETPACK_ROOT})
    set(VOXTRAV_JETPACK_ROOT "$ENV{VOXTRAV_JETPACK_ROOT}")
  else()
    get_filename_component(VOXTRAV_JETPACK_ROOT "${CMAKE_CURRENT_LIST_DIR}/../build/jetpack-root"
                           ABSOLUTE)
  endif()
endif()
set(VOXTRAV_JETPACK_ROOT "${VOXTRAV_JETPACK_ROOT}" CACHE PATH
    "Private Debian 11 root assembled by scripts/jetpack-root")
set(ENV{VOXTRAV_JETPACK_ROOT} "${VOXTRAV_JETPACK_ROOT}")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES VOXTRAV_JETPACK_ROOT)
if(NOT EXISTS "${VOXTRAV_JETPACK_ROOT}/usr/bin/aarch64-linux-gnu-g++-10")
  message(FATAL_ERROR "no JetPack root at ${VOXTRAV_JETPACK_ROOT}: run scripts/jetpack-root")
endif()

set(CMAKE_SYSROOT "${VOXTRAV_JETPACK_ROOT}")
set(CMAKE_C_COMPILER "${VOXTRAV_JETPACK_ROOT}/usr/bin/aarch64-linux-gnu-gcc-10")
set(CMAKE_CXX_COMPILER "${VOXTRAV_JETPACK_ROOT}/usr/bin/aarch64-linux-gnu-g++-10")
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# The cross sysroot holds glibc and libstdc++ (qemu -L and the library checks use it, too).
set(VOXTRAV_AARCH64_SYSROOT "${VOXTRAV_JETPACK_ROOT}/usr/aarch64-linux-gnu" CACHE PATH
    "aarch64 glibc and libstdc++ of the JetPack root" FORCE)
# Searched after CMAKE_SYSROOT (the root), which CMake puts first.
set(CMAKE_FIND_ROOT_PATH "${VOXTRAV_AARCH64_SYSROOT}")
set(CMAKE_FIND_PACKAGE_NO_SYSTEM_PACKAGE_REGISTRY ON)
set(CMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY ON)
# pkg-config (FindOpenSSL and other find modules take hints from it) must report the root's paths.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${VOXTRAV_JETPACK_ROOT}")
set(ENV{PKG_CONFIG_LIBDIR}
    "${VOXTRAV_JETPACK_ROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${VOXTRAV_JETPACK_ROOT}/usr/share/pkgconfig")
unset(ENV{PKG_CONFIG_PATH})
# FindHDF5 would ask the root's h5cc (a script naming /usr paths); a "wrapper" that fails makes it
# search for the headers and libraries instead.
set(HDF5_C_COMPILER_EXECUTABLE /bin/false CACHE FILEPATH "not used when cross-compiling")

if(VOXTRAV_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${VOXTRAV_QEMU_AARCH64} -L ${VOXTRAV_JETPACK_ROOT}
      -E LD_LIBRARY_PATH=${VOXTRAV_JETPACK_ROOT}/lib/aarch64-linux-gnu:${VOXTRAV_JETPACK_ROOT}/usr/lib/aarch64-linux-gnu)
endif()

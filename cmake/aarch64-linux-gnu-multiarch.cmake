# Toolchain file: cross-compile the whole project for 64-bit ARM Linux with Debian's
# g++-aarch64-linux-gnu against Debian's arm64 multiarch packages (scripts/setup-arm64-deps).
# Used by scripts/cross-build aarch64. (kernels/cross uses the plainer cmake/aarch64-linux-gnu.cmake,
# which needs no arm64 packages.)
#
# Where target libraries come from, searched in this order:
#  1. VOXTRAV_ARM64_DEVROOT: a private root holding arm64 -dev packages that cannot be installed next
#     to their amd64 twins (liboctomap-dev, libyaml-cpp-dev, libhdf5-dev), unpacked with dpkg-deb -x;
#  2. / with CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu: /usr/lib/aarch64-linux-gnu (the :arm64
#     packages) and the architecture-independent /usr/share, /usr/include (Eigen, CLI11, asio);
#  3. the cross toolchain's own /usr/aarch64-linux-gnu (glibc, libstdc++).
# No -march: the baseline ARMv8-A runs on every aarch64 core; kernels enable ISA extensions per
# source file. Programs (fastddsgen, which is Java) are always the host's.
#
# Executables run on the build machine through qemu-aarch64 (CMAKE_CROSSCOMPILING_EMULATOR, used
# by gtest_discover_tests and ctest): the dynamic loader and libc come from /usr/aarch64-linux-gnu
# (-L), the other libraries from the arm64 multiarch dirs and the private root, passed to the guest
# only (-E LD_LIBRARY_PATH=..., the host qemu process is not affected). QEMU_CPU from the
# environment selects the emulated core (default: qemu's "max").
include(${CMAKE_CURRENT_LIST_DIR}/aarch64-linux-gnu.cmake)

set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

# Passed on to try_compile projects, which re-read this file without the cache.
if(NOT DEFINED VOXTRAV_ARM64_DEVROOT AND DEFINED ENV{VOXTRAV_ARM64_DEVROOT})
  set(VOXTRAV_ARM64_DEVROOT "$ENV{VOXTRAV_ARM64_DEVROOT}")
endif()
set(VOXTRAV_ARM64_DEVROOT "${VOXTRAV_ARM64_DEVROOT}" CACHE PATH
    "Private root of arm64 -dev packages unpacked by scripts/setup-arm64-deps")
set(ENV{VOXTRAV_ARM64_DEVROOT} "${VOXTRAV_ARM64_DEVROOT}")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES VOXTRAV_ARM64_DEVROOT)

set(CMAKE_FIND_ROOT_PATH "")
if(VOXTRAV_ARM64_DEVROOT)
  list(APPEND CMAKE_FIND_ROOT_PATH ${VOXTRAV_ARM64_DEVROOT})
endif()
list(APPEND CMAKE_FIND_ROOT_PATH / ${VOXTRAV_AARCH64_SYSROOT})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The host's amd64 package configs must never be taken: only the aarch64 dirs and
# architecture-independent ones are searched (CMAKE_LIBRARY_ARCHITECTURE above), and the system
# package registry (which lists host builds) is ignored.
set(CMAKE_FIND_PACKAGE_NO_SYSTEM_PACKAGE_REGISTRY ON)
set(CMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY ON)
# pkg-config (FindOpenSSL and other find modules take hints from it) must report arm64 paths.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
unset(ENV{PKG_CONFIG_PATH})
# FindHDF5 would ask the host's h5cc (amd64 paths); a "wrapper" that fails makes it search for the
# headers and libraries instead (found in the private root).
set(HDF5_C_COMPILER_EXECUTABLE /bin/false CACHE FILEPATH "not used when cross-compiling")

# Libraries that arm64 shared libraries depend on are found by the linker in the arm64 multiarch
# dirs (its default search path); the private root's, too.
if(VOXTRAV_ARM64_DEVROOT)
  foreach(_kind EXE SHARED MODULE)
    string(APPEND CMAKE_${_kind}_LINKER_FLAGS_INIT
           " -Wl,-rpath-link,${VOXTRAV_ARM64_DEVROOT}/usr/lib/aarch64-linux-gnu")
  endforeach()
endif()

set(VOXTRAV_AARCH64_LD_LIBRARY_PATH
    "${VOXTRAV_AARCH64_SYSROOT}/lib:/lib/aarch64-linux-gnu:/usr/lib/aarch64-linux-gnu")
if(VOXTRAV_ARM64_DEVROOT)
  string(APPEND VOXTRAV_AARCH64_LD_LIBRARY_PATH ":${VOXTRAV_ARM64_DEVROOT}/usr/lib/aarch64-linux-gnu")
endif()
if(VOXTRAV_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${VOXTRAV_QEMU_AARCH64} -L ${VOXTRAV_AARCH64_SYSROOT}
      -E LD_LIBRARY_PATH=${VOXTRAV_AARCH64_LD_LIBRARY_PATH})
endif()

# Debian packages with CPack (`cpack -G DEB` in a build tree; scripts/cross-build runs it):
#   voxtrav             voxtrav, voxtrav-echo, voxtrav-model; share/voxtrav/ (DDS profile, default
#                       config, the model models/voxtrav.vxw when the source tree has one, the ROS 2
#                       launch file, RViz and Foxglove views and voxtrav_msgs package sources);
#                       /etc/voxtrav/voxtrav.yaml and /etc/default/voxtrav (conffiles); the systemd
#                       unit voxtrav.service (deploy/systemd/, not enabled on install)
#   voxtrav-sim-tools   voxtrav-lidar-sim, voxtrav-sim (simulated sensors for bring-up and tests;
#                       separate because they pull in MuJoCo, assimp, HDF5)
#   voxtrav-dev         headers, static libraries and the CMake package for find_package(voxtrav)
# The architecture follows the target (arm64 when cross-compiled for aarch64), dependencies on
# shared libraries come from dpkg-shlibdeps. The packages install under CMAKE_INSTALL_PREFIX, which
# is also compiled into the tools (they find share/voxtrav/ there): build packages with
# -DCMAKE_INSTALL_PREFIX=/usr, as scripts/cross-build does.
# How files are split among the packages: deploy/package_component.cmake.in.
option(VOXTRAV_PACKAGE_DEB "Define the Debian packages (cpack -G DEB)" ON)
if(NOT VOXTRAV_PACKAGE_DEB)
  return()
endif()

set(VOXTRAV_PACKAGE_SIM_TOOLS voxtrav-lidar-sim voxtrav-sim)
set(VOXTRAV_SYSCONF_DIR "${CMAKE_INSTALL_FULL_SYSCONFDIR}/voxtrav")
set(VOXTRAV_BIN_DIR "${CMAKE_INSTALL_FULL_BINDIR}")
set(VOXTRAV_DOC_DIR "${CMAKE_INSTALL_FULL_DOCDIR}")
# /usr/lib/systemd/system for the /usr prefix (the same dir as /lib/systemd/system on Debian 12 and
# Ubuntu 20.04+); systemd also reads /usr/local/lib/systemd/system.
set(VOXTRAV_SYSTEMD_UNIT_DIR "${CMAKE_INSTALL_PREFIX}/lib/systemd/system")
if(NOT DEFINED VOXTRAV_ARM64_DEVROOT)
  set(VOXTRAV_ARM64_DEVROOT "")
endif()
configure_file(${PROJECT_SOURCE_DIR}/deploy/systemd/voxtrav.service.in
               ${PROJECT_BINARY_DIR}/deploy/voxtrav.service @ONLY)
configure_file(${PROJECT_SOURCE_DIR}/deploy/package_component.cmake.in
               ${PROJECT_BINARY_DIR}/deploy/package_component.cmake @ONLY)
file(WRITE ${PROJECT_BINARY_DIR}/deploy/conffiles
     "${VOXTRAV_SYSCONF_DIR}/voxtrav.yaml\n/etc/default/voxtrav\n")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME voxtrav)
set(CPACK_PACKAGE_VENDOR "voxtrav")
set(CPACK_PACKAGE_CONTACT "voxtrav maintainers <voxtrav@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX "${CMAKE_INSTALL_PREFIX}")
# Package-only files go to absolute paths (/etc); DESTDIR keeps them inside CPack's staging dir.
set(CPACK_SET_DESTDIR ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime simtools dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS OFF)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
endif()

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME voxtrav)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/deploy/debian/postinst ${PROJECT_SOURCE_DIR}/deploy/debian/prerm
    ${PROJECT_SOURCE_DIR}/deploy/debian/postrm ${PROJECT_BINARY_DIR}/deploy/conffiles)
set(CPACK_DEBIAN_SIMTOOLS_PACKAGE_NAME voxtrav-sim-tools)
set(CPACK_DEBIAN_DEV_PACKAGE_NAME voxtrav-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
# What find_package(voxtrav) finds in turn (cmake/voxtravConfig.cmake.in) and what the static
# libraries link (xxhash, HDF5 by path, yaml-cpp, and voxtrav::bag's sqlite3 / zstd / lz4 by name).
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "libfmt-dev, libspdlog-dev, libeigen3-dev, libfastcdr-dev, libfastrtps-dev, libassimp-dev, liboctomap-dev, libmujoco-dev, liburdfdom-dev, libhdf5-dev, libxxhash-dev, libyaml-cpp-dev, libsqlite3-dev, libzstd-dev, liblz4-dev")

include(CPack)
cpack_add_component(runtime DISPLAY_NAME "voxtrav daemon and tools"
  DESCRIPTION "The voxtrav daemon (LiDAR + odometry over DDS in, per-voxel risk out), voxtrav-echo, voxtrav-model, default configuration, DDS profile and systemd unit")
cpack_add_component(simtools DISPLAY_NAME "voxtrav simulation tools"
  DESCRIPTION "voxtrav-lidar-sim (simulated LiDARs and odometry over DDS) and voxtrav-sim (offline labelling)")
cpack_add_component(dev DISPLAY_NAME "voxtrav development files"
  DESCRIPTION "Headers, static libraries and the CMake package (find_package(voxtrav))")
foreach(_component runtime simtools dev)
  install(SCRIPT ${PROJECT_BINARY_DIR}/deploy/package_component.cmake COMPONENT ${_component})
endforeach()

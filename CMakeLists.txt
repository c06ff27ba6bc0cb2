# voxtrav: real-time, policy-guided traversability for legged robots.
# One library target per top-level folder (interop/ has two: the OctoMap file format, and its
# conversion to the runtime's map; bag/ a header-only second for recording DDS messages). Layers,
# each folder using only those to its left:
#   common <- ddsidl (generated ROS 2 types) <- dds (the wire layer), codecs (message layouts)
#   <- kernels, weights_format
#   <- runtime (the daemon's stages) <- client, planner (risk-map consumers: common, ddsidl, dds
#   and codecs only), interop, model_export, bag, replay, tools (voxtrav-echo) <- sim_pipeline (offline,
#   on all of them).
# interop converts other tools' files to and from the runtime's map off the robot, bag reads and
# writes ROS 2 bags (MCAP, rosbag2 .db3) for recording and replay, replay runs a bag through the
# runtime's stages on message time, model_export calibrates and quantizes a trained model.
cmake_minimum_required(VERSION 3.16)
project(voxtrav VERSION 0.1.0 DESCRIPTION "Real-time traversability runtime for legged robots"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VOXTRAV_BUILD_TESTS "Build the ctest suite" ON)
option(VOXTRAV_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(VOXTRAV_BUILD_TOOLS "Build the command-line tools" ON)
# Off for a deployment-only build (the JetPack package, cmake/aarch64-jetpack.cmake: Debian 11 has
# no MuJoCo): no sim_pipeline, so neither MuJoCo, assimp nor HDF5 is needed. The tests that link
# sim_pipeline or run the simulator are then not defined (tests/CMakeLists.txt lists them); the
# benchmarks use the simulator and must be off too.
option(VOXTRAV_BUILD_SIM "Build sim_pipeline (LiDAR simulator, labelling, training support)" ON)
if(NOT VOXTRAV_BUILD_SIM AND VOXTRAV_BUILD_BENCH)
  message(FATAL_ERROR "VOXTRAV_BUILD_SIM=OFF needs VOXTRAV_BUILD_BENCH=OFF (it uses the simulator)")
endif()
option(VOXTRAV_ASSERTS "Keep assert() active in Release builds (tests run this way)" ON)
option(VOXTRAV_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(VOXTRAV_SANITIZE "" CACHE STRING "Sanitizer build: '' | address (address+undefined) | thread")
set_property(CACHE VOXTRAV_SANITIZE PROPERTY STRINGS "" address thread)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(VoxtravBuild)

find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
if(VOXTRAV_BUILD_SIM)
  find_package(assimp REQUIRED)
endif()
find_package(CLI11 REQUIRED)
# The robot URDF (runtime's robot model, sim_pipeline's collision bodies). urdfdom 1.0.4 (Debian 11,
# the JetPack build) exports variables only, no urdfdom::urdfdom_model target: make one.
find_package(urdfdom REQUIRED)
if(NOT TARGET urdfdom::urdfdom_model)
  find_library(VOXTRAV_URDFDOM_MODEL urdfdom_model HINTS ${urdfdom_LIBRARY_DIRS})
  if(NOT VOXTRAV_URDFDOM_MODEL)
    message(FATAL_ERROR "urdfdom found, but neither its target urdfdom::urdfdom_model nor "
                        "liburdfdom_model")
  endif()
  add_library(urdfdom::urdfdom_model INTERFACE IMPORTED)
  set_target_properties(urdfdom::urdfdom_model PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${urdfdom_INCLUDE_DIRS}"
    INTERFACE_LINK_LIBRARIES "${VOXTRAV_URDFDOM_MODEL};${console_bridge_LIBRARIES}")
endif()
find_package(octomap REQUIRED)

# Where installed data (DDS profile, default config) lives; compiled into the tools so an installed
# binary finds its defaults without environment variables.
set(VOXTRAV_DATA_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/voxtrav")

add_subdirectory(common)
add_subdirectory(ddsidl)
add_subdirectory(dds)
add_subdirectory(codecs)
add_subdirectory(kernels)
add_subdirectory(weights_format)
add_subdirectory(runtime)
add_subdirectory(interop)
add_subdirectory(model_export)
add_subdirectory(bag)
add_subdirectory(replay)
add_subdirectory(client)
add_subdirectory(planner)
add_subdirectory(tools)
if(VOXTRAV_BUILD_SIM)
  add_subdirectory(sim_pipeline)
endif()
add_subdirectory(deploy)

if(VOXTRAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VOXTRAV_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(VoxtravInstall)
# Debian packages (cpack -G DEB): voxtrav, voxtrav-sim-tools, voxtrav-dev; see the file.
include(VoxtravPackaging)

# runtime: the on-robot daemon's building blocks, on the wire layer (voxtrav::dds, dds/). Folders in
# the order a scan flows through them (each uses only those before it, tests/layering):
#   src/input        wire messages (PointCloud2, poses, TF, joint states) decoded into preallocated
#                    buffers; the robot URDF (urdfdom, private): extrinsics, the self filter; scan
#                    assembly: deskew and the merge of the LiDARs into one sweep (SweepConfig)
#   src/map          the robot-centric occupancy map and the network's window
#   src/network      the sparse 3D CNN executor (int8 / fp32), one arena carved at Plan
#   src/postprocess  temporal fusion and island removal on the network's RiskFrame
#   src/output       the published forms: risk PointCloud2, native RiskMap, diagnostics
#   src/pipeline     the daemon: configuration (yaml-cpp, private), the stages' threads and their
#                    wiring, services, snapshots, the replay driver
# No liboctomap: OctoMap interop is voxtrav::octomap_interop (interop/), which the daemon does not
# link (checked by tests/runtime/tools).
file(GLOB _runtime_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
find_package(yaml-cpp REQUIRED)
voxtrav_library(runtime ${_runtime_sources})
target_link_libraries(voxtrav_runtime PUBLIC voxtrav::common voxtrav::ddsidl voxtrav::dds
                                             voxtrav::codecs voxtrav::kernels
                                             voxtrav::weights_format Eigen3::Eigen
                                             spdlog::spdlog Threads::Threads
                                      PRIVATE yaml-cpp urdfdom::urdfdom_model)
install(FILES config/voxtrav.yaml DESTINATION ${VOXTRAV_DATA_INSTALL_DIR})

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav SOURCES tools/voxtrav.cpp LIBS voxtrav::runtime CLI11::CLI11)
  # voxtrav-ctl: calls the daemon's services (reset, save) like `ros2 service call`, without ROS.
  voxtrav_tool(voxtrav-ctl SOURCES tools/voxtrav_ctl.cpp LIBS voxtrav::dds CLI11::CLI11)
  target_compile_definitions(voxtrav PRIVATE
    VOXTRAV_BUILD_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
    VOXTRAV_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/voxtrav")
endif()

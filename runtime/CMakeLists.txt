# runtime: the on-robot daemon's building blocks.
#   src/dds    thin Fast DDS adapter: participant from the XML profile, typed publishers, WaitSet
#              subscribers that hand samples to wait-free rings
#   src/input  decoding of wire messages (PointCloud2, poses) into preallocated buffers
#   src/pipeline  the daemon's stages; config_yaml.cpp parses its YAML configuration (yaml-cpp,
#              private)
#   src/input/robot_model.cpp  the robot URDF (urdfdom, private): sensor extrinsics, self filter
# No liboctomap: OctoMap interop is voxtrav::octomap_interop (interop/), which the daemon does not
# link (checked by tests/runtime/tools).
file(GLOB _runtime_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
find_package(yaml-cpp REQUIRED)
voxtrav_library(runtime ${_runtime_sources})
target_link_libraries(voxtrav_runtime PUBLIC voxtrav::common voxtrav::ddsidl voxtrav::kernels
                                             voxtrav::weights_format Eigen3::Eigen
                                             spdlog::spdlog Threads::Threads
                                      PRIVATE yaml-cpp urdfdom::urdfdom_model)
# The shipped DDS profile, found by the tools in the build tree and after installation.
target_compile_definitions(voxtrav_runtime PRIVATE
  VOXTRAV_BUILD_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
  VOXTRAV_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/voxtrav")
install(FILES config/dds_profile.xml config/voxtrav.yaml DESTINATION ${VOXTRAV_DATA_INSTALL_DIR})

if(VOXTRAV_BUILD_TOOLS)
  # voxtrav-echo summarises risk maps through voxtrav::client (client/, defined after runtime/).
  voxtrav_tool(voxtrav-echo SOURCES tools/voxtrav_echo.cpp LIBS voxtrav::runtime voxtrav::client
                                                                CLI11::CLI11)
  voxtrav_tool(voxtrav SOURCES tools/voxtrav.cpp LIBS voxtrav::runtime CLI11::CLI11)
  # voxtrav-ctl: calls the daemon's services (reset, save) like `ros2 service call`, without ROS.
  voxtrav_tool(voxtrav-ctl SOURCES tools/voxtrav_ctl.cpp LIBS voxtrav::runtime CLI11::CLI11)
  target_compile_definitions(voxtrav PRIVATE
    VOXTRAV_BUILD_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
    VOXTRAV_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/voxtrav")
endif()

voxtrav_add_test(ddsidl_wire_test SOURCES wire_test.cpp roundtrip_test.cpp LIBS voxtrav::ddsidl)

# The voxtrav_msgs ROS 2 package sources (ddsidl/ros2/voxtrav_msgs) against the daemon's real
# bytes: voxtrav-lidar-sim -> voxtrav (shipped model) -> ddsidl_risk_capture (raw payloads and the
# project's own decode), then Foxglove's independent .msg parser and CDR reader (npm packages of
# tests/support/node, installed by scripts/setup-deps into build/node) compare field for field,
# with negative controls (two members swapped, one missing). DDS domain 87.
find_package(nlohmann_json REQUIRED)
add_executable(ddsidl_risk_capture risk_capture.cpp)
target_include_directories(ddsidl_risk_capture PRIVATE ${PROJECT_SOURCE_DIR}/tests/dds)
target_link_libraries(ddsidl_risk_capture PRIVATE voxtrav::runtime voxtrav::client CLI11::CLI11
                                                  nlohmann_json::nlohmann_json)
voxtrav_project_flags(ddsidl_risk_capture)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim)
  add_test(NAME ddsidl_ros2_msg_decode
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ros2_msg_decode_test.sh
                   $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:ddsidl_risk_capture> ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw 87
                   ${PROJECT_SOURCE_DIR}/ddsidl/ros2/voxtrav_msgs
                   ${PROJECT_SOURCE_DIR}/ddsidl/idl/voxtrav_msgs/msg/RiskMap.idl
                   ${PROJECT_SOURCE_DIR}/build/node/node_modules ${PROJECT_VERSION})
  set_tests_properties(ddsidl_ros2_msg_decode PROPERTIES TIMEOUT 60 LABELS "dds;two_process"
                       RESOURCE_LOCK voxtrav_daemon_runs)
endif()

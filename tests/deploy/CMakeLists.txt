# deploy/ros2 (the RViz 2 view, the Foxglove layout, the ROS 2 launch file) and the voxtrav_msgs
# package sources, installed into a scratch prefix and checked against the code's topic and frame
# names (views_test.py; no ROS 2 needed): YAML / JSON / Python that parse, the risk cloud's
# colouring and box size, the launch file's defaults and the daemon command line it builds
# (accepted by voxtrav --check-config). cross_user_test.sh: the service's packaged VOXTRAV_ARGS
# (deploy/systemd/voxtrav.default) let a daemon of one user talk to peers of another.
find_package(nlohmann_json REQUIRED)
add_executable(deploy_topic_names topic_names.cpp)
target_link_libraries(deploy_topic_names PRIVATE voxtrav::runtime voxtrav::client
                                                 nlohmann_json::nlohmann_json)
voxtrav_project_flags(deploy_topic_names)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-plan)
  add_test(NAME deploy_ros2_views
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/views_test.py ${CMAKE_BINARY_DIR}
                   $<TARGET_FILE:deploy_topic_names> $<TARGET_FILE:voxtrav-plan>
                   $<TARGET_FILE:voxtrav> ${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml
                   ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw)
  set_tests_properties(deploy_ros2_views PROPERTIES LABELS deploy TIMEOUT 60)
endif()
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo)
  add_test(NAME deploy_cross_user_transport
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cross_user_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-echo> $<TARGET_FILE:voxtrav-model>
                   ${PROJECT_SOURCE_DIR}/deploy/systemd/voxtrav.default 81)
  # RESOURCE_LOCK voxtrav_daemon_runs: as the other whole-daemon runs (tests/runtime/pipeline).
  set_tests_properties(deploy_cross_user_transport PROPERTIES LABELS "deploy;dds;two_process" TIMEOUT 90
                       SKIP_RETURN_CODE 77 RESOURCE_LOCK voxtrav_daemon_runs)
endif()

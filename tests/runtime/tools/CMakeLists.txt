# Two-process tests of the tools: voxtrav-lidar-sim publishes, voxtrav-echo subscribes, once over
# shared memory and once over UDP loopback (each on its own DDS domain so they can run in parallel).
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo)
  foreach(_case "shm;61" "udp;62")
    list(GET _case 0 _transport)
    list(GET _case 1 _domain)
    add_test(NAME runtime_tools_lidar_sim_to_echo_${_transport}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lidar_sim_echo_test.sh
                     $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav-echo> ${_transport}
                     ${_domain})
    set_tests_properties(runtime_tools_lidar_sim_to_echo_${_transport} PROPERTIES TIMEOUT 90
                         LABELS "dds;two_process")
  endforeach()
endif()

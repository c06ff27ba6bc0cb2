# Tests of runtime/src/pipeline and the voxtrav daemon: deskew and sweep assembly on synthetic
# clouds and poses, the risk cloud, allocation-free steady state (in process), and the daemon end to
# end in separate processes (voxtrav-lidar-sim -> voxtrav -> voxtrav-echo, DDS domain 71), plus its
# refusal to start on a bad model or configuration.
voxtrav_add_test(runtime_pipeline_test SOURCES pipeline_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline)

if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo
   AND TARGET voxtrav-model)
  add_test(NAME runtime_pipeline_daemon_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_e2e_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-echo> $<TARGET_FILE:voxtrav-model>
                   71)
  set_tests_properties(runtime_pipeline_daemon_e2e PROPERTIES TIMEOUT 90 LABELS "dds;two_process")
  add_test(NAME runtime_pipeline_daemon_refuses_bad_inputs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_refuses_test.sh $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:voxtrav-model> ${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml)
  set_tests_properties(runtime_pipeline_daemon_refuses_bad_inputs PROPERTIES TIMEOUT 60)
endif()

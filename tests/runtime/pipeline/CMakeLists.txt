# Tests of runtime/src/pipeline and the voxtrav daemon: deskew and sweep assembly on synthetic
# clouds and poses, the risk cloud, allocation-free steady state (in process), and the daemon end to
# end in separate processes (voxtrav-lidar-sim -> voxtrav -> voxtrav-echo, DDS domain 71), plus its
# refusal to start on a bad model or configuration.
voxtrav_add_test(runtime_pipeline_test SOURCES pipeline_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline)
# Golden digests of the whole in-process pipeline with the shipped model, once per kernel variant
# of this architecture (a variant the CPU cannot run skips): every variant on x86-64 and aarch64
# must give the digests recorded in the test.
voxtrav_add_golden_test(runtime_pipeline_golden_test SOURCES golden_test.cpp LIBS voxtrav::runtime)
# The stage threads' shared steps (runtime/src/pipeline/pipeline_steps.hpp): reset epochs of
# scans and windows, bounded draining of the input rings.
voxtrav_add_test(runtime_pipeline_steps_test SOURCES pipeline_steps_test.cpp LIBS voxtrav::runtime)
target_include_directories(runtime_pipeline_steps_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/runtime/src/pipeline)
# The diagnostics report both runners publish (runtime/src/pipeline/diagnostics_report.hpp): keys
# per runner, problems as changes between samples, the writer's limits.
voxtrav_add_test(runtime_pipeline_diagnostics_report_test SOURCES diagnostics_report_test.cpp
                 LIBS voxtrav::runtime)
target_include_directories(runtime_pipeline_diagnostics_report_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/runtime/src/pipeline)
# The YAML configuration parser (pipeline/config_yaml.hpp) and its libFuzzer target, seeded with
# the shipped voxtrav.yaml and variants (corpus/daemon_config).
voxtrav_add_test(runtime_pipeline_config_yaml_test SOURCES config_yaml_test.cpp LIBS voxtrav::runtime)
target_compile_definitions(runtime_pipeline_config_yaml_test PRIVATE
  VOXTRAV_SHIPPED_CONFIG="${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml")
voxtrav_add_fuzzer(fuzz_daemon_config SOURCES fuzz_daemon_config.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/daemon_config)
# The save_map service's snapshots and files: the daemon's .bt encoder against liboctomap's writer
# (interop's ExportOctomapBt) and reader, the PLY layout, allocation-free captures.
voxtrav_add_test(runtime_pipeline_snapshot_test SOURCES snapshot_test.cpp
                 LIBS voxtrav::runtime voxtrav::octomap_interop octomap LABELS map)
# SIGHUP reload (pipeline/config_reload.hpp): which changed keys are applied and which need a
# restart.
find_package(yaml-cpp REQUIRED)  # its imported target here too (a bare name links -lyaml-cpp)
voxtrav_add_test(runtime_pipeline_config_reload_test SOURCES config_reload_test.cpp
                 LIBS voxtrav::runtime yaml-cpp)
target_compile_definitions(runtime_pipeline_config_reload_test PRIVATE
  VOXTRAV_SHIPPED_CONFIG="${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml")

if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo
   AND TARGET voxtrav-model)
  add_test(NAME runtime_pipeline_daemon_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_e2e_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-echo> $<TARGET_FILE:voxtrav-model>
                   71)
  # RESOURCE_LOCK voxtrav_daemon_runs: the tests that run the whole daemon fed by the simulator
  # (several processes at 10 Hz, each needing a core at times) never overlap under ctest -j; their
  # rate and drop checks assume the machine's cores.
  set_tests_properties(runtime_pipeline_daemon_e2e PROPERTIES TIMEOUT 90 LABELS "dds;two_process"
                       RESOURCE_LOCK voxtrav_daemon_runs)
  add_test(NAME runtime_pipeline_daemon_refuses_bad_inputs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_refuses_test.sh $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:voxtrav-model> ${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml)
  set_tests_properties(runtime_pipeline_daemon_refuses_bad_inputs PROPERTIES TIMEOUT 60)
endif()
# Whole-process allocation proof (daemon_no_alloc_test.sh): the daemon with the shipped model under
# the LD_PRELOAD allocation interposer (tests/support), fed by the simulator and read by three
# voxtrav-echo processes; no thread allocates outside Fast DDS while armed, and Fast DDS's
# allocations are printed per thread. First it shows the check fails on voxtrav-alloc-probe's known
# allocations. CI: >= 200 risk maps at the real 10 Hz (domain 79, about 35 s); soak: >= 1,000 risk
# maps with the simulator at 20 Hz, twice real time (domain 69, about 70 s; ctest -R
# runtime_pipeline_daemon_no_alloc_1000). Not when cross-compiling (qemu) or in sanitizer builds
# (no interposer there).
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-echo
   AND TARGET voxtrav-ctl AND TARGET voxtrav_alloc_interposer AND NOT CMAKE_CROSSCOMPILING)
  # voxtrav-ctl: a save_map, a reset and a save_map while armed (the stages stay allocation-free).
  function(_voxtrav_no_alloc_test name domain maps rate timeout)
    add_test(NAME ${name}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/daemon_no_alloc_test.sh
                     $<TARGET_FILE:voxtrav_alloc_interposer> $<TARGET_FILE:voxtrav-alloc-probe>
                     $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav>
                     $<TARGET_FILE:voxtrav-echo> ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw ${domain}
                     ${maps} ${rate} $<TARGET_FILE:voxtrav-ctl>)
    set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} LABELS "${ARGN}"
                         RESOURCE_LOCK voxtrav_daemon_runs)
  endfunction()
  _voxtrav_no_alloc_test(runtime_pipeline_daemon_no_alloc 79 200 10 120 dds two_process alloc)
  _voxtrav_no_alloc_test(runtime_pipeline_daemon_no_alloc_1000 69 1000 20 300 soak alloc)
endif()
# The daemon's services (reset, save_map) and SIGHUP reload in separate processes:
# voxtrav-lidar-sim -> voxtrav, voxtrav-ctl calling the services, diag_listener (tests' helper)
# following /diagnostics, octomap_read (liboctomap) and Open3D (python3-open3d) reading the saved
# files. DDS domains 95 (services) and 96 (reload).
add_executable(runtime_pipeline_diag_listener diag_listener.cpp)
target_link_libraries(runtime_pipeline_diag_listener PRIVATE voxtrav::runtime)
voxtrav_project_flags(runtime_pipeline_diag_listener)
add_executable(runtime_pipeline_octomap_read octomap_read.cpp)
target_link_libraries(runtime_pipeline_octomap_read PRIVATE octomap)
voxtrav_project_flags(runtime_pipeline_octomap_read)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-ctl AND TARGET voxtrav-lidar-sim
   AND TARGET voxtrav-model)
  add_test(NAME runtime_pipeline_services_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/services_e2e_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-ctl> $<TARGET_FILE:voxtrav-model>
                   $<TARGET_FILE:runtime_pipeline_diag_listener>
                   $<TARGET_FILE:runtime_pipeline_octomap_read> 95)
  set_tests_properties(runtime_pipeline_services_e2e PROPERTIES TIMEOUT 60
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
  add_test(NAME runtime_pipeline_reload_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reload_e2e_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-model>
                   $<TARGET_FILE:runtime_pipeline_diag_listener> 96)
  set_tests_properties(runtime_pipeline_reload_e2e PROPERTIES TIMEOUT 60
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
endif()
# TF end to end (tf_helper.cpp: a static broadcaster, an odometry-to-/tf relay and a registration
# node, as a ROS 2 robot runs them): tf_e2e_test.sh (DDS domain 98) checks that the extrinsics
# taken only from /tf_static (three-link chains, published before and after the daemon starts)
# give the YAML extrinsics' risk maps byte for byte; tf_frames_e2e_test.sh (domain 99) that clouds
# already registered in odom, and poses composed from an odom -> base_footprint -> base_link
# chain on /tf, give the reference risk maps up to rounding.
add_executable(runtime_pipeline_tf_helper tf_helper.cpp)
target_link_libraries(runtime_pipeline_tf_helper PRIVATE voxtrav::runtime)
voxtrav_project_flags(runtime_pipeline_tf_helper)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim
   AND TARGET voxtrav-risk-listener)
  add_test(NAME runtime_pipeline_tf_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tf_e2e_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-risk-listener>
                   $<TARGET_FILE:runtime_pipeline_tf_helper>
                   $<TARGET_FILE:runtime_pipeline_diag_listener>
                   ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw 98)
  set_tests_properties(runtime_pipeline_tf_e2e PROPERTIES TIMEOUT 60
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
  add_test(NAME runtime_pipeline_tf_frames_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tf_frames_e2e_test.sh
                   $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:voxtrav-risk-listener> $<TARGET_FILE:runtime_pipeline_tf_helper>
                   $<TARGET_FILE:runtime_pipeline_diag_listener>
                   ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw 99)
  set_tests_properties(runtime_pipeline_tf_frames_e2e PROPERTIES TIMEOUT 60
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
endif()
# The moving self filter end to end (leg_helper.cpp: a robot swinging a leg of
# tests/runtime/input/data/test_leg.urdf through its LiDAR's view, with and without /joint_states):
# leg_filter_e2e_test.sh (DDS domain 83) checks the leg's points are dropped and counted and leave
# no voxels, and that without joint states they are mapped (the negative control).
add_executable(runtime_pipeline_leg_helper leg_helper.cpp)
target_link_libraries(runtime_pipeline_leg_helper PRIVATE voxtrav::runtime)
voxtrav_project_flags(runtime_pipeline_leg_helper)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-risk-listener)
  add_test(NAME runtime_pipeline_leg_filter_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/leg_filter_e2e_test.sh $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:voxtrav-risk-listener> $<TARGET_FILE:runtime_pipeline_leg_helper>
                   $<TARGET_FILE:runtime_pipeline_diag_listener>
                   ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw
                   ${PROJECT_SOURCE_DIR}/tests/runtime/input/data/test_leg.urdf 83)
  set_tests_properties(runtime_pipeline_leg_filter_e2e PROPERTIES TIMEOUT 90
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
endif()
# The shipped model on the demo scene, three processes: the floor under the table traversable, the
# tabletop not walkable (domain 72).
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim
   AND TARGET voxtrav-risk-listener)
  add_test(NAME runtime_pipeline_table_traversable
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/table_traversable_test.sh
                   $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav>
                   $<TARGET_FILE:voxtrav-risk-listener> ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw 72)
  set_tests_properties(runtime_pipeline_table_traversable PROPERTIES TIMEOUT 90
                       LABELS "dds;two_process" RESOURCE_LOCK voxtrav_daemon_runs)
endif()

# The Pipeline (every stage thread) in process over DDS with the LiDAR simulator at 10 Hz: drops,
# latency percentiles, flat heap and RSS, consistent counters. One binary, three registrations:
# the 30 s version for CI (serial: it measures latency), the 10-minute soak (label "soak", excluded
# from scripts/test: ctest -R runtime_pipeline_soak_10min), and a 5 s small-sweep run of the
# threads that scripts/test-tsan runs under ThreadSanitizer. DDS domains 76, 77, 78. Needs the
# simulator (not built with VOXTRAV_BUILD_SIM=OFF).
if(VOXTRAV_BUILD_SIM)
  add_executable(runtime_pipeline_soak_test pipeline_soak_test.cpp)
  target_link_libraries(runtime_pipeline_soak_test PRIVATE voxtrav_test_support GTest::gtest
                        GTest::gtest_main voxtrav::runtime voxtrav::sim_pipeline)
  voxtrav_project_flags(runtime_pipeline_soak_test)
  add_test(NAME runtime_pipeline_soak_30s
           COMMAND runtime_pipeline_soak_test --gtest_filter=PipelineSoak.Short)
  set_tests_properties(runtime_pipeline_soak_30s PROPERTIES LABELS "dds;pipeline" TIMEOUT 120
                       RUN_SERIAL TRUE)
  add_test(NAME runtime_pipeline_soak_10min
           COMMAND runtime_pipeline_soak_test --gtest_filter=PipelineSoak.Long)
  set_tests_properties(runtime_pipeline_soak_10min PROPERTIES LABELS soak TIMEOUT 900)
  add_test(NAME runtime_pipeline_threads
           COMMAND runtime_pipeline_soak_test --gtest_filter=PipelineThreads.*)
  set_tests_properties(runtime_pipeline_threads PROPERTIES LABELS "dds;pipeline;threads" TIMEOUT 120)
endif()
# Faults on the wire (silent sensor, pose gap, clock jump, malformed clouds) and steps of the wall
# clock against the in-process Pipeline over DDS: diagnostics name them and risk maps keep coming.
# Its sensor timeouts assume the cores: one test at a time, never beside a daemon run.
voxtrav_add_test(runtime_pipeline_robustness_test SOURCES robustness_test.cpp
                 LIBS voxtrav::runtime LABELS "dds;pipeline" TIMEOUT 120
                 RESOURCE_LOCK voxtrav_daemon_runs)

# The daemon fed undecodable clouds and odometry (raw-bytes writers, tests/dds/raw_bytes_type.hpp):
# survives, /diagnostics names them.
voxtrav_add_test(runtime_pipeline_daemon_undecodable_test SOURCES daemon_undecodable_test.cpp
                 LIBS voxtrav::runtime LABELS "dds;pipeline" TIMEOUT 120)
target_include_directories(runtime_pipeline_daemon_undecodable_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/tests/dds)

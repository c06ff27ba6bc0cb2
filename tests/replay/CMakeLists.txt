# Tests of replay/ and the runtime's message-time driver (runtime/src/pipeline/replay_driver.cpp):
#   replay_driver_test   the driver in process on synthetic inputs with the shipped model:
#                        topic routing, timeouts on message time, no drops when a queue is full,
#                        undecodable bytes counted, no allocation in steady state, the same output
#                        for 1 and 2 map threads and across runs
#   replay_bag           voxtrav-lidar-sim --record bags through voxtrav-replay: byte-identical
#                        outputs across runs, thread counts, rates and input storages (MCAP none /
#                        lz4 / zstd / without summary, .db3, a bag directory), the output read and
#                        checked by @mcap/core and Foxglove's decoders (node/check_replay.js),
#                        --rate 1 in real time, truncated and corrupted bags refused with the
#                        reason and never a crash, voxtrav-risk-listener --bag on the output (DDS
#                        domain 65: the simulator publishes while it records)
#   replay_golden_*      golden_test's input as a recorded bag through BagReplay gives the
#                        in-process pipeline's risk maps, bit for bit, on every kernel variant
#   replay_live          the live daemon's risk maps (voxtrav-lidar-sim -> voxtrav, captured over
#                        DDS) equal, byte for byte, the replay's of the bag recorded in that run
#                        (DDS domain 66)
set(VOXTRAV_NODE_MODULES ${PROJECT_SOURCE_DIR}/build/node/node_modules)

voxtrav_add_test(replay_driver_test SOURCES replay_driver_test.cpp LIBS voxtrav::replay
                 LABELS replay TIMEOUT 60)
target_include_directories(replay_driver_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime/pipeline)
target_compile_definitions(replay_driver_test PRIVATE
  VOXTRAV_SHIPPED_MODEL="${PROJECT_SOURCE_DIR}/models/voxtrav.vxw")

# The golden input as a recorded bag through BagReplay: one registration per kernel variant, as
# runtime_pipeline_golden_* (tests/runtime/pipeline/CMakeLists.txt).
voxtrav_add_golden_test(replay_golden_test SOURCES replay_golden_test.cpp
                        LIBS voxtrav::replay voxtrav::bag_dds LABELS replay)

add_executable(replay_test_tool replay_test_tool.cpp)
target_link_libraries(replay_test_tool PRIVATE voxtrav::replay)
voxtrav_project_flags(replay_test_tool)

if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-replay AND
   TARGET voxtrav-risk-listener)
  add_test(NAME replay_bag
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay_bag_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav-replay> $<TARGET_FILE:replay_test_tool>
                   ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw ${VOXTRAV_NODE_MODULES}
                   ${PROJECT_SOURCE_DIR}/ddsidl/ros2/voxtrav_msgs/msg
                   ${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml 65
                   $<TARGET_FILE:voxtrav-risk-listener>)
  set_tests_properties(replay_bag PROPERTIES LABELS "replay;bag;two_process" TIMEOUT 60)
endif()
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-replay AND TARGET voxtrav)
  add_test(NAME replay_live
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/replay_live_test.sh $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-replay>
                   $<TARGET_FILE:replay_test_tool> ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw
                   ${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml 66)
  # The daemon fed by the simulator: never beside another daemon run (its sweep timeouts and
  # drop-free run assume the cores).
  set_tests_properties(replay_live PROPERTIES LABELS "replay;dds;two_process" TIMEOUT 60
                       RESOURCE_LOCK voxtrav_daemon_runs)
endif()

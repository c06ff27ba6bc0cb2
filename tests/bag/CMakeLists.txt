# Tests of bag/: the MCAP and .db3 readers and writers against each other and against crafted
# malformed files (bag_test); the project's MCAP output read and decoded by independent code
# (@mcap/core, Foxglove's ros2msg parser and CDR decoder: bag_foxglove_read); bags written by
# independent writers (@mcap/core's McapWriter, Python's sqlite3 with metadata.yaml) read by the
# project's reader (bag_independent_test); voxtrav-lidar-sim --record (bag_lidar_sim_record); and
# the libFuzzer targets of both readers. The npm packages come from tests/support/node, installed
# by scripts/setup-deps into build/node.
set(VOXTRAV_NODE_MODULES ${PROJECT_SOURCE_DIR}/build/node/node_modules)

voxtrav_add_test(bag_test SOURCES mcap_test.cpp db3_test.cpp definitions_test.cpp
                 LIBS voxtrav::bag voxtrav::bag_dds sqlite3 LABELS bag TIMEOUT 60)
target_compile_definitions(bag_test PRIVATE VOXTRAV_BAG_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

add_executable(bag_write_fixture write_fixture.cpp)
target_link_libraries(bag_write_fixture PRIVATE voxtrav::bag_dds)
voxtrav_project_flags(bag_write_fixture)
add_test(NAME bag_foxglove_read
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_read_test.sh $<TARGET_FILE:bag_write_fixture>
                 ${VOXTRAV_NODE_MODULES} ${PROJECT_SOURCE_DIR}/ddsidl/ros2/voxtrav_msgs/msg)
# two_process: the script runs the built writer and node (so not under scripts/test-arm-runtime's
# emulator).
set_tests_properties(bag_foxglove_read PROPERTIES LABELS "bag;two_process" TIMEOUT 60)

voxtrav_add_test(bag_independent_test SOURCES independent_test.cpp
                 LIBS voxtrav::bag voxtrav::ddsidl LABELS bag TIMEOUT 60)
target_compile_definitions(bag_independent_test PRIVATE
                           VOXTRAV_NODE_MODULES="${VOXTRAV_NODE_MODULES}"
                           VOXTRAV_BAG_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# DDS domain 88 (the simulator publishes while it records).
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim AND TARGET voxtrav-bag)
  add_test(NAME bag_lidar_sim_record
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lidar_sim_record_test.sh
                   $<TARGET_FILE:voxtrav-lidar-sim> $<TARGET_FILE:voxtrav-bag>
                   ${VOXTRAV_NODE_MODULES} 88)
  set_tests_properties(bag_lidar_sim_record PROPERTIES LABELS "bag;dds;two_process" TIMEOUT 60)
endif()

# Seeds (corpus/README.md): small MCAP files from the independent writer (zstd / lz4 / none,
# with and without summary, unchunked) and an empty one; small .db3 files in the Humble and Iron
# layouts.
voxtrav_add_fuzzer(fuzz_bag_mcap SOURCES fuzz_bag_mcap.cpp LIBS voxtrav::bag SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/mcap)
voxtrav_add_fuzzer(fuzz_bag_db3 SOURCES fuzz_bag_db3.cpp LIBS voxtrav::bag SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/db3)

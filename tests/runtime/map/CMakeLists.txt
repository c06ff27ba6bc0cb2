# Tests of runtime/src/map: voxel traversal, the brick store on its own, the integration phases'
# scan integration (against a reference, OctoMap and simulated scenarios),
# window extraction and, in octomap_test.cpp, OctoMap interop (voxtrav::octomap_interop, interop/; its validation and fuzzer
# are in tests/interop). Every gtest suite name starts with "Map". The tests have the label "map",
# except the long memory test, labelled "soak" (excluded from scripts/test; run it with ctest -L
# soak).
set(_octomap_data ${PROJECT_SOURCE_DIR}/data/octomap)

voxtrav_add_test(runtime_map_traversal_test SOURCES traversal_test.cpp
                 LIBS voxtrav::runtime LABELS map)
voxtrav_add_test(runtime_map_brick_store_test SOURCES brick_store_test.cpp
                 LIBS voxtrav::runtime LABELS map)
voxtrav_add_test(runtime_map_integration_test SOURCES integration_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline LABELS map)
voxtrav_add_test(runtime_map_octomap_test SOURCES octomap_test.cpp
                 LIBS voxtrav::octomap_interop voxtrav::sim_pipeline octomap LABELS map)
if(TARGET runtime_map_octomap_test)  # not defined without the simulator (VOXTRAV_BUILD_SIM=OFF)
  target_compile_definitions(runtime_map_octomap_test PRIVATE
                             VOXTRAV_OCTOMAP_DATA_DIR="${_octomap_data}")
endif()
voxtrav_add_test(runtime_map_scenario_test SOURCES scenario_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline LABELS map)
voxtrav_add_test(runtime_map_soak_test SOURCES soak_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline LABELS soak TIMEOUT 900)
voxtrav_add_test(runtime_map_window_test SOURCES window_test.cpp
                 LIBS voxtrav::runtime voxtrav::sim_pipeline LABELS map)

# Tests of sim_pipeline's labelling (src/labels): networks against the policy's self-test values,
# the MuJoCo trial runner on probe scenes, voxelization, start poses, the kinematic backend and
# label files (terrain generation is tested in ../terrain). Named sim_pipeline_labels_* so
# `ctest -R labels` selects them.
voxtrav_add_test(sim_pipeline_labels_nn_test SOURCES nn_test.cpp LIBS voxtrav::sim_pipeline
                 LABELS labels)
voxtrav_add_test(sim_pipeline_labels_mujoco_test SOURCES mujoco_test.cpp LIBS voxtrav::sim_pipeline
                 LABELS labels TIMEOUT 300)
# Outcome identity on a generated patch, bit for bit against golden/mujoco_patch_trials.txt.
voxtrav_add_test(sim_pipeline_labels_mujoco_golden_test SOURCES mujoco_golden_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels TIMEOUT 600)
target_compile_definitions(sim_pipeline_labels_mujoco_golden_test PRIVATE
  VOXTRAV_MUJOCO_GOLDEN="${CMAKE_CURRENT_SOURCE_DIR}/golden/mujoco_patch_trials.txt")
voxtrav_add_test(sim_pipeline_labels_voxelize_test SOURCES voxelize_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels)
voxtrav_add_test(sim_pipeline_labels_start_poses_test SOURCES start_poses_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels)
voxtrav_add_test(sim_pipeline_labels_kinematic_test SOURCES kinematic_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels)
voxtrav_add_test(sim_pipeline_labels_patch_test SOURCES labels_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels TIMEOUT 300)
if(TARGET voxtrav-sim)
  add_test(NAME sim_pipeline_labels_two_workers
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/two_workers_test.sh $<TARGET_FILE:voxtrav-sim>
                   ${CMAKE_CURRENT_BINARY_DIR}/two_workers)
  set_tests_properties(sim_pipeline_labels_two_workers PROPERTIES LABELS labels TIMEOUT 300)
  add_test(NAME sim_pipeline_labels_grid_cli
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/grid_cli_test.sh $<TARGET_FILE:voxtrav-sim>
                   ${CMAKE_CURRENT_BINARY_DIR}/grid_cli ${PROJECT_SOURCE_DIR}/data/octomap/geb079.bt)
  set_tests_properties(sim_pipeline_labels_grid_cli PROPERTIES LABELS labels TIMEOUT 300)
  add_test(NAME sim_pipeline_labels_cli_help COMMAND $<TARGET_FILE:voxtrav-sim> label --help)
  set_tests_properties(sim_pipeline_labels_cli_help PROPERTIES LABELS labels
                       PASS_REGULAR_EXPRESSION "--shard")
endif()
voxtrav_add_test(sim_pipeline_labels_calibration_test SOURCES calibration_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels TIMEOUT 300)
# The grid-labelling test reads the label files' layout with the HDF5 C API.
find_package(HDF5 REQUIRED COMPONENTS C)
voxtrav_add_test(sim_pipeline_labels_grid_test SOURCES grid_labels_test.cpp
                 LIBS voxtrav::sim_pipeline ${HDF5_C_LIBRARIES} LABELS labels TIMEOUT 300)
target_include_directories(sim_pipeline_labels_grid_test SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})

# libFuzzer target for the OctoMap .bt reader (built with -DVOXTRAV_FUZZ=ON; scripts/test finds
# every fuzz_* target; the scene reader's is in ../terrain). Seeds in corpus/.
voxtrav_add_fuzzer(fuzz_octomap_reader SOURCES fuzz_octomap_reader.cpp LIBS voxtrav::sim_pipeline
                   SECONDS 20 CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/octomap_reader)

# Tests of sim_pipeline's labelling (src/labels): networks against the policy's self-test values,
# the MuJoCo trial runner on probe scenes, terrain generation, voxelization, start poses, the
# kinematic backend and label files. Named sim_pipeline_labels_* so `ctest -R labels` selects them.
voxtrav_add_test(sim_pipeline_labels_nn_test SOURCES nn_test.cpp LIBS voxtrav::sim_pipeline
                 LABELS labels)
voxtrav_add_test(sim_pipeline_labels_mujoco_test SOURCES mujoco_test.cpp LIBS voxtrav::sim_pipeline
                 LABELS labels TIMEOUT 300)
voxtrav_add_test(sim_pipeline_labels_terrain_test SOURCES terrain_test.cpp voxelize_test.cpp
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
  add_test(NAME sim_pipeline_labels_cli_help COMMAND $<TARGET_FILE:voxtrav-sim> label --help)
  set_tests_properties(sim_pipeline_labels_cli_help PROPERTIES LABELS labels
                       PASS_REGULAR_EXPRESSION "--shard")
endif()
voxtrav_add_test(sim_pipeline_labels_calibration_test SOURCES calibration_test.cpp
                 LIBS voxtrav::sim_pipeline LABELS labels TIMEOUT 300)

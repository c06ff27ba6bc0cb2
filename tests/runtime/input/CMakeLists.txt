# Tests of runtime/src/input: PointCloud2 decoding, the pose buffer and the pose message decoders,
# the TF transform buffer and the TFMessage decoder.
voxtrav_add_test(runtime_input_cloud_decoder_test SOURCES cloud_decoder_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_input_pose_test SOURCES pose_buffer_test.cpp pose_decoders_test.cpp
                 LIBS voxtrav::runtime)

voxtrav_add_test(runtime_input_transform_buffer_test SOURCES transform_buffer_test.cpp
                 LIBS voxtrav::runtime)
# fuzz_tf_decoder: CDR bytes -> SafePubSubType<TFMessage> -> DecodeTf into a tiny TransformBuffer,
# as /tf_static and as /tf with the pose feed (the daemon's TF intake end to end).
voxtrav_add_fuzzer(fuzz_tf_decoder SOURCES fuzz_tf_decoder.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/tf_decoder)

voxtrav_add_fuzzer(fuzz_cloud_decoder SOURCES fuzz_cloud_decoder.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/cloud_decoder)

# input/urdf_collision.hpp: the URDF <collision> reader and its size convention (urdfdom parses the
# test's URDF text).
voxtrav_add_test(runtime_input_urdf_collision_test SOURCES urdf_collision_test.cpp
                 LIBS voxtrav::runtime urdfdom::urdfdom_model)

# input/robot_model.hpp: RobotModel on the fixture data/test_robot.urdf and the ANYmal C URDF, and
# the SelfFilter geometry, allocation and cost.
voxtrav_add_test(runtime_input_robot_model_test SOURCES robot_model_test.cpp LIBS voxtrav::runtime)
target_compile_definitions(runtime_input_robot_model_test PRIVATE
  VOXTRAV_TEST_ROBOT_URDF="${CMAKE_CURRENT_SOURCE_DIR}/data/test_robot.urdf"
  VOXTRAV_ANYMAL_URDF="${PROJECT_SOURCE_DIR}/sim_pipeline/assets/anymal_c/anymal_c.urdf")
voxtrav_add_fuzzer(fuzz_robot_model SOURCES fuzz_robot_model.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/robot_model
                   LSAN_SUPPRESSIONS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_robot_model.lsan.supp)

# The moving self filter: KinematicTree forward kinematics on data/test_leg.urdf (poses computed by
# hand), the JointStateBuffer and the MovingSelfFilter.
voxtrav_add_test(runtime_input_joint_model_test SOURCES joint_model_test.cpp LIBS voxtrav::runtime)
target_compile_definitions(runtime_input_joint_model_test PRIVATE
  VOXTRAV_TEST_LEG_URDF="${CMAKE_CURRENT_SOURCE_DIR}/data/test_leg.urdf")
# fuzz_joint_state: CDR bytes -> SafePubSubType<JointState> -> JointStateBuffer::Insert and queries.
voxtrav_add_fuzzer(fuzz_joint_state SOURCES fuzz_joint_state.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/joint_state)

# Scan assembly (input/scan_assembly.hpp) on synthetic sweeps (tests/runtime/pipeline's
# synthetic_sweep.hpp, shared with the pipeline, golden and replay tests): deskew and
# merging; with the TF tree: /tf_static extrinsics (bit for bit the YAML ones), clouds in odom, a
# base alias, a mount, a moving link or map, unknown frames dropped and counted; with the robot
# URDF: extrinsics from URDF links and the self filter (trunk hits removed and counted, ground
# kept, no allocation with the filter active).
voxtrav_add_test(runtime_input_scan_assembly_test SOURCES scan_assembly_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_input_scan_assembly_tf_test SOURCES scan_assembly_tf_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_input_scan_assembly_self_filter_test SOURCES scan_assembly_self_filter_test.cpp
                 LIBS voxtrav::runtime)
foreach(_t scan_assembly scan_assembly_tf scan_assembly_self_filter)
  target_include_directories(runtime_input_${_t}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime/pipeline)
endforeach()

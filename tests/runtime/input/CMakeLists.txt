# Tests of runtime/src/input: PointCloud2 decoding, the pose buffer and the pose message decoders.
voxtrav_add_test(runtime_input_cloud_decoder_test SOURCES cloud_decoder_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_input_pose_test SOURCES pose_buffer_test.cpp pose_decoders_test.cpp
                 LIBS voxtrav::runtime)

voxtrav_add_fuzzer(fuzz_cloud_decoder SOURCES fuzz_cloud_decoder.cpp LIBS voxtrav::runtime SECONDS 20
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/cloud_decoder)

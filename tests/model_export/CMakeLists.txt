# Tests of model_export/: calibration and post-training quantization of fp32 networks. The small
# models and inputs are the network tests' (tests/runtime/network/network_testing.hpp).
voxtrav_add_test(model_export_quantize_test SOURCES quantize_test.cpp LIBS voxtrav::model_export)
target_include_directories(model_export_quantize_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime/network)

# Tests of weights_format: C++ round trips and the corrupt-file matrix, the libFuzzer target for the
# reader, and the Python reader/writer against the C++ one in both directions.
voxtrav_add_test(weights_format_model_file_test SOURCES model_file_test.cpp
                 LIBS voxtrav::weights_format ${XXHASH_LIBRARY})
target_include_directories(weights_format_model_file_test PRIVATE ${XXHASH_INCLUDE_DIR})

voxtrav_add_fuzzer(fuzz_model_file SOURCES fuzz_model_file.cpp LIBS voxtrav::weights_format
                   SECONDS 20 CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/model_file)

if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-model)
  add_test(NAME weights_format_python_interop
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_voxtrav_weights.py)
  set_tests_properties(weights_format_python_interop PROPERTIES
    ENVIRONMENT "VOXTRAV_MODEL_TOOL=$<TARGET_FILE:voxtrav-model>;PYTHONPATH=${PROJECT_SOURCE_DIR}/weights_format/python"
    TIMEOUT 300 LABELS python)
endif()

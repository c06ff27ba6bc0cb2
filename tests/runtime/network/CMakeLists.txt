# Tests of runtime/src/network: the executor against a slow dense reference, int8 runs,
# determinism, budgets and allocation-free Run.
voxtrav_add_test(runtime_network_test SOURCES network_test.cpp LIBS voxtrav::runtime)
target_compile_definitions(runtime_network_test PRIVATE
  VOXTRAV_PY_MODEL_DIR="${PROJECT_SOURCE_DIR}/tests/weights_format/corpus/model_file")

# Tests of runtime/src/postprocess (temporal fusion, island removal, the Postprocessor that runs
# them): exact filter arithmetic, connectivity, bounds, overflow, allocation-free Apply.
voxtrav_add_test(runtime_postprocess_test SOURCES postprocess_test.cpp LIBS voxtrav::runtime)

# Tests of runtime/src/postprocess (temporal fusion, island removal) and of the risk writers
# (runtime/src/pipeline/risk_output.cpp): exact filter arithmetic, connectivity, bounds, overflow,
# message layouts, and allocation-free Apply / Write.
voxtrav_add_test(runtime_postprocess_test SOURCES postprocess_test.cpp LIBS voxtrav::runtime)

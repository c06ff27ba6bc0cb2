# Tests of runtime/src/network: the executor against a slow dense reference, int8 runs,
# determinism, budgets and allocation-free Run.
voxtrav_add_test(runtime_network_test SOURCES network_test.cpp LIBS voxtrav::runtime)

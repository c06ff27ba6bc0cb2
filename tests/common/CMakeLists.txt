voxtrav_add_test(common_status_test SOURCES status_test.cpp LIBS voxtrav::common)
voxtrav_add_test(common_arena_test SOURCES arena_test.cpp LIBS voxtrav::common)

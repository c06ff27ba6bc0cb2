voxtrav_add_test(ddsidl_wire_test SOURCES wire_test.cpp roundtrip_test.cpp LIBS voxtrav::ddsidl)

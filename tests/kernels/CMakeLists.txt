# Tests of kernels/: coordinate index and rulebooks vs brute force, the int8 scheme, every compiled
# kernel variant against the scalar reference (int8 bit-exact, fp32 within 1e-5), dispatch.
# The same file is used by the aarch64 cross build (kernels/cross, scripts/test-arm-kernels).
voxtrav_add_test(kernels_rulebook_test SOURCES rulebook_test.cpp LIBS voxtrav::kernels LABELS kernels)
voxtrav_add_test(kernels_quant_test SOURCES quant_test.cpp LIBS voxtrav::kernels LABELS kernels)
voxtrav_add_test(kernels_sparse_conv_test SOURCES sparse_conv_test.cpp LIBS voxtrav::kernels LABELS kernels)
voxtrav_add_test(kernels_dispatch_test SOURCES dispatch_test.cpp LIBS voxtrav::kernels LABELS kernels)
# The ray-walk test builds its chains with the map's header-only SegmentWalker.
voxtrav_add_test(kernels_ray_walk_test SOURCES ray_walk_test.cpp LIBS voxtrav::kernels LABELS kernels)
target_include_directories(kernels_ray_walk_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../../runtime/include)

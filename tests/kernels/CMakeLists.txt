# Tests of kernels/, one folder per source family as in kernels/src: coordinate index and rulebooks
# vs brute force, the int8 scheme, every compiled kernel variant against the scalar reference (int8
# bit-exact, fp32 within 1e-5), dispatch.
# The same file is used by the aarch64 cross build (kernels/cross, scripts/test-arm-kernels).
foreach(_t coords rulebook quant sparse_conv ray_walk)
  voxtrav_add_test(kernels_${_t}_test SOURCES ${_t}/${_t}_test.cpp LIBS voxtrav::kernels LABELS kernels)
  target_include_directories(kernels_${_t}_test PRIVATE ${CMAKE_CURRENT_LIST_DIR})
endforeach()
voxtrav_add_test(kernels_dispatch_test SOURCES dispatch_test.cpp LIBS voxtrav::kernels LABELS kernels)
# The ray-walk test builds its chains with the map's header-only SegmentWalker.
target_include_directories(kernels_ray_walk_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../../runtime/include)

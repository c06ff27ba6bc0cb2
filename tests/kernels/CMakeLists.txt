# Tests of kernels/, one folder per source family as in kernels/src: coordinate index and rulebooks
# vs brute force, the int8 scheme, every compiled kernel variant against the scalar reference (int8
# bit-exact, fp32 within 1e-5; fp32 activations bit-exact, and the scalar one within its stated
# ulp bounds), dispatch.
# The same file is used by the aarch64 cross build (kernels/cross, scripts/test-arm-kernels).
foreach(_t coords rulebook quant sparse_conv ray_walk activation)
  voxtrav_add_test(kernels_${_t}_test SOURCES ${_t}/${_t}_test.cpp LIBS voxtrav::kernels LABELS kernels)
  target_include_directories(kernels_${_t}_test PRIVATE ${CMAKE_CURRENT_LIST_DIR})
endforeach()
voxtrav_add_test(kernels_dispatch_test SOURCES dispatch_test.cpp LIBS voxtrav::kernels LABELS kernels)
voxtrav_add_test(kernels_worker_pool_test SOURCES worker_pool_test.cpp LIBS voxtrav::kernels LABELS kernels)
voxtrav_add_test(kernels_work_parts_test SOURCES work_parts_test.cpp LIBS voxtrav::kernels LABELS kernels)
# The ray-walk test builds its chains with the map's header-only SegmentWalker.
target_include_directories(kernels_ray_walk_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}/../../runtime/include)

# kernels_registry_test: a throwaway variant, added by the one registry line below to a copy of the
# kernels built for this test only (its code: ray_walk/walk_throwaway.cpp). Checks that a new
# variant is one file plus one line: named, preferred, forced, dispatched, and equal to the
# reference in the same comparison the ray-walk test runs on every variant.
get_target_property(_registry voxtrav_kernels VOXTRAV_KERNEL_REGISTRY)
add_library(kernels_throwaway STATIC)
voxtrav_project_flags(kernels_throwaway)
voxtrav_add_kernels(kernels_throwaway ${_registry}
  "ray_walk throwaway any - ${CMAKE_CURRENT_LIST_DIR}/ray_walk/walk_throwaway.cpp -")
voxtrav_add_test(kernels_registry_test SOURCES registry_test.cpp LIBS kernels_throwaway LABELS kernels)
target_include_directories(kernels_registry_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}
                           ${CMAKE_CURRENT_LIST_DIR}/../../runtime/include)

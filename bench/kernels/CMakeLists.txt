# bench_kernels: sparse convolution kernels (every kernel x compiled variant, int8 and fp32) on the
# paper network's layer shapes for a synthetic 12k-voxel frame, plus rulebook construction.
voxtrav_add_bench(kernels SOURCES kernels_bench.cpp LIBS voxtrav::kernels)
# bench_ray_walk: the map's ray-walk kernels on one synthetic LiDAR sweep, every variant beside the
# scalar reference. Chains come from the map's header-only SegmentWalker.
voxtrav_add_bench(ray_walk SOURCES ray_walk_bench.cpp LIBS voxtrav::kernels)
target_include_directories(bench_ray_walk PRIVATE ${PROJECT_SOURCE_DIR}/runtime/include)

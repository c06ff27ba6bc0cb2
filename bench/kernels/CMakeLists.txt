# bench_kernels: sparse convolution kernels (every kernel x compiled variant, int8 and fp32) on the
# paper network's layer shapes for a synthetic 12k-voxel frame, plus rulebook construction.
voxtrav_add_bench(kernels SOURCES kernels_bench.cpp LIBS voxtrav::kernels)

# map_vs_octomap: voxtrav's occupancy map against OctoMap's insertPointCloud on the same frames.
voxtrav_add_bench(map_vs_octomap SOURCES map_vs_octomap.cpp
                  LIBS voxtrav::runtime voxtrav::sim_pipeline octomap CLI11::CLI11)

add_subdirectory(map)
voxtrav_add_bench(network SOURCES network.cpp LIBS voxtrav::runtime CLI11::CLI11 octomap)
target_compile_definitions(bench_network PRIVATE VOXTRAV_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
voxtrav_add_bench(e2e_latency SOURCES e2e_latency.cpp LIBS voxtrav::runtime voxtrav::sim_pipeline CLI11::CLI11)

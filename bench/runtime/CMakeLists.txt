voxtrav_add_bench(dds_latency SOURCES dds_latency.cpp LIBS voxtrav::runtime CLI11::CLI11)

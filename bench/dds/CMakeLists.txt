# The wire layer against plain Fast DDS (the same payloads and QoS, no voxtrav adapter), same run.
voxtrav_add_bench(dds_latency SOURCES dds_latency.cpp LIBS voxtrav::dds CLI11::CLI11)

# lidar_sim: LiDAR simulator throughput on the demo scene (1 and 2 threads) with the brute-force
# ray cast as the baseline in the same run. A small std::chrono harness printing one JSON line per
# case (it needs no Google Benchmark).
voxtrav_add_bench(lidar_sim SOURCES lidar_sim.cpp LIBS voxtrav::sim_pipeline)

# sim_throughput: traversal trials per second for each evaluator backend (kinematic, mujoco) on 1
# and 2 threads, start-pose placement rate, voxelization time per 32 m patch, and the projected
# time to label one patch at the paper's density. One JSON line per case (std::chrono harness).
voxtrav_add_bench(sim_throughput SOURCES sim_throughput.cpp LIBS voxtrav::sim_pipeline Threads::Threads)

# replay: voxtrav-replay's offline throughput (sweeps per second at --rate 0, one core and two) on
# a bag it records with voxtrav-lidar-sim (built with it).
voxtrav_add_bench(replay SOURCES replay_bench.cpp LIBS voxtrav::replay CLI11::CLI11)
target_compile_definitions(bench_replay PRIVATE
  VOXTRAV_LIDAR_SIM="$<TARGET_FILE:voxtrav-lidar-sim>"
  VOXTRAV_SHIPPED_MODEL="${PROJECT_SOURCE_DIR}/models/voxtrav.vxw"
  VOXTRAV_SHIPPED_CONFIG="${PROJECT_SOURCE_DIR}/runtime/config/voxtrav.yaml")
add_dependencies(bench_replay voxtrav-lidar-sim)

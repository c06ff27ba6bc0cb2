# Benchmarks. Each prints one JSON line per case (keys documented in bench/RESULTS.md) and, where a
# baseline exists, measures it side by side in the same run. Run one with `scripts/bench NAME`.
find_package(benchmark REQUIRED)

# voxtrav_add_bench(<name> SOURCES ... LIBS ...): executable bench_<name>.
function(voxtrav_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(bench_${name} ${B_SOURCES})
  target_link_libraries(bench_${name} PRIVATE ${B_LIBS})
  voxtrav_project_flags(bench_${name})
endfunction()

add_subdirectory(dds)
add_subdirectory(runtime)
add_subdirectory(sim_pipeline)
add_subdirectory(kernels)
add_subdirectory(planner)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-lidar-sim)
  add_subdirectory(replay)
endif()

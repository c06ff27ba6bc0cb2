# bench_planner: Dijkstra planning time on window-sized risk maps (planner_bench.cpp).
voxtrav_add_bench(planner SOURCES planner_bench.cpp LIBS voxtrav::planner)

# Tests of planner/: Dijkstra on synthetic risk maps (corridor, wall detour, the lambda at which two
# routes swap, errors, start below the base), no allocation in Run, and the nav_msgs/Path filler.
voxtrav_add_test(planner_test SOURCES planner_test.cpp LIBS voxtrav::planner)

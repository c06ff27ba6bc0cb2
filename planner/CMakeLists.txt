# planner: Dijkstra paths over the traversable voxels of a decoded risk map (voxtrav::client).
#   planner.hpp       Load / Plan / Run planner (allocation-free Run), start and goal selection
#   path_message.hpp  the path as nav_msgs/msg/Path
#   tools/voxtrav_plan.cpp  voxtrav-plan: risk map + goals over DDS in, nav_msgs/Path out
voxtrav_library(planner src/planner.cpp src/path_message.cpp)
target_link_libraries(voxtrav_planner PUBLIC voxtrav::client voxtrav::common voxtrav::ddsidl
                                             Eigen3::Eigen)

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-plan SOURCES tools/voxtrav_plan.cpp
               LIBS voxtrav::planner voxtrav::client CLI11::CLI11 spdlog::spdlog)
endif()

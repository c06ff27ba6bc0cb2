# sim_pipeline: the offline side. Scenes and ray casting, the LiDAR simulator (and later terrain
# generation, labelling and training support).
file(GLOB _sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
                                         ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
voxtrav_library(sim_pipeline ${_sim_sources})
target_link_libraries(voxtrav_sim_pipeline PUBLIC voxtrav::common voxtrav::ddsidl Eigen3::Eigen
                                                  Threads::Threads
                                           PRIVATE assimp::assimp)

if(VOXTRAV_BUILD_TOOLS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tools/voxtrav_lidar_sim.cpp)
  voxtrav_tool(voxtrav-lidar-sim SOURCES tools/voxtrav_lidar_sim.cpp
               LIBS voxtrav::sim_pipeline voxtrav::runtime CLI11::CLI11)
endif()

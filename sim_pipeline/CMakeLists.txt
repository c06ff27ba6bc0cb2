# sim_pipeline: the offline side. Folders under src/ (headers under include/voxtrav/sim/ alike)
# follow its flow:
#   src/          scenes and ray casting (scene, heightfield ground, meshes), shared by all below;
#   src/terrain   terrain generation (`voxtrav-sim terrain`) and the scene file;
#   src/lidar     the LiDAR simulator, its trajectory, the demo scene and generated-terrain walk,
#                 PointCloud2 packing and the DDS publisher (lidar/publish.hpp, on voxtrav::dds):
#                 the test and demo harness behind voxtrav-lidar-sim;
#   src/inputs    sensor-realistic training inputs (the simulator into the runtime's map);
#   src/labels    voxelization, start poses and labelling (kinematic and MuJoCo);
# then the Python bindings the training (python/) uses. The glob takes src/*.cpp and
# src/<folder>/*.cpp: sources sit at most one folder deep.
file(GLOB _sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
                                         ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
voxtrav_library(sim_pipeline ${_sim_sources})
# The OctoMap .bt reader (src/labels/voxelize.cpp) walks the tree with voxtrav::octomap_format
# (interop/, no liboctomap), the validator that the runtime map's importer uses too.
# src/inputs (sensor-realistic training inputs) integrates into the runtime's own map.
target_link_libraries(voxtrav_sim_pipeline PUBLIC voxtrav::common voxtrav::ddsidl voxtrav::dds
                                                  voxtrav::codecs voxtrav::runtime Eigen3::Eigen
                                                  Threads::Threads
                                           PRIVATE voxtrav::octomap_format assimp::assimp)

# Labelling (src/labels): MuJoCo 2.2.2 for the physics backend, urdfdom for the robot's collision
# bodies, HDF5 (C API) for the label files. Assets copied from ../shared live in assets/.
find_package(mujoco REQUIRED)
# Debian 12's mujoco config lists /usr/include/libqhull_r/ (from libqhull-dev, which libmujoco-dev
# does not depend on) in its include path; MuJoCo's public headers do not need it, so drop it when absent.
get_target_property(_mujoco_inc mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
foreach(_dir IN LISTS _mujoco_inc)
  if(NOT EXISTS "${_dir}")
    list(REMOVE_ITEM _mujoco_inc "${_dir}")
  endif()
endforeach()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_mujoco_inc}")
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(voxtrav_sim_pipeline PRIVATE mujoco::mujoco urdfdom::urdfdom_model
                                                   ${HDF5_C_LIBRARIES})
target_include_directories(voxtrav_sim_pipeline SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(voxtrav_sim_pipeline PRIVATE
  VOXTRAV_SIM_ASSET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets")

if(VOXTRAV_BUILD_TOOLS)
  # --record writes MCAP bags through voxtrav::bag_dds (bag/).
  voxtrav_tool(voxtrav-lidar-sim SOURCES tools/voxtrav_lidar_sim.cpp
               LIBS voxtrav::sim_pipeline voxtrav::runtime voxtrav::bag_dds CLI11::CLI11)
  voxtrav_tool(voxtrav-sim SOURCES tools/voxtrav_sim.cpp LIBS voxtrav::sim_pipeline CLI11::CLI11)
endif()
add_subdirectory(bindings)

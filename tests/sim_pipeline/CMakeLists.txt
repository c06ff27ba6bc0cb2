# Tests of sim_pipeline: ray casting (analytic primitives, heightfield, meshes, the BVH against
# brute force), the demo scene and trajectory, the LiDAR simulator and PointCloud2 packing (decoded
# back with the runtime's CloudDecoder); terrain generation in terrain/. Test suites are named
# sim_pipeline_* so that `ctest -R sim_pipeline` selects exactly these.
voxtrav_add_test(sim_pipeline_scene_test SOURCES scene_test.cpp LIBS voxtrav::sim_pipeline)
voxtrav_add_test(sim_pipeline_demo_test SOURCES demo_test.cpp LIBS voxtrav::sim_pipeline)
# voxtrav-lidar-sim --terrain: the generated terrain walk (determinism, cleared corridor, base at
# the standing height above the ground) and the trajectory's ground smoothing.
voxtrav_add_test(sim_pipeline_terrain_walk_test SOURCES terrain_walk_test.cpp
                 LIBS voxtrav::sim_pipeline)
voxtrav_add_test(sim_pipeline_lidar_test SOURCES lidar_test.cpp pointcloud2_test.cpp
                 LIBS voxtrav::sim_pipeline voxtrav::runtime)
add_subdirectory(terrain)
add_subdirectory(inputs)
add_subdirectory(labels)
add_subdirectory(train)
add_subdirectory(python_packages)

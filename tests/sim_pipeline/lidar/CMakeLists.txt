# sim_pipeline/src/lidar: the LiDAR simulator and what drives it, the demo scene and trajectory
# (demo_test), the sweeps and their PointCloud2 packing (decoded back with the runtime's
# CloudDecoder), and the generated terrain walk of voxtrav-lidar-sim --terrain.
voxtrav_add_test(sim_pipeline_demo_test SOURCES demo_test.cpp LIBS voxtrav::sim_pipeline)
# voxtrav-lidar-sim --terrain: the generated terrain walk (determinism, cleared corridor, base at
# the standing height above the ground) and the trajectory's ground smoothing.
voxtrav_add_test(sim_pipeline_terrain_walk_test SOURCES terrain_walk_test.cpp
                 LIBS voxtrav::sim_pipeline)
voxtrav_add_test(sim_pipeline_lidar_test SOURCES lidar_test.cpp pointcloud2_test.cpp
                 LIBS voxtrav::sim_pipeline voxtrav::runtime)

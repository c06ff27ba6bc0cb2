# Tests of sim_pipeline, one folder per stage of its flow (as under sim_pipeline/src): here the
# shared ray casting (analytic primitives, heightfield, meshes, the BVH against brute force); then
# terrain/ (generation and the scene file), lidar/ (the demo scene, trajectory, LiDAR simulator,
# PointCloud2 packing and the terrain walk), inputs/ (sensor-realistic training inputs), labels/
# (labelling), train/ and python_packages/ (the Python side). Test suites are named sim_pipeline_*
# so that `ctest -R sim_pipeline` selects exactly these.
voxtrav_add_test(sim_pipeline_scene_test SOURCES scene_test.cpp LIBS voxtrav::sim_pipeline)
add_subdirectory(terrain)
add_subdirectory(lidar)
add_subdirectory(inputs)
add_subdirectory(labels)
add_subdirectory(train)
add_subdirectory(python_packages)

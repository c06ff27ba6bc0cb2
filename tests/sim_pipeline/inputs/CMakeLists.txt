# sim_pipeline/src/inputs: sensor-realistic training inputs (the LiDAR simulator into the runtime's
# map, cut by its window extractor).
voxtrav_add_test(sim_pipeline_inputs_lidar_window_test SOURCES lidar_window_test.cpp
                 LIBS voxtrav::sim_pipeline)

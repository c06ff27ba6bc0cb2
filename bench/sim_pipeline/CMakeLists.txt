# Benches of sim_pipeline, one folder per stage of its flow (as under sim_pipeline/src): lidar/ (the
# LiDAR simulator) and labels/ (labelling).
add_subdirectory(lidar)
add_subdirectory(labels)

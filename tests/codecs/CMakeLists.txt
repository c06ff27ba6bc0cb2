# Tests of codecs/, one per message family. PointCloud2: the view and field tables (the shared
# pieces of every cloud codec).
voxtrav_add_test(codecs_pointcloud2_test SOURCES pointcloud2_test.cpp LIBS voxtrav::codecs)
# The native RiskMap: quantization, encoder steps, validation of malformed messages.
voxtrav_add_test(codecs_risk_map_test SOURCES risk_map_test.cpp LIBS voxtrav::codecs)
# Stamps and pose messages (Odometry, PoseStamped, TransformStamped) both ways.
voxtrav_add_test(codecs_pose_test SOURCES pose_test.cpp LIBS voxtrav::codecs)

# codecs/: the PointCloud2 view and field tables (the shared pieces of every cloud codec).
voxtrav_add_test(codecs_pointcloud2_test SOURCES pointcloud2_test.cpp LIBS voxtrav::codecs)

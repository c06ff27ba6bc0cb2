# codecs: the wire formats' shared pieces, beside the wire layer (common and ddsidl only).
#   pointcloud2.hpp  PointField datatypes, the borrowed CloudView every PointCloud2 decoder reads
#                    (runtime input, client risk cloud), field tables for the encoders (runtime
#                    risk cloud, simulator XYZIRT)
voxtrav_library(codecs src/pointcloud2.cpp)
target_link_libraries(voxtrav_codecs PUBLIC voxtrav::common voxtrav::ddsidl)

# codecs: the wire formats' shared pieces, beside the wire layer (common and ddsidl only).
#   pointcloud2.hpp  PointField datatypes, the borrowed CloudView every PointCloud2 decoder reads
#                    (runtime input, client risk cloud), field tables for the encoders (runtime
#                    risk cloud, simulator XYZIRT)
#   risk_map.hpp     voxtrav_msgs/RiskMap: bounds, risk quantization, the encoder's steps (runtime
#                    risk encoder) and the decoder's validation (client risk map)
#   stamp.hpp        builtin_interfaces/Time from nanoseconds (the encoders' stamps)
voxtrav_library(codecs src/pointcloud2.cpp src/risk_map.cpp)
target_link_libraries(voxtrav_codecs PUBLIC voxtrav::common voxtrav::ddsidl)

# codecs: the wire formats' shared pieces, beside the wire layer (common and ddsidl only).
#   pointcloud2.hpp  PointField datatypes, the borrowed CloudView every PointCloud2 decoder reads
#                    (runtime input, client risk cloud), field tables for the encoders (runtime
#                    risk cloud, simulator XYZIRT)
#   risk_map.hpp     voxtrav_msgs/RiskMap: bounds, risk quantization, the encoder's steps (runtime
#                    risk encoder) and the decoder's validation (client risk map)
#   stamp.hpp        builtin_interfaces/Time <-> nanoseconds (every decoder's and encoder's stamps)
#   pose.hpp         Odometry, PoseStamped and TF transforms: decoded for the runtime's pose and TF
#                    buffers, encoded by the simulator's publisher
voxtrav_library(codecs src/pointcloud2.cpp src/pose.cpp src/risk_map.cpp src/stamp.cpp)
target_link_libraries(voxtrav_codecs PUBLIC voxtrav::common voxtrav::ddsidl Eigen3::Eigen)

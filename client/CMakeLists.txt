# client: what planners and other subscribers need to consume voxtrav's risk maps.
#   risk_map.hpp             the decoded RiskMap value, decoding from the risk PointCloud2 and from
#                            voxtrav_msgs/RiskMap (validated, allocation-free into a planned map),
#                            traversability queries and the voxel-index lookup
#   risk_map_io.hpp          the CSV snapshot format (voxtrav-risk-listener --save)
#   risk_map_subscriber.hpp  a thin DDS subscription that hands the newest decoded map to the
#                            caller's thread (the only part that needs the wire layer, voxtrav::dds)
#   examples/risk_listener.cpp  the voxtrav-risk-listener tool (DDS, or a recorded bag with --bag)
# Decoding (src/risk_map*.cpp) includes only common, ddsidl, codecs and Eigen; voxtrav::dds is linked for
# the subscriber's Participant / Subscriber. No voxtrav::runtime, kernels, MuJoCo, assimp or
# OctoMap: an installed client is found with find_package(voxtrav COMPONENTS client)
# (tests/packaging).
voxtrav_library(client src/risk_map.cpp src/risk_map_io.cpp src/risk_map_subscriber.cpp)
target_link_libraries(voxtrav_client PUBLIC voxtrav::common voxtrav::ddsidl voxtrav::dds
                                            voxtrav::codecs Eigen3::Eigen)

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-risk-listener SOURCES examples/risk_listener.cpp
               LIBS voxtrav::client voxtrav::bag CLI11::CLI11 spdlog::spdlog)
endif()

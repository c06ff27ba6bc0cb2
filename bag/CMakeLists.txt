# bag: ROS 2 bags off and on the robot. Two targets:
#   voxtrav::bag      readers of both rosbag2 storage formats (MCAP, the project's own
#                     implementation; SQLite .db3 through libsqlite3), the rosbag2 directory
#                     layout (metadata.yaml), the MCAP writer (zstd / lz4 / none) with the built-in
#                     ROS 2 message definitions, and a .db3 writer for tests. Depends on
#                     voxtrav::common only (plus libsqlite3, libzstd, liblz4, yaml-cpp, linked by
#                     name so the static library's users need no extra find_package).
#   voxtrav::bag_dds  header-only: records Fast DDS generated messages (voxtrav::ddsidl) as CDR
#                     into an MCAP channel (voxtrav/bag/dds_record.hpp).
# Tool: voxtrav-bag (info / check of a bag).
find_package(yaml-cpp REQUIRED)
voxtrav_library(bag src/bag_reader.cpp src/codec.cpp src/db3.cpp src/mcap_reader.cpp
                    src/mcap_writer.cpp src/ros2_definitions.cpp)
target_link_libraries(voxtrav_bag PUBLIC voxtrav::common PRIVATE yaml-cpp sqlite3 zstd lz4)

voxtrav_library(bag_dds INTERFACE)
target_link_libraries(voxtrav_bag_dds INTERFACE voxtrav::bag voxtrav::ddsidl)

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-bag SOURCES tools/voxtrav_bag.cpp LIBS voxtrav::bag CLI11::CLI11)
endif()

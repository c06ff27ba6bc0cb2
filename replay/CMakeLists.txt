# replay: ROS 2 bags through the daemon's pipeline on message time, off the robot or on it.
#   voxtrav::replay   BagReplay (include/voxtrav/replay/bag_replay.hpp): a bag read by voxtrav::bag,
#                     its topics routed by the daemon's configuration, every message offered to
#                     the runtime's message-time driver (voxtrav::runtime, pipeline/replay_driver.hpp)
#                     and the risk maps and diagnostics written to MCAP (voxtrav::bag_dds).
# Tool: voxtrav-replay. The daemon (runtime/tools/voxtrav.cpp) links neither this nor voxtrav::bag.
voxtrav_library(replay src/bag_replay.cpp)
target_link_libraries(voxtrav_replay PUBLIC voxtrav::runtime voxtrav::bag voxtrav::bag_dds)

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-replay SOURCES tools/voxtrav_replay.cpp LIBS voxtrav::replay CLI11::CLI11)
  target_compile_definitions(voxtrav-replay PRIVATE
    VOXTRAV_BUILD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/runtime/config"
    VOXTRAV_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/voxtrav")
endif()

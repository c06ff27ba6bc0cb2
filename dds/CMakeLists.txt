# dds: the wire layer, a thin adapter over Fast DDS shared by the daemon, the client and planner,
# the simulator's publisher and the benches.
#   participant.hpp  the process's DomainParticipant from the XML profile (config/dds_profile.xml,
#                    installed to share/voxtrav/)
#   qos.hpp          QoS per endpoint family as pure functions: compiled-in defaults, profile names
#   publisher.hpp, subscriber.hpp  typed writers; WaitSet readers that take samples off Fast DDS's
#                    threads into the preallocated slots of a wait-free SlotRing (slot_ring.hpp)
#   safe_type.hpp    SafePubSubType: undecodable samples dropped and counted, never fatal
#   service.hpp      ROS 2 services (std_srvs/Trigger) on rq/ and rr/ topics
#   topic_names.hpp  ROS 2 topic names to DDS names
# Depends on common and ddsidl only (client/ and planner/ build on it without voxtrav::runtime).
voxtrav_library(dds src/participant.cpp src/qos.cpp src/safe_type.cpp src/service.cpp
                 src/topic_names.cpp)
target_link_libraries(voxtrav_dds PUBLIC voxtrav::common voxtrav::ddsidl fastrtps fastcdr
                                         spdlog::spdlog Threads::Threads)
# The shipped DDS profile, found in the build tree and after installation.
target_compile_definitions(voxtrav_dds PRIVATE
  VOXTRAV_BUILD_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
  VOXTRAV_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/voxtrav")
install(FILES config/dds_profile.xml DESTINATION ${VOXTRAV_DATA_INSTALL_DIR})

voxtrav_add_test(dds_slot_ring_test SOURCES slot_ring_test.cpp LIBS voxtrav::dds)
voxtrav_add_test(dds_topic_names_test SOURCES topic_names_test.cpp LIBS voxtrav::dds)
# QoS tables, the shipped XML profile against the compiled-in defaults (qos.hpp).
voxtrav_add_test(dds_qos_test SOURCES qos_test.cpp LIBS voxtrav::dds TIMEOUT 60)
target_compile_definitions(dds_qos_test PRIVATE VOXTRAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
voxtrav_add_test(dds_pubsub_test SOURCES pubsub_test.cpp LIBS voxtrav::dds TIMEOUT 180)
# The DirectDecoders (PointCloud2, JointState, Odometry, PoseStamped, TFMessage) against the
# generated code, and their allocation-free repeated decode.
voxtrav_add_test(dds_decode_test SOURCES decode_test.cpp LIBS voxtrav::dds TIMEOUT 120)

# The user's profile replaces ours when FASTRTPS_DEFAULT_PROFILES_FILE is set (Fast DDS reads it
# once per process, so this runs as its own test process).
add_executable(dds_profile_override_test profile_override_test.cpp)
target_link_libraries(dds_profile_override_test PRIVATE voxtrav::dds GTest::gtest
                      GTest::gtest_main)
voxtrav_project_flags(dds_profile_override_test)
add_test(NAME dds_profile_override_test COMMAND dds_profile_override_test)
set_tests_properties(dds_profile_override_test PROPERTIES ENVIRONMENT
  "FASTRTPS_DEFAULT_PROFILES_FILE=${CMAKE_CURRENT_SOURCE_DIR}/user_profile.xml" TIMEOUT 60)

# Undecodable samples (bad encapsulation, truncated, oversize lengths, other types' bytes) from a
# raw-bytes writer: dropped and counted per topic by SafePubSubType, never fatal.
voxtrav_add_test(dds_undecodable_test SOURCES undecodable_test.cpp LIBS voxtrav::dds
                 TIMEOUT 120)

# fuzz_dds_<type>: arbitrary bytes through SafePubSubType<T>::deserialize, the path every
# Subscriber's take runs, one executable per subscribed type (fuzz_deserialize.cpp).
set(_dds_fuzz_types
  pointcloud2      sensor_msgs/msg/PointCloud2          sensor_msgs::msg::PointCloud2PubSubType
  odometry         nav_msgs/msg/Odometry                nav_msgs::msg::OdometryPubSubType
  pose_stamped     geometry_msgs/msg/PoseStamped        geometry_msgs::msg::PoseStampedPubSubType
  tf_message       tf2_msgs/msg/TFMessage               tf2_msgs::msg::TFMessagePubSubType
  risk_map         voxtrav_msgs/msg/RiskMap             voxtrav_msgs::msg::RiskMapPubSubType
  diagnostic_array diagnostic_msgs/msg/DiagnosticArray  diagnostic_msgs::msg::DiagnosticArrayPubSubType
  path             nav_msgs/msg/Path                    nav_msgs::msg::PathPubSubType
  trigger_request  std_srvs/srv/Trigger                 std_srvs::srv::Trigger_RequestPubSubType
  trigger_response std_srvs/srv/Trigger                 std_srvs::srv::Trigger_ResponsePubSubType)
list(LENGTH _dds_fuzz_types _n)
math(EXPR _last "${_n} - 1")
foreach(_i RANGE 0 ${_last} 3)
  math(EXPR _j "${_i} + 1")
  math(EXPR _k "${_i} + 2")
  list(GET _dds_fuzz_types ${_i} _name)
  list(GET _dds_fuzz_types ${_j} _header)
  list(GET _dds_fuzz_types ${_k} _type)
  voxtrav_add_fuzzer(fuzz_dds_${_name} SOURCES fuzz_deserialize.cpp LIBS voxtrav::dds SECONDS 15
                     CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/dds_${_name})
  if(TARGET fuzz_dds_${_name})
    target_compile_definitions(fuzz_dds_${_name} PRIVATE
      VOXTRAV_FUZZ_HEADER="${_header}PubSubTypes.h" VOXTRAV_FUZZ_TYPE=${_type})
  endif()
endforeach()

# The native risk map's reader keeps delivering the daemon's samples after a second writer flooded
# its topic (in Fast DDS 2.9 a data-sharing reader stops for good: kSharedLatest readers have data
# sharing off). DDS domain 73.
voxtrav_add_test(dds_shared_reader_test SOURCES shared_reader_test.cpp LIBS voxtrav::dds
                 LABELS dds TIMEOUT 60)

# garbage_publisher: a hostile participant (undecodable payloads under the real ROS 2 type names,
# with the profile's QoS, built from the fuzz seeds above). With it, the daemon fed by
# voxtrav-lidar-sim, and voxtrav-risk-listener / voxtrav-plan fed by the daemon, all take garbage
# on every topic they subscribe to, in separate processes (DDS domain 74): they keep their rate,
# count the rejections and exit cleanly.
add_executable(dds_garbage_publisher garbage_publisher.cpp)
target_link_libraries(dds_garbage_publisher PRIVATE voxtrav::dds CLI11::CLI11)
voxtrav_project_flags(dds_garbage_publisher)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav AND TARGET voxtrav-lidar-sim
   AND TARGET voxtrav-risk-listener AND TARGET voxtrav-plan)
  add_test(NAME dds_garbage_e2e
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/garbage_e2e_test.sh
                   $<TARGET_FILE:dds_garbage_publisher> $<TARGET_FILE:voxtrav-lidar-sim>
                   $<TARGET_FILE:voxtrav> $<TARGET_FILE:voxtrav-risk-listener>
                   $<TARGET_FILE:voxtrav-plan> ${PROJECT_SOURCE_DIR}/models/voxtrav.vxw
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus 74)
  set_tests_properties(dds_garbage_e2e PROPERTIES TIMEOUT 90 LABELS "dds;two_process"
                       RESOURCE_LOCK voxtrav_daemon_runs)
endif()

# ROS 2 services on Fast DDS (dds/service.hpp): names, the CDR of std_srvs/Trigger against hand-written
# bytes, the request/reply correlation rules, and requesters and a replier over UDP loopback (DDS
# domain 97): out-of-order replies, a late reply, malformed requests counted.
voxtrav_add_test(dds_service_test SOURCES service_test.cpp LIBS voxtrav::dds
                 LABELS dds TIMEOUT 60)
target_include_directories(dds_service_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/ddsidl)

# Reliable outputs bigger than one RTPS message on a link that loses DATA_FRAGs (Fast DDS's test
# UDPv4 transport, DDS domain 91): voxtrav's writer QoS keeps the rate; Fast DDS's default
# heartbeat period, the negative control, stalls.
voxtrav_add_test(dds_fragment_loss_test SOURCES fragment_loss_test.cpp LIBS voxtrav::dds
                 LABELS dds TIMEOUT 60)

voxtrav_add_test(runtime_dds_slot_ring_test SOURCES slot_ring_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_dds_topic_names_test SOURCES topic_names_test.cpp LIBS voxtrav::runtime)
voxtrav_add_test(runtime_dds_pubsub_test SOURCES pubsub_test.cpp LIBS voxtrav::runtime TIMEOUT 180)

# The user's profile replaces ours when FASTRTPS_DEFAULT_PROFILES_FILE is set (Fast DDS reads it
# once per process, so this runs as its own test process).
add_executable(runtime_dds_profile_override_test profile_override_test.cpp)
target_link_libraries(runtime_dds_profile_override_test PRIVATE voxtrav::runtime GTest::gtest
                      GTest::gtest_main)
voxtrav_project_flags(runtime_dds_profile_override_test)
add_test(NAME runtime_dds_profile_override_test COMMAND runtime_dds_profile_override_test)
set_tests_properties(runtime_dds_profile_override_test PROPERTIES ENVIRONMENT
  "FASTRTPS_DEFAULT_PROFILES_FILE=${CMAKE_CURRENT_SOURCE_DIR}/user_profile.xml" TIMEOUT 60)

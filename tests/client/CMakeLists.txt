# Tests of client/: risk map decoding (round trips, the malformed-input matrix, no allocation into a
# planned map, the CSV snapshot), the DDS subscriber helper, and the libFuzzer target of the risk
# PointCloud2 decoder (built with -DVOXTRAV_FUZZ=ON only).
voxtrav_add_test(client_risk_map_test SOURCES risk_map_test.cpp LIBS voxtrav::client)
voxtrav_add_test(client_risk_map_malformed_test SOURCES risk_map_malformed_test.cpp
                 LIBS voxtrav::client)
voxtrav_add_test(client_risk_map_subscriber_test SOURCES risk_map_subscriber_test.cpp
                 LIBS voxtrav::client LABELS dds TIMEOUT 60)

voxtrav_add_fuzzer(fuzz_risk_cloud_decoder SOURCES fuzz_risk_cloud_decoder.cpp LIBS voxtrav::client
                   SECONDS 20)

# Two-process smoke test of voxtrav-risk-listener, voxtrav-echo (risk maps) and voxtrav-plan
# against a synthetic publisher, on its own DDS domain.
add_executable(client_risk_map_publisher risk_map_publisher.cpp)
target_link_libraries(client_risk_map_publisher PRIVATE voxtrav::runtime)
voxtrav_project_flags(client_risk_map_publisher)
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-risk-listener AND TARGET voxtrav-echo AND TARGET voxtrav-plan)
  add_test(NAME client_tools_risk_listener_echo_plan
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools_smoke_test.sh
                   $<TARGET_FILE:client_risk_map_publisher> $<TARGET_FILE:voxtrav-risk-listener>
                   $<TARGET_FILE:voxtrav-echo> $<TARGET_FILE:voxtrav-plan> 63
                   ${CMAKE_CURRENT_BINARY_DIR}/tools_smoke)
  set_tests_properties(client_tools_risk_listener_echo_plan PROPERTIES TIMEOUT 90
                       LABELS "dds;two_process")
endif()

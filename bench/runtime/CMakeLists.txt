voxtrav_add_bench(dds_latency SOURCES dds_latency.cpp LIBS voxtrav::runtime CLI11::CLI11)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/map/CMakeLists.txt)
  add_subdirectory(map)
endif()

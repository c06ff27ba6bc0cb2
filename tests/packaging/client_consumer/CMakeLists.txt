# A planner-side project that needs only voxtrav's client: find_package(voxtrav COMPONENTS client)
# must neither look for nor link the runtime's dependencies (install_consumer_test.sh disables
# their find_package calls and checks the link line).
cmake_minimum_required(VERSION 3.16)
project(voxtrav_client_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(voxtrav 0.1 REQUIRED COMPONENTS client)
if(TARGET voxtrav::runtime)
  message(FATAL_ERROR "find_package(voxtrav COMPONENTS client) defined voxtrav::runtime")
endif()
add_executable(client_consumer main.cpp)
target_link_libraries(client_consumer PRIVATE voxtrav::client voxtrav::planner)

# A separate project that uses an installed voxtrav through find_package, as an integrator would.
cmake_minimum_required(VERSION 3.16)
project(voxtrav_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(voxtrav 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE voxtrav::runtime)

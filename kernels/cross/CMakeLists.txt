# Stand-alone build of kernels/ and tests/kernels/ only, for cross-compiling to aarch64 without the
# rest of the project's dependencies (Fast DDS, assimp, ...). Used by scripts/test-arm-kernels:
#   cmake -S kernels/cross -B build/arm-kernels -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake
# It reuses the project's build conventions (cmake/VoxtravBuild.cmake: warnings as errors, asserts
# on) and the same test list (tests/kernels/CMakeLists.txt). Target-side dependencies:
#  - fmt (needed by common/Status) header-only, from the host's architecture-independent headers;
#  - GoogleTest compiled from Debian's source package /usr/src/googletest for the target.
cmake_minimum_required(VERSION 3.16)
project(voxtrav_kernels_cross LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

get_filename_component(VOXTRAV_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
list(APPEND CMAKE_MODULE_PATH ${VOXTRAV_ROOT}/cmake)
include(GNUInstallDirs)
option(VOXTRAV_ASSERTS "Keep assert() active in Release builds" ON)
set(VOXTRAV_SANITIZE "" CACHE STRING "Sanitizer build: '' | address | thread")
include(VoxtravBuild)
find_package(Threads REQUIRED)

# fmt, header-only. A link farm holding only fmt/ keeps the cross compiler away from the rest of the
# host's /usr/include.
set(VOXTRAV_FMT_HEADERS /usr/include/fmt CACHE PATH "fmt headers (architecture independent)")
if(NOT EXISTS ${VOXTRAV_FMT_HEADERS}/format.h)
  message(FATAL_ERROR "fmt headers not found in ${VOXTRAV_FMT_HEADERS} (apt-get install libfmt-dev)")
endif()
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/fmt-include)
if(NOT EXISTS ${CMAKE_BINARY_DIR}/fmt-include/fmt)
  file(CREATE_LINK ${VOXTRAV_FMT_HEADERS} ${CMAKE_BINARY_DIR}/fmt-include/fmt SYMBOLIC)
endif()
add_library(voxtrav_fmt_header_only INTERFACE)
target_include_directories(voxtrav_fmt_header_only SYSTEM INTERFACE ${CMAKE_BINARY_DIR}/fmt-include)
target_compile_definitions(voxtrav_fmt_header_only INTERFACE FMT_HEADER_ONLY=1)
add_library(fmt::fmt ALIAS voxtrav_fmt_header_only)

add_subdirectory(${VOXTRAV_ROOT}/common common)
add_subdirectory(${VOXTRAV_ROOT}/kernels kernels)

# GoogleTest for the target, from source.
set(VOXTRAV_GTEST_SOURCE /usr/src/googletest CACHE PATH "GoogleTest sources")
set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
add_subdirectory(${VOXTRAV_GTEST_SOURCE} googletest EXCLUDE_FROM_ALL)
foreach(t gtest gtest_main)
  get_target_property(_inc ${t} INTERFACE_INCLUDE_DIRECTORIES)
  set_target_properties(${t} PROPERTIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${_inc}")
endforeach()
if(NOT TARGET GTest::gtest)
  add_library(GTest::gtest ALIAS gtest)
  add_library(GTest::gtest_main ALIAS gtest_main)
endif()

enable_testing()
add_library(voxtrav_test_support STATIC ${VOXTRAV_ROOT}/tests/support/alloc_counter.cpp)
target_include_directories(voxtrav_test_support PUBLIC ${VOXTRAV_ROOT}/tests/support)
voxtrav_project_flags(voxtrav_test_support)

# Same signature as tests/CMakeLists.txt's; one ctest entry per binary (run through the emulator).
function(voxtrav_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE voxtrav_test_support GTest::gtest GTest::gtest_main ${T_LIBS})
  voxtrav_project_flags(${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
endfunction()

add_subdirectory(${VOXTRAV_ROOT}/tests/kernels tests)

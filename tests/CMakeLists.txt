# ctest suite. Folders mirror the source tree. Every test binary links GoogleTest and the
# counting allocator (tests/support), so any test can assert that a Run path does not allocate.
find_package(GTest REQUIRED)
include(GoogleTest)

# Header-only helpers (support/fuzz_sample.hpp) are found here by the fuzz targets too.
set(VOXTRAV_TEST_SUPPORT_DIR ${CMAKE_CURRENT_SOURCE_DIR}/support)
add_library(voxtrav_test_support STATIC support/alloc_counter.cpp support/temp_path.cpp)
target_include_directories(voxtrav_test_support PUBLIC ${VOXTRAV_TEST_SUPPORT_DIR})
voxtrav_project_flags(voxtrav_test_support)

# The whole-process allocation counter (support/alloc_interposer.cpp, loaded with LD_PRELOAD by
# the multi-process tests) and voxtrav-alloc-probe, its known allocation pattern. Not in sanitizer
# or fuzz builds (those replace malloc themselves).
if(VOXTRAV_SANITIZE STREQUAL "" AND NOT VOXTRAV_FUZZ)
  add_library(voxtrav_alloc_interposer SHARED support/alloc_interposer.cpp)
  target_link_libraries(voxtrav_alloc_interposer PRIVATE ${CMAKE_DL_LIBS})
  set_target_properties(voxtrav_alloc_interposer PROPERTIES CXX_VISIBILITY_PRESET hidden)
  voxtrav_project_flags(voxtrav_alloc_interposer)
  add_executable(voxtrav-alloc-probe support/alloc_interposer_probe.cpp)
  target_link_libraries(voxtrav-alloc-probe PRIVATE fastcdr Threads::Threads)
  voxtrav_project_flags(voxtrav-alloc-probe)
endif()

# Without sim_pipeline (VOXTRAV_BUILD_SIM=OFF) a test executable whose LIBS name
# voxtrav::sim_pipeline is not defined: _voxtrav_needs_missing_sim(<out> <name> <libs...>) sets
# <out> to TRUE then and records <name> in the global property VOXTRAV_TESTS_WITHOUT_SIM (printed
# at the end of this file), else to FALSE.
function(_voxtrav_needs_missing_sim out name)
  set(_libs ${ARGN})
  if(NOT VOXTRAV_BUILD_SIM AND "voxtrav::sim_pipeline" IN_LIST _libs)
    set_property(GLOBAL APPEND PROPERTY VOXTRAV_TESTS_WITHOUT_SIM ${name})
    set(${out} TRUE PARENT_SCOPE)
  else()
    set(${out} FALSE PARENT_SCOPE)
  endif()
endfunction()

# voxtrav_add_test(<name> SOURCES ... [LIBS ...] [LABELS ...] [TIMEOUT s] [RESOURCE_LOCK lock]):
# RESOURCE_LOCK keeps every test of the binary from running beside another holder of the lock.
# Every kernel variant of this architecture, from the kernel registry (kernels/CMakeLists.txt): the
# golden tests run once per variant (VOXTRAV_KERNELS), so every one must give the recorded digests.
get_target_property(VOXTRAV_GOLDEN_VARIANTS voxtrav_kernels VOXTRAV_KERNEL_VARIANTS)
# A golden test: the gtest executable `name` (SOURCES, LIBS; the shipped model's path in
# VOXTRAV_SHIPPED_MODEL, tests/runtime/pipeline on the include path) registered once per variant
# as <name minus _test>_<variant>, labels golden and LABELS; a variant the CPU cannot run skips.
function(voxtrav_add_golden_test name)
  cmake_parse_arguments(G "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  _voxtrav_needs_missing_sim(_no_sim ${name} ${G_LIBS})
  if(_no_sim)
    return()
  endif()
  add_executable(${name} ${G_SOURCES})
  target_link_libraries(${name} PRIVATE voxtrav_test_support GTest::gtest GTest::gtest_main ${G_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime/pipeline)
  target_compile_definitions(${name} PRIVATE
    VOXTRAV_SHIPPED_MODEL="${PROJECT_SOURCE_DIR}/models/voxtrav.vxw")
  voxtrav_project_flags(${name})
  string(REGEX REPLACE "_test$" "" _base ${name})
  foreach(_v ${VOXTRAV_GOLDEN_VARIANTS})
    add_test(NAME ${_base}_${_v} COMMAND ${name})
    set_tests_properties(${_base}_${_v} PROPERTIES ENVIRONMENT VOXTRAV_KERNELS=${_v}
                         LABELS "golden;${G_LABELS}" TIMEOUT 300
                         SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endforeach()
endfunction()

function(voxtrav_add_test name)
  cmake_parse_arguments(T "" "TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBS;LABELS" ${ARGN})
  _voxtrav_needs_missing_sim(_no_sim ${name} ${T_LIBS})
  if(_no_sim)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE voxtrav_test_support GTest::gtest GTest::gtest_main ${T_LIBS})
  voxtrav_project_flags(${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  set(_lock "")
  if(T_RESOURCE_LOCK)
    set(_lock RESOURCE_LOCK ${T_RESOURCE_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_PREFIX "${name}."
                       PROPERTIES ${_lock} TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}")
endfunction()

# voxtrav_add_fuzzer(<name> SOURCES ... LIBS ... [SECONDS n] [CORPUS dir] [LSAN_SUPPRESSIONS file]):
# a libFuzzer target, built only with -DVOXTRAV_FUZZ=ON (clang). ctest runs it briefly (label
# "fuzz"). LSAN_SUPPRESSIONS names leaks of a third-party library to ignore (each with its reason).
function(voxtrav_add_fuzzer name)
  cmake_parse_arguments(F "" "SECONDS;CORPUS;LSAN_SUPPRESSIONS" "SOURCES;LIBS" ${ARGN})
  if(NOT VOXTRAV_FUZZ)
    return()
  endif()
  if(NOT F_SECONDS)
    set(F_SECONDS 20)
  endif()
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_include_directories(${name} PRIVATE ${VOXTRAV_TEST_SUPPORT_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  voxtrav_project_flags(${name})
  set(_work ${CMAKE_CURRENT_BINARY_DIR}/${name}_corpus)
  set(_args -max_total_time=${F_SECONDS} -print_final_stats=1 ${_work})
  if(F_CORPUS)
    list(APPEND _args ${F_CORPUS})
  endif()
  set(_env ASAN_OPTIONS=detect_leaks=1)
  if(F_LSAN_SUPPRESSIONS)
    list(APPEND _env LSAN_OPTIONS=suppressions=${F_LSAN_SUPPRESSIONS})
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E env ${_env}
           sh -c "mkdir -p ${_work} && exec $<TARGET_FILE:${name}> $*" -- ${_args})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT ${F_SECONDS}0)
endfunction()

add_subdirectory(common)
add_subdirectory(ddsidl)
add_subdirectory(dds)
add_subdirectory(codecs)
add_subdirectory(layering)
add_subdirectory(runtime)
add_subdirectory(interop)
add_subdirectory(model_export)
add_subdirectory(bag)
add_subdirectory(replay)
add_subdirectory(weights_format)
if(VOXTRAV_BUILD_SIM)
  add_subdirectory(sim_pipeline)
endif()
add_subdirectory(packaging)
add_subdirectory(kernels)
add_subdirectory(client)
add_subdirectory(planner)
add_subdirectory(scripts)
add_subdirectory(deploy)

if(NOT VOXTRAV_BUILD_SIM)
  get_property(_without_sim GLOBAL PROPERTY VOXTRAV_TESTS_WITHOUT_SIM)
  list(JOIN _without_sim " " _without_sim)
  message(STATUS "VOXTRAV_BUILD_SIM=OFF: not built: tests/sim_pipeline, every test that runs "
                 "voxtrav-lidar-sim, and ${_without_sim}")
endif()

# Build conventions shared by every voxtrav target.
#
# voxtrav_project_flags(<target>): warnings-as-errors and the sanitizer flags for project code.
# Generated code (ddsidl) gets the sanitizer flags but not -Werror.
#
# Same floating-point results on x86-64 and aarch64 (tests/runtime/pipeline/golden_test.cpp checks
# the whole pipeline bit for bit on both):
#  - -ffp-contract=off: GCC fuses a * b + c into one FMA by default in C++ on aarch64 (every
#    aarch64 core has FMA; baseline x86-64 has none), which rounds once instead of twice;
#  - EIGEN_DONT_VECTORIZE: Eigen's NEON packets use FMA whatever the compiler flags say, and its
#    SSE/NEON reductions add in a different order than its scalar code. It also drops Eigen's
#    16-byte alignment of fixed-size types (an ABI setting), so the libraries export it to their
#    users (voxtrav_library) and everything linking them compiles with it.
# The ISA-specific kernel files (kernels/) use intrinsics and are unaffected; their int8 results
# are exact integers anyway.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-ffp-contract=off)
endif()
add_compile_definitions(EIGEN_DONT_VECTORIZE)

if(VOXTRAV_ASSERTS)
  # Release with assertions: keep optimisation, drop -DNDEBUG.
  foreach(cfg RELEASE RELWITHDEBINFO MINSIZEREL)
    string(REPLACE "-DNDEBUG" "" CMAKE_C_FLAGS_${cfg} "${CMAKE_C_FLAGS_${cfg}}")
    string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_${cfg} "${CMAKE_CXX_FLAGS_${cfg}}")
  endforeach()
endif()

set(VOXTRAV_SANITIZE_FLAGS "")
if(VOXTRAV_SANITIZE STREQUAL "address")
  set(VOXTRAV_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                             -fno-omit-frame-pointer)
elseif(VOXTRAV_SANITIZE STREQUAL "thread")
  set(VOXTRAV_SANITIZE_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT VOXTRAV_SANITIZE STREQUAL "")
  message(FATAL_ERROR "VOXTRAV_SANITIZE must be '', 'address' or 'thread', not '${VOXTRAV_SANITIZE}'")
endif()
if(VOXTRAV_SANITIZE_FLAGS)
  add_compile_options(${VOXTRAV_SANITIZE_FLAGS})
  add_link_options(${VOXTRAV_SANITIZE_FLAGS})
endif()
# Fuzz builds instrument every library for coverage so libFuzzer is guided by the code under test;
# only the fuzz executables themselves link the libFuzzer driver (-fsanitize=fuzzer).
if(VOXTRAV_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

function(voxtrav_project_flags target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                             -Wcast-align -Wunused -Woverloaded-virtual
                                             -Wnull-dereference -Wimplicit-fallthrough -Werror)
  endif()
endfunction()

# voxtrav_library(<name> [sources...]): a library target `voxtrav_<name>` with alias
# `voxtrav::<name>`, public headers in <folder>/include, exported under the same alias.
function(voxtrav_library name)
  add_library(voxtrav_${name} ${ARGN})
  add_library(voxtrav::${name} ALIAS voxtrav_${name})
  set_target_properties(voxtrav_${name} PROPERTIES EXPORT_NAME ${name})
  set(_scope PUBLIC)
  if("${ARGV1}" STREQUAL "INTERFACE")
    set(_scope INTERFACE)
  endif()
  target_include_directories(voxtrav_${name} ${_scope}
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(NOT _scope STREQUAL "INTERFACE")
    voxtrav_project_flags(voxtrav_${name})
  endif()
  target_compile_definitions(voxtrav_${name} INTERFACE EIGEN_DONT_VECTORIZE)
  set_property(GLOBAL APPEND PROPERTY VOXTRAV_EXPORTED_TARGETS voxtrav_${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()

# voxtrav_tool(<exe-name> sources... LIBS libs...): an installed command-line tool.
function(voxtrav_tool name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS})
  voxtrav_project_flags(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# Install rules and the exported CMake package. Two components, each its own export set:
#   find_package(voxtrav REQUIRED)                     everything, e.g. voxtrav::runtime
#   find_package(voxtrav REQUIRED COMPONENTS client)   common, ddsidl, dds, codecs, client, planner
#     only: what a planner that consumes risk maps needs; looks for none of the runtime's or the
#     simulator's dependencies (OctoMap, yaml-cpp, urdfdom, assimp, MuJoCo, HDF5).
# tests/packaging builds a consumer of each against an installed tree.
include(CMakePackageConfigHelpers)

set(_voxtrav_client_targets voxtrav_common voxtrav_ddsidl voxtrav_dds voxtrav_codecs voxtrav_client
                             voxtrav_planner)
get_property(_voxtrav_targets GLOBAL PROPERTY VOXTRAV_EXPORTED_TARGETS)
list(REMOVE_ITEM _voxtrav_targets ${_voxtrav_client_targets})
foreach(_set client all)
  if(_set STREQUAL "client")
    set(_targets ${_voxtrav_client_targets})
    set(_export voxtravClientTargets)
  else()
    set(_targets ${_voxtrav_targets})
    set(_export voxtravTargets)
  endif()
  install(TARGETS ${_targets} EXPORT ${_export}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT ${_export} NAMESPACE voxtrav:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)
endforeach()

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/voxtravConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/voxtravConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)

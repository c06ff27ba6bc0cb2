# Install rules and the exported CMake package: another project can
#   find_package(voxtrav REQUIRED)
#   target_link_libraries(app PRIVATE voxtrav::runtime)
include(CMakePackageConfigHelpers)

get_property(_voxtrav_targets GLOBAL PROPERTY VOXTRAV_EXPORTED_TARGETS)
install(TARGETS ${_voxtrav_targets} EXPORT voxtravTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT voxtravTargets NAMESPACE voxtrav:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/voxtravConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/voxtravConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/voxtravConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/voxtrav)

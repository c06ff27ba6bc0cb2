add_test(NAME packaging_find_package_consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/scratch)
set_tests_properties(packaging_find_package_consumer PROPERTIES LABELS packaging TIMEOUT 300)

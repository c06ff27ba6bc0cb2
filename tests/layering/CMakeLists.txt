# The folder layering (README, Architecture) read from the includes and the CMake links, the
# runtime stages' flow, and the README's architecture table against the tree (pytest).
add_test(NAME layering_test
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                 ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py)
set_tests_properties(layering_test PROPERTIES ENVIRONMENT "VOXTRAV_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                     TIMEOUT 60 LABELS python)

# The Python packages voxtrav_train (sim_pipeline/python) and voxtrav_weights (weights_format/python)
# as packages: no import cycle, no sys.path edit, an offline pip install from their pyproject.toml,
# and their numbers shared with C++ against the headers' (voxtrav-python-constants prints those).
add_executable(voxtrav-python-constants cxx_constants.cpp)
target_link_libraries(voxtrav-python-constants PRIVATE voxtrav::runtime voxtrav::weights_format
                                                       voxtrav::sim_pipeline)
voxtrav_project_flags(voxtrav-python-constants)
set(_env "VOXTRAV_CXX_CONSTANTS=$<TARGET_FILE:voxtrav-python-constants>"
         "PYTHONPATH=${PROJECT_SOURCE_DIR}/sim_pipeline/python:${PROJECT_SOURCE_DIR}/weights_format/python")
if(TARGET _voxtrav_native)
  list(APPEND _env "VOXTRAV_NATIVE_DIR=${CMAKE_BINARY_DIR}/python")
endif()
add_test(NAME sim_pipeline_python_packages
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(sim_pipeline_python_packages PROPERTIES ENVIRONMENT "${_env}" TIMEOUT 300
                     LABELS python)

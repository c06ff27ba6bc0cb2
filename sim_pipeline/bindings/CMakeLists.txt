# _voxtrav_native: pybind11 module for Debian's /usr/bin/python3 (training, export, parity tests).
# Built into <build>/python so `VOXTRAV_NATIVE_DIR=<build>/python` (or the default build/release)
# lets sim_pipeline/python/voxtrav_train import it. Not installed: it is an offline-tool component.
option(VOXTRAV_BUILD_PYTHON "Build the pybind11 module used by training (needs pybind11-dev)" ON)
if(VOXTRAV_BUILD_PYTHON)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the training module")
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_voxtrav_native MODULE NO_EXTRAS voxtrav_native.cpp)
  target_link_libraries(_voxtrav_native PRIVATE voxtrav::kernels voxtrav::runtime voxtrav::model_export voxtrav::weights_format
                                              voxtrav::sim_pipeline)
  voxtrav_project_flags(_voxtrav_native)
  set_target_properties(_voxtrav_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
endif()

# Tests of the training pipeline (sim_pipeline/python/voxtrav_train) on Debian's /usr/bin/python3
# with python3-torch: label aggregation and crops (surface and lidar inputs, the scene files),
# sparse convolution against dense PyTorch and its gradients, torch vs the C++ executor on exported files, quantization, training with resume and
# under torchrun (two processes), and the shipped model's parity.
if(VOXTRAV_BUILD_TOOLS AND TARGET voxtrav-sim AND TARGET _voxtrav_native AND TARGET voxtrav-model)
  add_test(NAME sim_pipeline_train_python
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(sim_pipeline_train_python PROPERTIES
    ENVIRONMENT "VOXTRAV_SIM=$<TARGET_FILE:voxtrav-sim>;VOXTRAV_NATIVE_DIR=${CMAKE_BINARY_DIR}/python;VOXTRAV_MODEL_TOOL=$<TARGET_FILE:voxtrav-model>;PYTHONPATH=${PROJECT_SOURCE_DIR}/sim_pipeline/python:${PROJECT_SOURCE_DIR}/weights_format/python;OMP_NUM_THREADS=2"
    TIMEOUT 900 LABELS python)
endif()

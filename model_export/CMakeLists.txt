# model_export: turning a trained fp32 model into the int8 file the daemon ships, off the robot.
# Calibration (RangeRecorder, an observer of the fp32 network's layer outputs) and post-training
# quantization (QuantizeModel, weights_format/SPEC.md section 4.1). Used by the Python bindings
# (sim_pipeline/bindings: voxtrav_train's export step); the daemon does not link it.
voxtrav_library(model_export src/calibration.cpp src/quantize.cpp)
target_link_libraries(voxtrav_model_export PUBLIC voxtrav::runtime voxtrav::weights_format)

# The diagnostics' DiagnosticArray built in place (output/diagnostics_writer.hpp): pairs, message
# and stamp as planned, the pair count changing between periods, no allocation.
voxtrav_add_test(runtime_output_diagnostics_writer_test SOURCES diagnostics_writer_test.cpp
                 LIBS voxtrav::runtime)
# The risk cloud and native RiskMap encoders: layouts, quantization, bounds, no allocation.
voxtrav_add_test(runtime_output_risk_encoder_test SOURCES risk_encoder_test.cpp LIBS voxtrav::runtime)
target_include_directories(runtime_output_risk_encoder_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/tests/runtime/postprocess)

# weights_format: the model file format (SPEC.md), its reader and writer. Filled by the
# weights-format issue; until then the target carries no code, so dependants can already link it.
voxtrav_library(weights_format INTERFACE)
target_link_libraries(voxtrav_weights_format INTERFACE voxtrav::common)

# weights_format: the model file format (SPEC.md), its C++ reader (mmap, full validation) and
# writer, a generator of random well-formed models, and the voxtrav-model tool. The Python
# reader/writer used by training is weights_format/python/voxtrav_weights.py (pyproject.toml there).
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY NAMES xxhash REQUIRED)

voxtrav_library(weights_format src/model_file.cpp)
target_include_directories(voxtrav_weights_format PRIVATE ${XXHASH_INCLUDE_DIR})
target_link_libraries(voxtrav_weights_format PUBLIC voxtrav::common PRIVATE ${XXHASH_LIBRARY})

if(VOXTRAV_BUILD_TOOLS)
  voxtrav_tool(voxtrav-model SOURCES tools/voxtrav_model.cpp
               LIBS voxtrav::weights_format CLI11::CLI11)
endif()

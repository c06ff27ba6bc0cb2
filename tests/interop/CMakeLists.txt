# Tests of interop/: the OctoMap file format's validator (header, iterative tree walk) against trees
# liboctomap writes and against crafted files, ImportOctomap (refusals with their reasons, and
# data/octomap/geb079.bt importing to the same map as before the validator), and the libFuzzer
# target that drives arbitrary bytes through ImportOctomapFromMemory. Named interop_* so that
# `ctest -R octomap` selects them with the map's octomap tests.
voxtrav_add_test(interop_octomap_test SOURCES octomap_format_test.cpp octomap_import_test.cpp
                 LIBS voxtrav::octomap_interop octomap LABELS map)
target_compile_definitions(interop_octomap_test PRIVATE
                           VOXTRAV_OCTOMAP_DATA_DIR="${PROJECT_SOURCE_DIR}/data/octomap")

# Seeds in corpus/octomap_import: tiny .bt and .ot trees (written by liboctomap, see
# corpus/README.md) and a few refused files.
voxtrav_add_fuzzer(fuzz_octomap_import SOURCES fuzz_octomap_import.cpp
                   LIBS voxtrav::octomap_interop SECONDS 15
                   CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/octomap_import)

# sim_pipeline/src/terrain: terrain generation (determinism per seed, object counts and diameters,
# ground modes, every library object, the train / held-out split) and the scene file round trip.
# Named sim_pipeline_terrain_*. It keeps the label "labels" it had under labels/, so selections by
# label (scripts/lib-qemu.sh leaves "labels" out under qemu) pick the same tests as before.
voxtrav_add_test(sim_pipeline_terrain_test SOURCES terrain_test.cpp LIBS voxtrav::sim_pipeline
                 LABELS labels)

# libFuzzer target for the scene file reader (built with -DVOXTRAV_FUZZ=ON; scripts/test finds
# every fuzz_* target). Seeds in corpus/.
voxtrav_add_fuzzer(fuzz_scene_reader SOURCES fuzz_scene_reader.cpp LIBS voxtrav::sim_pipeline
                   SECONDS 20 CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/scene_reader)

# interop: file formats of other mapping tools, off the robot. Two targets, so that a reader of the
# format does not pull in liboctomap or the runtime:
#   voxtrav::octomap_format   OctoMap's OcTree files (.bt, .ot) read without liboctomap: the header
#                             and a bounded, iterative walk of the tree that validates every byte.
#                             Depends on voxtrav::common only; sim_pipeline's .bt reader uses it.
#   voxtrav::octomap_interop  OctoMap files <-> the runtime's OccupancyMap (import validated by
#                             octomap_format first, export, scan graphs). Links liboctomap; the
#                             daemon does not link this target (tests/runtime/tools checks that
#                             `voxtrav` has no liboctomap).
voxtrav_library(octomap_format src/octomap_format.cpp)
target_link_libraries(voxtrav_octomap_format PUBLIC voxtrav::common)

voxtrav_library(octomap_interop src/octomap_interop.cpp)
target_link_libraries(voxtrav_octomap_interop PUBLIC voxtrav::runtime voxtrav::octomap_format
                                              PRIVATE octomap)

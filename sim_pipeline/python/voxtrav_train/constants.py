"""The numbers voxtrav_train shares with the C++ tree, in one place: every module reads them from
here (or, for the model file's own numbers, from voxtrav_weights), none repeats them. Each names
the header it mirrors; tests/sim_pipeline/python_packages compares them with the compiled C++
values (a helper built from those headers), so a change on one side fails there.
"""

from __future__ import annotations

import voxtrav_weights as vw

# The network's input window, cells (i forward, j left, k up): runtime/include/voxtrav/runtime/map/
# window.hpp kWindowNx, kWindowNy, kWindowNz and kWindowCells, equal to the model file's default
# arch.input.dims (weights_format model_file.hpp Architecture), which voxtrav_weights holds.
WINDOW = tuple(vw.DEFAULT_INPUT_DIMS)
WINDOW_CELLS = WINDOW[0] * WINDOW[1] * WINDOW[2]  # every cell of the window occupied
# The window's cell edge, metres (the map's default voxel edge, the model file's default).
WINDOW_RESOLUTION_M = vw.DEFAULT_RESOLUTION_M

# Label files' pose_status per (support voxel, heading): sim_pipeline/include/voxtrav/sim/labels/
# start_poses.hpp PoseReject::kNone (placed; 1..4 are the other PoseReject values) and labels.hpp
# kStatusStandFailed, kStatusPrescreened.
STATUS_PLACED = 0
STATUS_STAND_FAILED = 5
STATUS_PRESCREENED = 6
# Commands per pose (labels/trial.hpp kNumCommands; Command: forward, backward, left, right,
# yaw left, yaw right, the order of labels.CMD_DIR): the last axis of a label file's successes.
NUM_COMMANDS = 6

# Scene files (voxtrav-sim terrain): sim_pipeline/include/voxtrav/sim/terrain/terrain.hpp ObjectType
# (the values volumetric.py writes) and Shape.
TYPE_TABLE = 5
TYPE_LOW_CEILING = 12
SHAPE_BOX = 0
SHAPE_CYLINDER = 1

# Not a C++ constant: the anymal_c base origin above its soles in the nominal stance, which the
# labeller measures from the URDF (start_poses.hpp RobotBodies::base_height; docs/sim_pipeline.md).
NOMINAL_HEIGHT_M = 0.549

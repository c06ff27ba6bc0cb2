"""The volumetric evaluation cases (voxtrav_train.volumetric): their labels hold what a 2.5D
elevation map (one surface per column) cannot: traversable floor under a table top, risky floor
under a low slab beside traversable floor under a high one, and two support layers of a mezzanine
in the same columns. Each check needs floor voxels under the structure, so a scene whose structure
were flattened onto the ground (or labelled as one surface per column) fails it."""

import collections
import os

import numpy as np
import pytest

from voxtrav_train import crops as cr, labels as lab, volumetric as vol

# Every third support voxel in x and y: a ninth of the labelling time; the structures span 12-30
# voxels, so each check still sees dozens of columns.
STRIDE = 3


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    sim = os.environ.get("VOXTRAV_SIM")
    assert sim and os.access(sim, os.X_OK), "VOXTRAV_SIM must name the voxtrav-sim binary"
    work = str(tmp_path_factory.mktemp("volumetric"))
    return {c.name: lab.read(vol.label(sim, c, work, threads=2, stride=STRIDE)) for c in vol.CASES}


def columns(L):
    """{(ix, iy): [(support top z in metres, c1)] sorted by height} of the evaluated voxels."""
    c1 = lab.aggregate(L, 0)[0]
    out = collections.defaultdict(list)
    for (x, y, z), v, ev in zip(L.support, c1, L.evaluated):
        if ev:
            out[(int(x), int(y))].append((L.origin[2] + (z + 1) * L.resolution, float(v)))
    return {k: sorted(v) for k, v in out.items()}


def floor_under(L, top_z):
    """c1 of the floor voxels (support top at z = 0.1 m: the ground voxel [0, 0.1)) in the columns
    whose highest support voxel has its top at `top_z` (metres; the top of the voxel holding the
    structure's upper surface)."""
    out = []
    for col in columns(L).values():
        if abs(col[-1][0] - top_z) < 0.05 and len(col) >= 2 and abs(col[0][0] - 0.1) < 0.05:
            out.append(col[0][1])
    return np.array(out)


def test_floor_under_the_table_is_traversable(labelled):
    L = labelled["table"]
    floor = floor_under(L, 1.0)  # the top surface at 0.97 m lies in the voxel [0.9, 1.0)
    assert len(floor) >= 30, "support voxels at floor level under the table top"
    assert np.mean(floor > cr.TRAVERSABLE) >= 0.75, floor
    tops = [col[-1] for col in columns(L).values() if abs(col[-1][0] - 1.0) < 0.05]
    assert len(tops) >= len(floor), "the top is a support surface over every such floor voxel"


def test_floor_under_the_low_slab_is_risky_under_the_high_one_not(labelled):
    L = labelled["overhang"]
    low = floor_under(L, 0.8)    # top surfaces at 0.72 m and 0.92 m
    high = floor_under(L, 1.0)
    assert len(low) >= 20 and len(high) >= 20
    assert np.all(low < cr.TRAVERSABLE), low
    assert np.mean(high > cr.TRAVERSABLE) >= 0.6, high


def test_mezzanine_gives_two_support_layers_per_column(labelled):
    L = labelled["mezzanine"]
    two = [col for col in columns(L).values() if len(col) >= 2 and col[-1][0] - col[0][0] > 1.5]
    assert len(two) >= 50, "columns with the floor and the deck 2 m above it"
    floor = np.array([col[0][1] for col in two])
    deck = np.array([col[-1][1] for col in two])
    assert np.mean(floor > cr.TRAVERSABLE) >= 0.75, floor
    assert np.any(deck > cr.TRAVERSABLE), "the deck is a support surface a robot can stand on"


def test_stacked_cells_are_those_under_another_in_their_column():
    cells = np.array([[1, 2, 3], [1, 2, 30], [1, 3, 3], [5, 5, 10], [5, 5, 12], [5, 5, 20]], np.int32)
    below, above = vol.stacked(cells)
    assert below.tolist() == [True, False, False, True, True, False]
    assert above.tolist() == [False, True, False, False, True, True]

"""Label aggregation in the window frame and the crops' window convention."""

import h5py
import numpy as np
import pytest

from voxtrav_train import crops as cr, labels as lab, sparse
from voxtrav_train.native import native


def nan_equal(a, b):
    return np.array_equal(np.isnan(a), np.isnan(b)) and np.allclose(np.nan_to_num(a), np.nan_to_num(b), atol=1e-6)


def test_unrotated_aggregates_equal_the_labeller(patch):
    L = lab.read(patch)
    c1, c18, c4 = lab.aggregate(L, 0)
    with h5py.File(patch) as f:
        assert nan_equal(c1, f["labels_c1"][:])
        assert nan_equal(c18, f["labels_c18"][:])
        assert nan_equal(c4, f["labels_c4"][:])
    assert np.nanmax(c1) > 0.5 and np.nanmin(c1) < 0.5, "the patch must hold both classes"


@pytest.mark.parametrize("shift", [1, 9, 18, 27])
def test_rotated_aggregates_rebin_world_labels(patch, shift):
    L = lab.read(patch)
    w1, w18, w4 = lab.aggregate(L, 0)
    r1, r18, r4 = lab.aggregate(L, shift)
    assert nan_equal(r1, w1)
    assert nan_equal(r18, w18[:, (np.arange(18) + shift) % 18])
    if shift % 9 == 0:  # whole quarter turns map direction bins onto each other
        assert nan_equal(r4, w4[:, (np.arange(4) + shift // 9) % 4])


def test_window_sampling_is_the_runtimes():
    rng = np.random.default_rng(1)
    r = 0.1
    for _ in range(20):
        b = rng.uniform(-300, 300, size=3) + 0.37
        yaw = rng.uniform(-np.pi, np.pi)
        x, y, z0 = cr.window_voxels(b, yaw)
        for i, j, k in rng.integers(0, [80, 80, 40], size=(30, 3)):
            want = native.window_cell_voxel(r, list(b * r), yaw, int(i), int(j), int(k))
            assert (x[i, j], y[i, j], z0 + k) == tuple(want)


def test_crop_invariants(crops, patch):
    L = lab.read(patch)
    for c in cr.load(crops):
        keys = sparse.pack(c.inputs)
        assert np.all(np.diff(keys) > 0), "inputs sorted and unique"
        assert np.all((c.inputs >= 0) & (c.inputs < np.array(cr.WINDOW)))
        assert sparse.member(c.targets, np.sort(keys)).all(), "targets are occupied cells"
        assert not sparse.member(c.ignore, np.sort(sparse.pack(c.targets))).any()
        assert np.all((c.c1 >= 0) & (c.c1 <= 1))
        # Flood fill: every target is traversable or touches a traversable target (26-neighbourhood).
        trav = c.targets[c.c1 >= cr.TRAVERSABLE]
        tk = np.sort(sparse.pack(trav))
        for t in c.targets[c.c1 < cr.TRAVERSABLE]:
            nb = t + np.array([[dx, dy, dz] for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)])
            assert sparse.member(nb, tk).any()
        # Labels are those of the sampled patch voxel, re-binned to the crop's yaw.
        row = cr.PatchCropper(L)
        full = row.crop(c.start, c.shift)
        assert np.array_equal(full.targets, c.targets)
        assert np.allclose(full.c1, c.c1)


def test_augment_keeps_targets_and_order(crops):
    rng = np.random.default_rng(2)
    for c in cr.load(crops):
        a = cr.augment(c, rng, drop_max=0.5, spawn_max=0.1)
        keys = sparse.pack(a)
        assert np.all(np.diff(keys) > 0)
        assert sparse.member(c.targets, keys).all(), "targets are never dropped"
        assert not np.array_equal(a, c.inputs), "augmentation changes the input"

"""Label aggregation in the window frame and the crops' window convention."""

import os
import subprocess

import h5py
import numpy as np
import pytest
from scipy import ndimage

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
        row = cr.PatchCropper(L, inside=False)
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


def test_augment_target_dropout(crops):
    """target_drop_max > 0 drops target cells from the input (they stay the crop's targets); at 0
    the draws and the result are those of the plain augmentation."""
    dropped = 0
    for k, c in enumerate(cr.load(crops)):
        r1, r2 = np.random.default_rng(k), np.random.default_rng(k)
        assert np.array_equal(cr.augment(c, r1), cr.augment(c, r2, target_drop_max=0.0))
        assert r1.random() == r2.random(), "the same draws"
        a = cr.augment(c, np.random.default_rng(100 + k), drop_max=0.0, spawn_max=0.0, target_drop_max=0.9)
        keys = sparse.pack(a)
        assert np.all(np.diff(keys) > 0)
        assert sparse.member(a, np.sort(sparse.pack(c.inputs))).all(), "only drops, no new cells"
        dropped += int((~sparse.member(c.targets, keys)).sum())
        others = c.inputs[~sparse.member(c.inputs, np.sort(sparse.pack(c.targets)))]
        assert sparse.member(others, keys).all(), "with drop_max 0 only target cells go"
    assert dropped > 0, "some target cells were dropped from the inputs"


def test_augment_blind_spot(crops):
    """blind_max_m > 0 hides, in about half the crops, a solid band or disc of the cells below the
    base around it (targets too, which stay targets) and nothing else; at 0 the draws are those
    of the plain augmentation."""
    nx, ny, nz = cr.WINDOW
    res = cr.WINDOW_RESOLUTION_M
    blinded = draws = under = under_gone = inside = inside_gone = 0
    for k, c in enumerate(cr.load(crops)):
        r1, r2 = np.random.default_rng(k), np.random.default_rng(k)
        assert np.array_equal(cr.augment(c, r1), cr.augment(c, r2, blind_max_m=0.0))
        assert r1.random() == r2.random(), "the same draws"
        u = c.inputs[:, 0] + 0.5 - nx / 2
        v = c.inputs[:, 1] + 0.5 - ny / 2
        below = c.inputs[:, 2] < nz // 2
        base = below & (np.abs(u) < 1) & (np.abs(v) < 1)  # the cells right under the base
        for t in range(6):
            draws += 1
            a = cr.augment(c, np.random.default_rng(1000 * k + t), drop_max=0.0, spawn_max=0.0,
                           blind_max_m=0.6)
            keys = np.sort(sparse.pack(a))
            assert sparse.member(a, np.sort(sparse.pack(c.inputs))).all(), "only drops, no new cells"
            gone = ~sparse.member(c.inputs, keys)
            if not gone.any():
                continue
            blinded += 1
            assert below[gone].all(), "nothing at or above the base goes"
            assert np.abs(u[gone]).max() < (0.6 + cr.BLIND_SHIFT_M) / res, "only near the base"
            assert (~sparse.member(c.targets, keys)).any(), "targets the input lacks"
            # a solid hole, not scattered drops: most cells within the hidden cells' extent go
            box = (below & (u > u[gone].min() + 1) & (u < u[gone].max() - 1)
                   & (np.abs(v) < np.abs(v[gone]).max() - 1))
            inside += int(box.sum())
            inside_gone += int((box & gone).sum())
            under += int(base.sum())
            under_gone += int((base & gone).sum())
    assert 0.3 * draws < blinded < 0.7 * draws, f"about half the crops get one ({blinded} of {draws})"
    assert inside > 0 and inside_gone >= 0.75 * inside, f"a solid hole ({inside_gone} of {inside})"
    assert under > 0 and under_gone >= 0.6 * under, f"the ground under the base goes ({under_gone} of {under})"


def test_lift_crop_moves_everything_together(crops):
    """lift_crop moves inputs, targets (with their labels) and ignored cells by the same k, drops
    what leaves the window, keeps every array sorted; lift 0 is the crop itself."""
    nz = cr.WINDOW[2]
    c = cr.load(crops)[0]
    assert cr.lift_crop(c, 0) is c
    for dk in (-2, 1, 3):
        m = cr.lift_crop(c, dk)
        for name in ("inputs", "targets", "ignore"):
            a, b = getattr(c, name), getattr(m, name)
            want = a[(a[:, 2] + dk >= 0) & (a[:, 2] + dk < nz)] + np.array([0, 0, dk])
            assert np.array_equal(b, want), name
            assert len(b) < 2 or np.all(np.diff(sparse.pack(b)) > 0), f"{name} sorted"
        keep = (c.targets[:, 2] + dk >= 0) & (c.targets[:, 2] + dk < nz)
        assert np.array_equal(m.c1, c.c1[keep]) and len(m.c18) == len(m.targets) == len(m.c4)
    top = c.inputs[:, 2].max()
    assert len(cr.lift_crop(c, nz - top).inputs) < len(c.inputs), "cells leave at the top"


def synthetic_patch(nx=140, ny=130):
    """A flat patch without labelling: ground at z = 2 plus a solid 1 m cube; every ground voxel a
    traversable support voxel."""
    occ = np.zeros((nx, ny, 30), bool)
    occ[:, :, 2] = True
    occ[60:70, 60:70, 3:13] = True  # a solid block, as the labeller voxelizes objects
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    free = ~occ[gx, gy, 3]
    support = np.stack([gx[free], gy[free], np.full(free.sum(), 2)], axis=1).astype(np.int32)
    top = np.argwhere(occ[60:70, 60:70, 12]) + [60, 60]
    support = np.concatenate([support, np.c_[top, np.full(len(top), 12)].astype(np.int32)])
    n, h = len(support), 36
    return lab.PatchLabels(path="synthetic", occupancy=occ, origin=np.zeros(3), resolution=0.1, support=support,
                           evaluated=np.ones(n, bool), pose_status=np.zeros((n, h), np.uint8),
                           successes=np.ones((n, h, 6), np.uint8), trials=1, source="synthetic")


def test_surface_keeps_what_a_sensor_can_see():
    occ = np.zeros((14, 14, 12), bool)
    occ[:, :, 1] = True             # ground shell
    occ[2:7, 2:7, 2:7] = True       # a block resting on it
    occ[9:12, 9:12, 6:9] = True     # a floating block
    s = cr.surface(occ)
    assert s[8, 8, 1] and s[0, 0, 1], "open ground is kept"
    assert not s[2:7, 2:7, 1].any(), "the ground under the resting block is hidden"
    assert s[2:7, 2:7, 6].all(), "its top is kept"
    assert not s[3:6, 3:6, 2:6].any(), "its interior and the middle of its underside are hidden"
    assert s[2, 4, 3] and s[6, 4, 3], "its sides are kept"
    assert s[9:12, 9:12, 6:9].sum() == 26, "a floating 3^3 block shows all but its centre"
    assert s[9:12, 9:12, 1].all(), "the ground under a floating block is seen"


def test_inside_crops_stay_on_the_patch_and_see_surfaces():
    L = synthetic_patch()
    inside = cr.PatchCropper(L)
    starts = inside.starts()
    X, Y, _ = L.occupancy.shape
    sx, sy = L.support[starts, 0], L.support[starts, 1]
    assert len(starts) and sx.min() >= 40 and sx.max() < X - 40 and sy.min() >= 40 and sy.max() < Y - 40
    got = inside.sample(40, np.random.default_rng(5), min_targets=30)
    assert len(got) >= 20
    for c in got:
        sv = L.support[c.start].astype(np.float64)
        b = np.array([sv[0] + 0.5, sv[1] + 0.5, sv[2] + 1.0 + cr.NOMINAL_HEIGHT_M / L.resolution])
        x, y, _ = cr.window_voxels(b, 2.0 * np.pi * c.shift / L.headings)
        assert x.min() >= 0 and x.max() < X and y.min() >= 0 and y.max() < Y, "window off the patch"
        keys = np.sort(sparse.pack(c.inputs))
        assert sparse.member(c.targets, keys).all(), "targets are surface voxels"
    # The block's interior is in the solid crops' inputs but never in the surface crops'.
    solid = cr.PatchCropper(L, input_mode="solid")
    for c in got[:5]:
        s = solid.crop(c.start, c.shift)
        assert len(s.inputs) > len(c.inputs)
        assert np.array_equal(s.targets, c.targets) and np.allclose(s.c1, c.c1)
    # A start near the edge is refused at a yaw whose window would leave the patch.
    edge_row = int(np.flatnonzero((L.support[:, 0] == 45) & (L.support[:, 1] == 65))[0])
    assert inside.crop(edge_row, 0) is not None and inside.crop(edge_row, 4) is None
    assert cr.PatchCropper(L, inside=False).crop(edge_row, 4) is not None


def test_crop_stream_is_deterministic():
    L = synthetic_patch()
    stream = cr.CropStream([cr.PatchCropper(L)], min_targets=30)
    a = [stream.next(np.random.default_rng(7)) for _ in range(3)]
    b = [stream.next(np.random.default_rng(7)) for _ in range(3)]
    assert cr.digest(a) == cr.digest(b)
    r = np.random.default_rng(8)
    assert cr.digest([stream.next(r) for _ in range(3)]) != cr.digest(a)


def test_scene_of_another_patch_is_refused(patch, tmp_path):
    from voxtrav_train import scenes
    other = tmp_path / "other.scene"
    subprocess.run([os.environ["VOXTRAV_SIM"], "terrain", "--seed", "6", "--size", "7",
                    "--min-objects", "150", "--max-objects", "400", "--out", str(other)], check=True,
                   stdout=subprocess.DEVNULL)
    assert not scenes.matches(os.environ["VOXTRAV_SIM"], str(other), patch)


def test_lidar_crops_see_the_labelled_surfaces(patch, scene):
    L = lab.read(patch)
    geo = cr.PatchCropper(L, inside=False)
    lid = cr.PatchCropper(L, "lidar", inside=False, scene=scene)
    again = cr.PatchCropper(L, "lidar", inside=False, scene=scene)
    rng = np.random.default_rng(3)
    starts = geo.starts()
    compared = 0
    for _ in range(12):
        s, shift = int(rng.choice(starts)), int(rng.integers(L.headings))
        g, c = geo.crop(s, shift), lid.crop(s, shift)
        if g is None or c is None:
            continue
        compared += 1
        assert cr.digest([c]) == cr.digest([again.crop(s, shift)])  # noise seeded by the pose
        inputs = set(map(tuple, c.inputs))
        assert len(inputs) == len(c.inputs) and (np.diff(sparse.pack(c.inputs)) > 0).all()
        # Every target was scanned; the geometry's targets the scan missed are ignored instead.
        targets, gt = set(map(tuple, c.targets)), set(map(tuple, g.targets))
        assert targets <= inputs and targets <= gt
        missed = gt - targets
        assert missed <= set(map(tuple, c.ignore)) and not (missed & inputs)
        # What the LiDAR puts in the map is the labelled geometry's surface, up to one voxel of
        # range noise and voxel boundaries, and not all of it (occlusion, the dome's pattern).
        # Compared where the window samples the label grid (one voxel in from its edges: the 7 m
        # patch is smaller than the window, and the scene's objects reach past the grid).
        surf = np.zeros(cr.WINDOW, bool)
        surf[tuple(g.inputs.T)] = True
        near = ndimage.binary_dilation(surf, structure=np.ones((3, 3, 3), bool))
        sv = L.support[s].astype(np.float64)
        b = np.array([sv[0] + 0.5, sv[1] + 0.5, sv[2] + 1.0 + cr.NOMINAL_HEIGHT_M / L.resolution])
        x, y, z0 = cr.window_voxels(b, 2.0 * np.pi * shift / L.headings)
        X, Y, Z = L.occupancy.shape
        on_grid = (x >= 1) & (x < X - 1) & (y >= 1) & (y < Y - 1)
        i, j, k = c.inputs.T
        inner = on_grid[i, j] & (z0 + k >= 1) & (z0 + k < Z - 1)
        assert inner.sum() > 500
        assert near[i[inner], j[inner], k[inner]].mean() > 0.95
        assert len(c.inputs) < 0.9 * len(g.inputs)
    assert compared >= 4


def test_lidar_mode_needs_its_scene(patch, scene):
    L = lab.read(patch)
    with pytest.raises(ValueError):
        cr.PatchCropper(L, "lidar")
    with pytest.raises(ValueError):
        cr.PatchCropper(L, "surface", scene=scene)

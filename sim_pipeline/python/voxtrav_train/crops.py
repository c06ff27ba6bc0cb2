"""Training crops: the robot-centric 80 x 80 x 40 window around a labelled start pose, in exactly
the runtime's window convention (runtime/include/voxtrav/runtime/map/window.hpp), with targets.

Sampling (double precision, as the runtime): with b = base position in voxel units of the patch
grid (patch voxel (x, y, z) covers [x, x + 1) in these units; the patch origin is a multiple of the
resolution, so this is the map's voxel grid up to a shift), window cell (i, j, k) samples
    x = floor(b.x + cos(yaw) u - sin(yaw) v),  y = floor(b.y + sin(yaw) u + cos(yaw) v),
    z = floor(b.z + 0.5 - nz / 2) + k,         u = i + 0.5 - nx / 2,  v = j + 0.5 - ny / 2.
The base stands NOMINAL_HEIGHT_M above the top of its support voxel. Crop yaws are whole heading
steps (10 deg for 36 headings) so the orientation (c18) and motion-direction (c4) labels can be
re-binned exactly into the window frame (labels.aggregate).

Inputs (`input_mode`): "surface" (default) keeps the occupied voxels with a free 6-neighbour, i.e.
the voxels a surface passes through, as in the paper and as a LiDAR sees the world (the labeller
voxelizes solids, so the interior of an object is occupied in the label file; labels still come
from that geometry); "solid" keeps every occupied voxel (the crops of models trained before
surface inputs existed); "lidar" (beyond the paper) takes the input cells from what the robot's own
sensors put in the runtime's map on arriving at the start pose (_voxtrav_native.LidarWindow,
sim_pipeline/include/voxtrav/sim/inputs/lidar_window.hpp: the LiDAR simulator's two domes over
several sweeps into an OccupancyMap with the daemon's settings, cut by the runtime's window
extractor) out of the patch's scene file (`voxtrav-sim terrain` with the label file's generation
arguments), with noise seeded by (start, yaw) so a crop is the same every time. Support voxels have
free space above, so in the geometry modes every target is a surface voxel; in "lidar" the targets
the scan did not see are moved to `ignore` (the network cannot answer where the map holds nothing,
and the runtime publishes nothing there), and scanned cells that are not labelled surface are
negatives like every other input.

Start poses (`inside`, default on): only windows that lie wholly on the patch are cut, so no crop
sees the patch's edge as a cliff into nothing. Real maps (the test building) pass inside=False:
their edge is where the scan ended, as on the robot.

Targets: labelled cells (evaluated support voxels) connected to the start cell through traversable
labelled cells (c1 >= TRAVERSABLE, 26-neighbourhood flood fill), plus the labelled cells touching
that region (its frontier, usually the risky ones). Every other occupied cell is a negative of the
pruning heads. Unevaluated support cells are `ignore`: masked out of the losses and the metric.
"""

from __future__ import annotations

import dataclasses
import os
from typing import List, Optional

import numpy as np
from scipy import ndimage

from . import labels as lab
from .constants import NOMINAL_HEIGHT_M, WINDOW, WINDOW_CELLS, WINDOW_RESOLUTION_M

MAX_VOXELS = WINDOW_CELLS  # every cell of the window occupied (the executor's capacity)
TRAVERSABLE = 0.5
# augment's blind spot: the smallest half-width drawn (metres), the largest shift of its centre
# along the heading (metres) and the largest fraction of the hidden cells that stays in the input.
# Measured with the default domes on flat ground (LidarWindow, 5 sweeps): standing, the ground at
# -0.2 m < u < 0.5 m is never seen; walking in at 0.5 m/s, -0.2 m < u < 0.2 m.
BLIND_MIN_M = 0.2
BLIND_SHIFT_M = 0.2
BLIND_KEEP_MAX = 0.3


@dataclasses.dataclass
class Crop:
    inputs: np.ndarray    # int32 [n, 3] occupied window cells, sorted (i, j, k)
    targets: np.ndarray   # int32 [m, 3] sorted
    c1: np.ndarray        # float32 [m]
    c18: np.ndarray       # float32 [m, 18] (NaN = undefined channel)
    c4: np.ndarray        # float32 [m, 4]
    ignore: np.ndarray    # int32 [q, 3] sorted
    patch: str = ""
    start: int = -1       # support row of the start pose
    shift: int = 0        # yaw in heading steps

    def labels(self, channels: int) -> np.ndarray:
        return {1: self.c1[:, None], 18: self.c18, 4: self.c4}[channels]


def window_voxels(b: np.ndarray, yaw: float):
    """Patch voxel (x [nx, ny], y [nx, ny], z0) sampled by every window column (i, j)."""
    nx, ny, nz = WINDOW
    i = np.arange(nx, dtype=np.float64)[:, None] + 0.5 - nx / 2
    j = np.arange(ny, dtype=np.float64)[None, :] + 0.5 - ny / 2
    c, s = np.cos(yaw), np.sin(yaw)
    x = np.floor(b[0] + c * i - s * j).astype(np.int64)
    y = np.floor(b[1] + s * i + c * j).astype(np.int64)
    z0 = int(np.floor(b[2] + 0.5 - nz / 2))
    return x, y, z0


INPUT_MODES = ("surface", "solid", "lidar")
LIDAR_SWEEPS = 5             # sweeps integrated per lidar crop (10 Hz)
LIDAR_APPROACH_MPS = 0.5     # the robot walks to the start pose at this speed


def surface(occ: np.ndarray) -> np.ndarray:
    """Occupied voxels of a [x, y, z] grid with at least one free 6-neighbour, the space below each
    column's lowest occupied voxel counting as solid (it is under the ground: the labeller's
    ground is a one-voxel shell, so without this the ground under every object would count as
    seen). Outside the grid counts as free."""
    underground = np.cumsum(occ, axis=2) == 0
    inner = ndimage.binary_erosion(occ | underground, structure=ndimage.generate_binary_structure(3, 1),
                                   border_value=0)
    return occ & ~inner


class PatchCropper:
    """Cuts crops out of one label file. Holds the patch volumes (allocates at construction)."""

    def __init__(self, L: lab.PatchLabels, input_mode: str = "surface", inside: bool = True,
                 scene: Optional[str] = None):
        if input_mode not in INPUT_MODES:
            raise ValueError(f"input_mode {input_mode!r} is not one of {INPUT_MODES}")
        if (input_mode == "lidar") != (scene is not None):
            raise ValueError("input_mode 'lidar' needs the patch's scene file, and only it takes one")
        self.L = L
        self.input_mode = input_mode
        self.inside = inside
        self.occ = L.occupancy if input_mode == "solid" else surface(L.occupancy)
        self.lidar = None
        if scene is not None:
            from .native import native
            self.lidar = native.LidarWindow(scene, LIDAR_SWEEPS, LIDAR_APPROACH_MPS)
        self.index = np.full(L.occupancy.shape, -1, dtype=np.int32)
        s = L.support
        self.index[s[:, 0], s[:, 1], s[:, 2]] = np.arange(len(s), dtype=np.int32)
        self.c1_world = lab.aggregate(L, 0)[0]

    def starts(self) -> np.ndarray:
        """Support rows a robot can start from: evaluated and traversable (and, with `inside`, at
        least half a window, 40 voxels, from the patch's x and y edges: no yaw fits closer)."""
        ok = self.L.evaluated & (self.c1_world >= TRAVERSABLE)
        if self.inside:
            X, Y, _ = self.L.occupancy.shape
            half = WINDOW[0] // 2
            sx, sy = self.L.support[:, 0], self.L.support[:, 1]
            ok &= (sx >= half) & (sx < X - half) & (sy >= half) & (sy < Y - half)
        return np.flatnonzero(ok)

    def window(self, start: int, shift: int):
        """(occupied [80, 80, 40] bool input cells, [80, 80, 40] support row of every occupied cell
        or -1, z0) of the window of a robot standing on support row `start` turned by `shift`
        heading steps; None where `inside` is on and the window leaves the patch."""
        L = self.L
        nz = WINDOW[2]
        yaw = 2.0 * np.pi * shift / L.headings
        sv = L.support[start].astype(np.float64)
        b = np.array([sv[0] + 0.5, sv[1] + 0.5, sv[2] + 1.0 + NOMINAL_HEIGHT_M / L.resolution])
        x, y, z0 = window_voxels(b, yaw)
        X, Y, Z = L.occupancy.shape
        zs = z0 + np.arange(nz)
        inside_xy = (x >= 0) & (x < X) & (y >= 0) & (y < Y)
        if self.inside and not inside_xy.all():
            return None
        inside_z = (zs >= 0) & (zs < Z)
        xs, ys = np.clip(x, 0, X - 1), np.clip(y, 0, Y - 1)
        zc = np.clip(zs, 0, Z - 1)
        mask = inside_xy[:, :, None] & inside_z[None, None, :]
        occ = self.occ[xs[:, :, None], ys[:, :, None], zc[None, None, :]] & mask
        row = np.where(mask, self.index[xs[:, :, None], ys[:, :, None], zc[None, None, :]], -1)
        return occ, np.where(occ, row, -1), z0

    def crop(self, start: int, shift: int) -> Optional[Crop]:
        L = self.L
        nx, ny, nz = WINDOW
        w = self.window(start, shift)
        if w is None:
            return None
        occ, row, z0 = w
        sv = L.support[start].astype(np.float64)
        cells = np.argwhere(row >= 0)
        rows = row[row >= 0]
        if len(rows) == 0:
            return None
        # c1 does not depend on the yaw: the world-frame aggregate decides the flood fill, and only
        # the selected targets are re-binned for c18 / c4 below.
        c1 = self.c1_world[rows]
        known = ~np.isnan(c1)
        vol_known = np.zeros(WINDOW, bool)
        vol_known[tuple(cells[known].T)] = True
        trav = np.zeros(WINDOW, bool)
        tk = known & (c1 >= TRAVERSABLE)
        trav[tuple(cells[tk].T)] = True
        # The start cell: a window cell sampling the start voxel, else the nearest traversable one.
        at = np.flatnonzero(rows == start)
        if len(at) and trav[tuple(cells[at[0]])]:
            seed = cells[at[0]]
        else:
            cand = cells[tk]
            if len(cand) == 0:
                return None
            centre = np.array([nx / 2 - 0.5, ny / 2 - 0.5, sv[2] - z0])
            d = np.abs(cand - centre).max(axis=1)
            if d.min() > 2.5:
                return None
            seed = cand[np.argmin(d)]
        comp, _ = ndimage.label(trav, structure=np.ones((3, 3, 3), bool))
        region = comp == comp[tuple(seed)]
        reached = (ndimage.binary_dilation(region, structure=np.ones((3, 3, 3), bool)) & vol_known) | region
        sel = known & reached[tuple(cells.T)]
        ignore = cells[~known]
        inputs = np.argwhere(occ).astype(np.int32)  # argwhere is lexicographic: sorted (i, j, k)
        if self.lidar is not None:
            inputs = self.lidar_inputs(start, shift)
            seen = np.zeros(WINDOW, bool)
            seen[tuple(inputs.T)] = True
            unseen = sel & ~seen[tuple(cells.T)]
            ignore = np.concatenate([ignore, cells[unseen]])
            ignore = ignore[np.lexsort(ignore.T[::-1])] if len(ignore) else ignore
            sel &= ~unseen
            if not sel.any():
                return None
        t1, c18, c4 = lab.aggregate(L, shift, rows[sel])
        return Crop(inputs=inputs, targets=cells[sel].astype(np.int32), c1=t1, c18=c18,
                    c4=c4, ignore=ignore.astype(np.int32), patch=L.path, start=int(start),
                    shift=int(shift))

    def lidar_inputs(self, start: int, shift: int) -> np.ndarray:
        """The window cells (int32 [n, 3], sorted) the robot's LiDARs and map hold on arriving at
        support row `start` turned by `shift` heading steps; noise seeded by (start, shift)."""
        L = self.L
        sv = L.support[start].astype(np.float64)
        b = np.array([sv[0] + 0.5, sv[1] + 0.5, sv[2] + 1.0 + NOMINAL_HEIGHT_M / L.resolution])
        p = np.asarray(L.origin, np.float64) + L.resolution * b  # metres, the scene's frame
        seed = int(start) * L.headings + int(shift)
        return self.lidar.sample(p.tolist(), 2.0 * np.pi * shift / L.headings, seed)

    def sample(self, count: int, rng: np.random.Generator, min_targets: int = 50) -> List[Crop]:
        """Up to `count` crops at random traversable start poses and random whole-step yaws
        (at most 10 * count tries; deterministic given the generator's state)."""
        starts = self.starts()
        out: List[Crop] = []
        tries = 0
        while len(out) < count and tries < 10 * count and len(starts):
            tries += 1
            c = self.crop(int(rng.choice(starts)), int(rng.integers(self.L.headings)))
            if c is not None and len(c.targets) >= min_targets:
                out.append(c)
        return out


class CropStream:
    """Crops drawn on the fly from several patches: each draw picks a patch uniformly, then a start
    pose and yaw (PatchCropper.sample). Deterministic given the generator passed to next()."""

    def __init__(self, croppers: List[PatchCropper], min_targets: int = 50):
        self.croppers = [c for c in croppers if len(c.starts())]
        if not self.croppers:
            raise ValueError(f"no start poses in {[c.L.path for c in croppers]}")
        self.min_targets = min_targets

    @classmethod
    def from_files(cls, paths: List[str], input_mode: str = "surface", inside: bool = True,
                   min_targets: int = 50, scenes: Optional[str] = None) -> "CropStream":
        """`scenes`: the directory of the patches' scene files (input_mode "lidar" only)."""
        return cls([PatchCropper(lab.read(p), input_mode, inside, scene_path(scenes, p))
                    for p in paths], min_targets)

    def next(self, rng: np.random.Generator, tries: int = 100) -> Crop:
        """One crop; a draw fails only where the reached region is under min_targets (RuntimeError
        after `tries` rounds of 10 failed draws)."""
        for _ in range(tries):
            got = self.croppers[int(rng.integers(len(self.croppers)))].sample(1, rng, self.min_targets)
            if got:
                return got[0]
        raise RuntimeError(f"no crop with {self.min_targets} targets in {10 * tries} draws")


def scene_path(scenes: Optional[str], label_path: str) -> Optional[str]:
    """<scenes>/<label file stem>.scene (None without a scenes directory)."""
    if scenes is None:
        return None
    return os.path.join(scenes, os.path.splitext(os.path.basename(label_path))[0] + ".scene")


def augment(c: Crop, rng: np.random.Generator, drop_max: float = 0.1,
            spawn_max: float = 0.02, target_drop_max: float = 0.0,
            blind_max_m: float = 0.0) -> np.ndarray:
    """Augmented input cells: a random fraction (up to drop_max) of the occupied cells that are not
    targets is dropped, and up to spawn_max * n "surface imperfections" are spawned in free cells
    next to occupied ones. Target cells stay in the input unless target_drop_max > 0: then a
    random fraction (up to target_drop_max) of them is dropped from the input too (they stay
    targets: the network learns to generate floor it does not see, as on a LiDAR's sparse ground).
    With blind_max_m > 0, half the crops get the robot's blind spot: the ground a standing robot's
    body hides from its own LiDARs. Of the cells below the base (k < nz / 2), those in a band
    across the window (|u - u0| < r, every v: between the default front and back domes, whose
    hemispheres end at planes across the heading near the base) or, in a quarter of the crops,
    in a disc (u - u0)^2 + v^2 < r^2 (a single mast LiDAR's ring) leave the input, targets
    included (they stay targets), except a random fraction up to BLIND_KEEP_MAX of them (the
    scattered returns that get through); r ~ U(BLIND_MIN_M, blind_max_m), u0 ~ U(-BLIND_SHIFT_M,
    BLIND_SHIFT_M) (how far the robot walked in before it stopped). With target_drop_max == 0 and
    blind_max_m == 0 the random draws are exactly those of the plain augmentation, so runs without
    them resume bit for bit. Returns sorted unique int32 [n', 3]."""
    from .sparse import member, pack, unpack
    inp = c.inputs
    tkeys = np.sort(pack(c.targets))
    protected = member(inp, tkeys)
    drop = (rng.random(len(inp)) < rng.uniform(0, drop_max)) & ~protected
    if target_drop_max > 0:
        drop |= (rng.random(len(inp)) < rng.uniform(0, target_drop_max)) & protected
    kept = inp[~drop]
    n_spawn = int(rng.uniform(0, spawn_max) * len(inp))
    if n_spawn:
        base = inp[rng.integers(len(inp), size=n_spawn)]
        step = rng.integers(-1, 2, size=(n_spawn, 3))
        new = base + step
        ok = np.all((new >= 0) & (new < np.array(WINDOW)), axis=1)
        kept = np.concatenate([kept, new[ok].astype(np.int32)])
    if blind_max_m > 0 and rng.random() < 0.5:
        r = rng.uniform(BLIND_MIN_M, blind_max_m) / WINDOW_RESOLUTION_M  # cells
        u0 = rng.uniform(-BLIND_SHIFT_M, BLIND_SHIFT_M) / WINDOW_RESOLUTION_M
        disc = rng.random() < 0.25
        nx, ny, nz = WINDOW
        du = kept[:, 0] + 0.5 - nx / 2 - u0
        dv = kept[:, 1] + 0.5 - ny / 2
        near = (du * du + dv * dv < r * r) if disc else (np.abs(du) < r)
        hidden = near & (kept[:, 2] < nz // 2)
        hidden &= rng.random(len(kept)) >= rng.uniform(0, BLIND_KEEP_MAX)
        kept = kept[~hidden]
    return unpack(np.unique(pack(kept)))


def lift(cells: np.ndarray, dk: int) -> np.ndarray:
    """Window cells (int32 [n, 3], sorted) moved by dk cells along k; cells that leave the window
    are gone (the order stays sorted)."""
    out = cells + np.array([0, 0, dk], np.int32)
    return out[(out[:, 2] >= 0) & (out[:, 2] < WINDOW[2])]


def lift_crop(c: Crop, dk: int) -> Crop:
    """The crop as a robot whose base stands dk cells lower above its ground sees it (everything
    moved up by dk cells in the window; what leaves the window is gone, with its labels). The
    labels stand at the nominal base height (NOMINAL_HEIGHT_M) and the window is cut at it, so
    without this the ground under the robot is always in the same window layer; a robot's base
    height varies with its gait and stance (the demo walks at 0.5 m), and the network must not
    depend on it."""
    if dk == 0:
        return c
    t = c.targets + np.array([0, 0, dk], np.int32)
    keep = (t[:, 2] >= 0) & (t[:, 2] < WINDOW[2])
    return dataclasses.replace(c, inputs=lift(c.inputs, dk), targets=t[keep],
                               c1=c.c1[keep], c18=c.c18[keep], c4=c.c4[keep],
                               ignore=lift(c.ignore, dk))


def save(path: str, crops: List[Crop]) -> None:
    """All crops of a list in one .npz (arrays concatenated, with per-crop offsets)."""
    d = {}
    for name in ("inputs", "targets", "ignore"):
        d[name] = np.concatenate([getattr(c, name).reshape(-1, 3) for c in crops]).astype(np.int32)
        d[name + "_off"] = np.concatenate([[0], np.cumsum([len(getattr(c, name)) for c in crops])])
    d["c1"] = np.concatenate([c.c1 for c in crops]).astype(np.float32)
    d["c18"] = np.concatenate([c.c18 for c in crops]).astype(np.float32)
    d["c4"] = np.concatenate([c.c4 for c in crops]).astype(np.float32)
    d["start"] = np.array([c.start for c in crops])
    d["shift"] = np.array([c.shift for c in crops])
    d["patch"] = np.array([c.patch for c in crops])
    np.savez_compressed(path, **d)


def digest(crops: List[Crop]) -> str:
    """SHA-256 of a crop list's content (every array's bytes in a fixed order; not the .npz bytes,
    whose zip container is not canonical), for shipping digests instead of data."""
    import hashlib
    h = hashlib.sha256()
    for c in crops:
        for a in (c.inputs, c.targets, c.c1, c.c18, c.c4, c.ignore):
            a = np.ascontiguousarray(a)
            h.update(str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
        h.update(f"{c.start},{c.shift}".encode())
    return h.hexdigest()


def load(path: str) -> List[Crop]:
    with np.load(path) as z:  # every z[name] decompresses anew: read each array once
        d = {name: z[name] for name in z.files}
    out = []
    io, to, go = d["inputs_off"], d["targets_off"], d["ignore_off"]
    for k in range(len(io) - 1):
        t = slice(to[k], to[k + 1])
        out.append(Crop(inputs=d["inputs"][io[k]:io[k + 1]], targets=d["targets"][t], c1=d["c1"][t],
                        c18=d["c18"][t], c4=d["c4"][t], ignore=d["ignore"][go[k]:go[k + 1]],
                        patch=str(d["patch"][k]), start=int(d["start"][k]), shift=int(d["shift"][k])))
    return out

"""Volumetric cases: hand-made scenes that a 2.5D elevation map gets wrong, labelled, cropped and
rendered like the evaluation crops.

    /usr/bin/python3 -m voxtrav_train.volumetric --models models/voxtrav.vxw models/voxtrav_fp32.vxw \
        --sim build/release/sim_pipeline/voxtrav-sim --out docs/training/renders [--work DIR]

Scenes (CASES; world frame, metres, +z up, flat ground z = 0 on a 10 x 10 m patch centred on the
origin, anymal_c with its top 0.55 m above the ground):
  table      a table, top surface at 0.97 m on four legs: the floor under it is traversable, the
             top is a second support surface above it;
  overhang   two slabs side by side: the low one's underside at 0.38 m (the robot cannot pass, the
             floor under it is risky), the high one's at 0.82 m (it can). The low slab is 0.34 m
             thick: its top (0.72 m) lies above where the labeller's foot rays start (0.5 m above
             the support voxel's top, StartPoseOptions::step_search). Under a thinner low slab
             (top below 0.6 m) the rays of a floor voxel hit the slab's top, so the floor voxel is
             labelled as a pose standing on the slab: traversable where the slab is wide enough;
  mezzanine  a 3 x 3 m slab, top surface at 2.03 m on four posts, reached by nothing: floor and
             slab top are two support layers in the same columns of one window.
Each scene is written as a `voxtrav-scene 1` file and labelled with the training recipe's
kinematic settings (`label --backend kinematic --headings 36 --trials 1`, scripts/train-default).
One crop per scene is cut by crops.PatchCropper, the code path of voxtrav_train.dataset (surface
inputs, window wholly on the patch), at yaw 0 (window i = world +x, j = world +y) from the
traversable floor voxel nearest the scene's start point, which lies under or beside the
structure so the window is centred on it.

Per scene the first --models file is rendered to <out>/volumetric_<scene>.png: the top views of
evaluate.render (input height, label, prediction), then per side slice (a window column j, an
x-z plane through the structure) the input occupancy, the label and the prediction, in the same
colour scale (blue safe, red risky). Per scene and model one JSON line on stdout:
  rmse, tp, fp, fn    the paper's metric on the crop (metric.rmse_terms, as evaluate.rmse);
  labelled            evaluated support voxels in the window (targets or not);
  stacked             labelled voxels with another labelled voxel above them in the same window
                      column: what a 2.5D elevation map, one surface per column, cannot hold;
  stacked_targets     how many of those are targets of the crop;
  stacked_kept        how many of those the model keeps;
  rmse_stacked        the paper's metric restricted to the stacked voxels (a stacked target
                      counts as TP or FN, a kept stacked non-target as FP);
  over, over_c1       labelled voxels with another labelled voxel below them (the upper
                      surface: table top, slab tops, mezzanine) and their mean label c1;
  over_targets        how many of those are targets (0 where nothing connects them to the start);
  over_kept           how many of those the model keeps (false positives where not targets).
The side views' label panels draw the labelled voxels that are not targets faintly, at their own
c1 (the upper surfaces are support voxels with labels, but not reached from the start).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
from typing import List, Optional, Tuple

import numpy as np

from . import crops as cr
from . import labels as lab
from . import metric
from .constants import SHAPE_BOX, SHAPE_CYLINDER, TYPE_LOW_CEILING, TYPE_TABLE

PATCH_M = 10.0       # patch edge, metres (a window, 8 m, fits wholly on it around the origin)
GROUND_SPACING = 0.5  # heightfield vertex spacing, metres (the ground is flat: any spacing)
# Objects carry terrain.hpp's ObjectType (diagnostics only) and Shape: TYPE_*, SHAPE_* (constants).


@dataclasses.dataclass(frozen=True)
class Part:
    shape: int                           # SHAPE_BOX or SHAPE_CYLINDER (axis along z)
    centre: Tuple[float, float, float]   # world metres
    size: Tuple[float, float, float]     # box: full edges; cylinder: (radius, height, 0)


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    title: str
    objects: Tuple[Tuple[int, Tuple[Part, ...]], ...]  # (ObjectType, parts) per object
    start: Tuple[float, float]                          # crop start point on the floor, world metres
    slices: Tuple[Tuple[float, str], ...]               # side slices: (world y, metres; caption)


def _slab(x0, x1, y0, y1, z0, z1) -> Part:
    """Box spanning [x0, x1] x [y0, y1] x [z0, z1], metres."""
    return Part(SHAPE_BOX, ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (x1 - x0, y1 - y0, z1 - z0))


def _posts(x0, x1, y0, y1, z1, r=0.05) -> Tuple[Part, ...]:
    """Four cylinders of radius r from just above the ground (0.005 m, so they occupy no voxel
    below the ground's) to z1, inset by r at the corners of [x0, x1] x [y0, y1]."""
    h = z1 - 0.005
    return tuple(Part(SHAPE_CYLINDER, (x, y, 0.005 + h / 2), (r, h, 0.0))
                 for x in (x0 + r, x1 - r) for y in (y0 + r, y1 - r))


def _table() -> Case:
    top = _slab(-1.2, 1.2, -0.8, 0.8, 0.92, 0.97)
    return Case("table", "table, top at 0.97 m: floor under it traversable, top a second surface",
                ((TYPE_TABLE, (top,) + _posts(-1.2, 1.2, -0.8, 0.8, 0.92, r=0.04)),),
                start=(0.0, 0.0), slices=((0.0, "through the table"), (0.76, "through two legs")))


def _overhang() -> Case:
    low = _slab(-1.5, 1.5, -1.8, -0.6, 0.38, 0.72)
    high = _slab(-1.5, 1.5, 0.6, 1.8, 0.82, 0.92)
    return Case("overhang", "low slab (underside 0.38 m, y < 0) beside a high one (0.82 m, y > 0)",
                ((TYPE_LOW_CEILING, (low,) + _posts(-1.5, 1.5, -1.8, -0.6, 0.38)),
                 (TYPE_LOW_CEILING, (high,) + _posts(-1.5, 1.5, 0.6, 1.8, 0.82))),
                start=(0.0, 0.0), slices=((-1.2, "through the low slab"), (1.2, "through the high slab")))


def _mezzanine() -> Case:
    deck = _slab(-1.5, 1.5, -1.5, 1.5, 1.88, 2.03)
    return Case("mezzanine", "mezzanine, top at 2.03 m, reached by nothing: two levels in one window",
                ((TYPE_LOW_CEILING, (deck,) + _posts(-1.5, 1.5, -1.5, 1.5, 1.88, r=0.08)),),
                start=(0.0, 0.0), slices=((0.0, "through the mezzanine"),))


CASES = (_table(), _overhang(), _mezzanine())


def scene_text(case: Case) -> str:
    """The case as a `voxtrav-scene 1` file (sim_pipeline/src/terrain/terrain.cpp, FormatScene's
    layout; numbers in hexadecimal floating point as that writer uses)."""
    h = float.hex
    n = int(round(PATCH_M / GROUND_SPACING)) + 1
    lines = ["voxtrav-scene 1", "seed 0", f"size {h(PATCH_M)} {h(PATCH_M)}",
             f"ground {h(-PATCH_M / 2)} {h(-PATCH_M / 2)} {h(GROUND_SPACING)} {n} {n}"]
    lines += [" ".join([h(0.0)] * n)] * n
    objs, prims = [], []
    for k, (otype, parts) in enumerate(case.objects):
        lo = np.min([np.subtract(p.centre, _half(p)) for p in parts], axis=0)
        hi = np.max([np.add(p.centre, _half(p)) for p in parts], axis=0)
        pos = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0)
        diam = float(np.linalg.norm(hi - lo))
        objs.append(" ".join([str(otype)] + [h(float(v)) for v in (*pos, 0.0, 1.0, diam, 0.0)] +
                             [str(len(prims)), str(len(parts))]))
        for p in parts:
            prims.append(" ".join([str(p.shape), str(k)] + [h(float(v)) for v in p.centre] +
                                  [h(float(v)) for v in (1, 0, 0, 0, 1, 0, 0, 0, 1)] +
                                  [h(float(v)) for v in p.size]))
    lines += [f"objects {len(objs)}"] + objs + [f"primitives {len(prims)}"] + prims + ["end"]
    return "\n".join(lines) + "\n"


def _half(p: Part) -> np.ndarray:
    """Half extents of an axis-aligned part, metres."""
    if p.shape == SHAPE_BOX:
        return np.asarray(p.size) / 2
    return np.array([p.size[0], p.size[0], p.size[1] / 2])


def label(sim: str, case: Case, work: str, threads: int = 2, stride: int = 1) -> str:
    """Writes <work>/<name>.scene, labels it with the recipe's kinematic settings into
    <work>/<name>.h5 and returns that path. stride > 1 labels every stride-th support voxel in x
    and y only (`label --stride`, for tests: the same geometry and limits, but the randomized
    trials are seeded by the voxel's index in the thinned list, so values differ slightly)."""
    os.makedirs(work, exist_ok=True)
    scene = os.path.join(work, case.name + ".scene")
    with open(scene, "w") as f:
        f.write(scene_text(case))
    out = os.path.join(work, case.name + ".h5")
    subprocess.run([sim, "label", "--scene", scene, "--backend", "kinematic", "--headings", "36",
                    "--trials", "1", "--stride", str(stride), "--threads", str(threads), "--quiet",
                    "--out", out], check=True, stdout=subprocess.DEVNULL)
    return out


def world_index(L: lab.PatchLabels, x: float, y: float) -> Tuple[int, int]:
    """Patch voxel column (ix, iy) holding world point (x, y), metres."""
    return (int(math.floor((x - L.origin[0]) / L.resolution)),
            int(math.floor((y - L.origin[1]) / L.resolution)))


@dataclasses.dataclass
class CaseCrop:
    crop: cr.Crop
    labelled: np.ndarray     # int32 [n, 3] window cells of evaluated support voxels, sorted
    labelled_c1: np.ndarray  # float32 [n] their c1 (the file's, yaw-independent)
    slices: List[Tuple[int, str]]  # (window column j, caption)


def cut(L: lab.PatchLabels, case: Case) -> CaseCrop:
    """The case's crop (module docstring) and the window cells of its labelled voxels."""
    cropper = cr.PatchCropper(L, "surface", inside=True)
    starts = cropper.starts()
    starts = starts[L.support[starts, 2] == L.support[:, 2].min()]  # on the floor (flat ground)
    if not len(starts):
        raise RuntimeError(f"{case.name}: no traversable start voxel on the floor")
    ix, iy = world_index(L, *case.start)
    s = L.support[starts]
    start = int(starts[np.argmin((s[:, 0] - ix) ** 2 + (s[:, 1] - iy) ** 2)])
    crop = cropper.crop(start, 0)
    if crop is None:
        raise RuntimeError(f"{case.name}: no crop at support row {start}")
    _, row, _ = cropper.window(start, 0)
    cells = np.argwhere(row >= 0)
    rows = row[row >= 0]
    ev = L.evaluated[rows]
    # At yaw 0 window column j samples patch row y = sy + j - (WINDOW[1] / 2 - 1) (crops.window_voxels).
    j0 = int(L.support[start, 1]) - (cr.WINDOW[1] // 2 - 1)
    slices = [(world_index(L, 0.0, y)[1] - j0, cap) for y, cap in case.slices]
    return CaseCrop(crop, cells[ev].astype(np.int32), cropper.c1_world[rows[ev]], slices)


def stacked(cells: np.ndarray):
    """([n] bool: cell (i, j, k) has another of `cells` above it, at (i, j, k' > k);
    [n] bool: it has another below it)."""
    top = np.full(cr.WINDOW[:2], -1)
    bottom = np.full(cr.WINDOW[:2], cr.WINDOW[2])
    np.maximum.at(top, (cells[:, 0], cells[:, 1]), cells[:, 2])
    np.minimum.at(bottom, (cells[:, 0], cells[:, 1]), cells[:, 2])
    return cells[:, 2] < top[cells[:, 0], cells[:, 1]], cells[:, 2] > bottom[cells[:, 0], cells[:, 1]]


def scores(cc: CaseCrop, coords: np.ndarray, vals: np.ndarray, channels: int) -> dict:
    """The JSON fields of the module docstring for one model's output (kept coords, values)."""
    from .sparse import member, pack
    c = cc.crop
    r = metric.rmse_terms(coords, vals, c, channels)
    below, above = stacked(cc.labelled)
    under = cc.labelled[below]
    ukeys = np.sort(pack(under))
    t_in = member(c.targets, ukeys)
    k_in = member(coords, ukeys)
    sub = dataclasses.replace(c, targets=c.targets[t_in], c1=c.c1[t_in], c18=c.c18[t_in], c4=c.c4[t_in])
    ru = metric.rmse_terms(coords[k_in], vals[k_in], sub, channels)
    return {"rmse": r.value, "tp": r.tp, "fp": r.fp, "fn": r.fn, "targets": len(c.targets),
            "labelled": len(cc.labelled), "stacked": len(under), "stacked_targets": int(t_in.sum()),
            "stacked_kept": int(k_in.sum()), "rmse_stacked": ru.value,
            "over": int(above.sum()), "over_c1": float(np.mean(cc.labelled_c1[above])) if above.any() else None,
            "over_targets": int(member(cc.labelled[above], np.sort(pack(c.targets))).sum()),
            "over_kept": int(member(cc.labelled[above], np.sort(pack(coords))).sum())}


def _side(cells: np.ndarray, vals: Optional[np.ndarray], j: int) -> np.ndarray:
    """[40, 80] image (k rows, i columns) of the cells in window column j: their value, or 1 where
    `vals` is None; NaN elsewhere."""
    img = np.full((cr.WINDOW[2], cr.WINDOW[0]), np.nan)
    m = cells[:, 1] == j
    img[cells[m, 2], cells[m, 0]] = 1.0 if vals is None else vals[m]
    return img


def render(path: str, cc: CaseCrop, coords: np.ndarray, vals: np.ndarray, title: str) -> None:
    """Top views as evaluate.render, then input / label / prediction per side slice."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .evaluate import draw_top
    c = cc.crop
    v0 = vals[:, 0] if len(vals) else np.zeros(0)
    n = len(cc.slices)
    fig, ax = plt.subplots(1 + n, 3, figsize=(12, 4.2 + 2.4 * n), squeeze=False,
                           gridspec_kw={"height_ratios": [1.75] + [1.0] * n})
    im = draw_top(ax[0], c, coords, vals)
    ext = (0, cr.WINDOW[0], 0, cr.WINDOW[2])
    for r, (j, cap) in enumerate(cc.slices, start=1):
        occ = _side(c.inputs, None, j)
        ax[r, 0].imshow(occ, origin="lower", cmap="gray_r", vmin=0, vmax=1.5, extent=ext)
        ax[r, 0].set_title(f"input, side view j = {j} ({cap})", fontsize=9)
        for a_, img, t in ((ax[r, 1], _side(c.targets, c.c1, j), "label (faint: labelled, not a target)"),
                           (ax[r, 2], _side(coords, v0, j), "prediction")):
            a_.imshow(np.where(np.isnan(occ), np.nan, 0.0), origin="lower", cmap="gray", vmin=-1, vmax=1,
                      alpha=0.3, extent=ext)
            if a_ is ax[r, 1]:
                a_.imshow(_side(cc.labelled, cc.labelled_c1, j), origin="lower", cmap="coolwarm_r", vmin=0,
                          vmax=1, alpha=0.4, extent=ext)
            a_.imshow(img, origin="lower", cmap="coolwarm_r", vmin=0, vmax=1, extent=ext)
            a_.set_title(f"{t}, side view j = {j}", fontsize=9)
        for a_ in ax[r]:
            a_.set_xlabel("i (forward)")
            a_.set_ylabel("k (up)")
    fig.colorbar(im, ax=ax[0, 2], label="traversability (blue safe, red risky)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="volumetric cases a 2.5D map gets wrong: labels, scores, renders")
    p.add_argument("--models", nargs="+", required=True, help="model files; the first one is rendered")
    p.add_argument("--sim", required=True, help="voxtrav-sim binary")
    p.add_argument("--out", help="directory for volumetric_<scene>.png")
    p.add_argument("--work", help="directory for the scene and label files (default: a temporary one)")
    p.add_argument("--threads", type=int, default=2, help="labelling threads")
    p.add_argument("--cases", nargs="+", choices=[c.name for c in CASES], default=[c.name for c in CASES])
    a = p.parse_args(argv)
    import voxtrav_weights as vw
    from .scoring import run_model
    with tempfile.TemporaryDirectory() as tmp:
        work = a.work or tmp
        for case in (c for c in CASES if c.name in a.cases):
            cc = cut(lab.read(label(a.sim, case, work, a.threads)), case)
            for k, model in enumerate(a.models):
                ch = vw.read(model).arch.output_channels
                coords, vals = run_model(model, [cc.crop])[0]
                print(json.dumps({"scene": case.name, "model": model, **scores(cc, coords, vals, ch)}))
                if k == 0 and a.out:
                    os.makedirs(a.out, exist_ok=True)
                    render(os.path.join(a.out, f"volumetric_{case.name}.png"), cc, coords, vals,
                           f"{case.title}; {os.path.basename(model)}, channel 0")
    return 0


if __name__ == "__main__":
    sys.exit(main())

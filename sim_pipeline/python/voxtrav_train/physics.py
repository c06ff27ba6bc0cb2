"""The physics-labelled evaluation set: what the policy really does in MuJoCo, against the
kinematic labels and against the model.

    # 1. choose support voxels of validation patches, stratified by their kinematic c1
    /usr/bin/python3 -m voxtrav_train.physics select --labels labels/val_*.h5 --per-patch 100 --out physics/
    #    (more voxels later: `select ... --tag b` draws only voxels no earlier selection in physics/ holds)
    # 2. label them with the real policy in MuJoCo (a voxtrav_train.label_dask plan, written by
    #    `select` as physics/plan.json from each patch's own generator arguments)
    /usr/bin/python3 -m voxtrav_train.label_dask --sim voxtrav-sim --plan physics/plan.json --out physics/labels
    # 3. score
    /usr/bin/python3 -m voxtrav_train.physics score --kinematic labels/val_*.h5 --physics physics/labels/*.h5 \
        --models runs/m2_c1/model_fp32.vxw runs/m2_c1/model_int8.vxw [--json out.json]
    #    (a voxel in several --physics files of one patch counts once, with the last file's values:
    #    relabel a subset, e.g. after a labeller fix, and give its file after the original ones)
    # 4. keep the outcomes: `score ... --save-outcomes outcomes.json` writes what scoring needs of
    #    the physics files (per voxel: physics c1, folded c1, stood / failed / tried poses), a few
    #    tens of kB instead of a full label file per patch; `score --outcomes outcomes.json` (instead
    #    of, or before, --physics) scores any model against them later without relabelling.

Selection: support voxels that are evaluated, at least half a window from the patch edge (so a
window around them stays on the patch), split into STRATA by kinematic c1 and drawn uniformly
without replacement within each stratum, the same number per stratum (fewer where a stratum is
short). Deterministic per --seed.

Physics c1 of a voxel: successes / trials over the poses that stood (status placed); poses whose
2 s stand failed are counted and reported separately (`stand_failed`), not folded into 0 as the
label file's own aggregate does (labels.aggregate; reported too as `physics_c1_folded`). A voxel
where no pose could be placed or stand has no physics c1 and is left out of the RMSEs (counted).

Model prediction at a voxel: the window of a robot standing on that voxel at heading 0 (the
runtime's window convention, crops.PatchCropper.window), run through the C++ executor; the
prediction is the model's value at the voxel's own window cell, 0 when the network does not keep it
(the paper's "non-instantiated voxels count as traversability 0"). A c=4 or c=18 model (one value
per motion direction or heading bin) is scored by the mean over its channels: the physics c1 pools
every heading and command, so that mean is the c1 the model implies.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Dict, List

import numpy as np

from . import crops as cr
from . import labels as lab
from .constants import NUM_COMMANDS

STRATA = (0.0, 0.1, 0.4, 0.7, 1.0 + 1e-9)  # kinematic c1 bins [lo, hi)


def select(L: lab.PatchLabels, per_patch: int, rng: np.random.Generator,
           exclude: np.ndarray = None) -> np.ndarray:
    """Support rows of L, stratified by kinematic c1 (module docstring); rows in `exclude` (an
    earlier selection) are not drawn again."""
    c1 = lab.aggregate(L, 0)[0]
    X, Y, _ = L.occupancy.shape
    half = cr.WINDOW[0] // 2
    sx, sy = L.support[:, 0], L.support[:, 1]
    ok = L.evaluated & ~np.isnan(c1) & (sx >= half) & (sx < X - half) & (sy >= half) & (sy < Y - half)
    if exclude is not None:
        ok[exclude] = False
    per = per_patch // (len(STRATA) - 1)
    picked = []
    for lo, hi in zip(STRATA[:-1], STRATA[1:]):
        rows = np.flatnonzero(ok & (c1 >= lo) & (c1 < hi))
        picked.append(rng.choice(rows, size=min(per, len(rows)), replace=False) if len(rows) else rows)
    return np.sort(np.concatenate(picked)).astype(np.int64)


def physics_c1(P: lab.PatchLabels):
    """(c1 excluding failed stands [n] (NaN where nothing stood), folded c1 [n], stood poses [n],
    failed stands [n], placed-or-failed poses [n]) per support row of a physics file."""
    st = P.pose_status
    stood = st == lab.STATUS_PLACED
    failed = st == lab.STATUS_STAND_FAILED
    succ = (P.successes.astype(np.float64) * stood[:, :, None]).sum(axis=(1, 2))
    trials = stood.sum(axis=1) * float(NUM_COMMANDS) * P.trials
    c1 = np.where(trials > 0, succ / np.maximum(trials, 1), np.nan)
    c1 = np.where(P.evaluated, c1, np.nan)
    return c1, lab.aggregate(P, 0)[0], stood.sum(axis=1), failed.sum(axis=1), (stood | failed).sum(axis=1)


def predict(models: List[str], K: lab.PatchLabels, rows: np.ndarray, input_mode: str) -> Dict[str, np.ndarray]:
    """{model path: [len(rows)] traversability at each voxel, mean over channels} (module docstring)."""
    from .native import native
    cropper = cr.PatchCropper(K, input_mode, inside=True)
    nets = {m: native.Network(m, cr.MAX_VOXELS) for m in models}
    out = {m: np.full(len(rows), np.nan) for m in models}
    for n, r in enumerate(rows):
        w = cropper.window(int(r), 0)
        if w is None:
            continue
        occ, row, _ = w
        at = np.argwhere(row == r)
        if not len(at):
            continue
        cell = at[0]
        inputs = np.argwhere(occ).astype(np.int32)
        for m, net in nets.items():
            coords, vals = net.run(inputs)
            hit = np.flatnonzero((coords == cell).all(axis=1))
            out[m][n] = float(np.mean(vals[hit[0]])) if len(hit) else 0.0
    return out


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    ok = ~np.isnan(a) & ~np.isnan(b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2))) if ok.any() else float("nan")


def cmd_select(a) -> int:
    os.makedirs(a.out, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    plan = []
    tag = f".{a.tag}" if a.tag else ""
    for path in a.labels:
        L = lab.read(path)
        name = os.path.splitext(os.path.basename(path))[0]
        rows = select(L, a.per_patch, rng, earlier_rows(L, a.out, name) if a.tag else None)
        vox = os.path.abspath(os.path.join(a.out, f"{name}{tag}.voxels.txt"))
        with open(vox, "w") as f:
            f.write(f"# {len(rows)} support voxels of {path}, stratified by kinematic c1 {list(STRATA)}\n")
            for ix, iy, iz in L.support[rows]:
                f.write(f"{ix} {iy} {iz}\n")
        if not L.source.startswith("generated:"):
            print(f"physics: {path} is not a generated patch ({L.source}); no plan entry", file=sys.stderr)
            continue
        args = generator_args(L.source) + ["--size", str(round(L.occupancy.shape[0] * L.resolution, 6)),
                                           *a.generator_args.split(),
                                           "--backend", "mujoco", "--headings", str(a.headings),
                                           "--trials", str(a.trials), "--voxels", vox]
        plan.append({"name": f"{name}_physics{tag.replace('.', '_')}", "args": args})
        print(f"physics: {name}: {len(rows)} voxels")
    with open(os.path.join(a.out, f"plan{tag}.json"), "w") as f:
        json.dump(plan, f, indent=1)
    return 0


def earlier_rows(L: lab.PatchLabels, out: str, name: str) -> np.ndarray:
    """Support rows of L listed in any earlier selection of patch `name` in `out`
    (<name>.voxels.txt, <name>.<tag>.voxels.txt)."""
    index = {tuple(v): i for i, v in enumerate(L.support)}
    rows = []
    for f in sorted(os.listdir(out)):
        if f.startswith(name + ".") and f.endswith(".voxels.txt"):
            vox = np.loadtxt(os.path.join(out, f), dtype=np.int64, ndmin=2)
            rows += [index[tuple(v)] for v in vox if tuple(v) in index]
    return np.array(sorted(set(rows)), dtype=np.int64)


def generator_args(source: str) -> List[str]:
    """voxtrav-sim terrain arguments from a label file's `source` ("generated:seed=N[,mode=M][,library=L]")."""
    kv = dict(part.split("=", 1) for part in source[len("generated:"):].split(","))
    out = ["--seed", kv["seed"]]
    if "mode" in kv:
        out += ["--mode", kv["mode"]]
    if "library" in kv:
        out += ["--library", kv["library"]]
    return out


OUTCOMES_FORMAT = "voxtrav-physics-outcomes/1"
OUTCOME_FIELDS = ("c1", "folded", "stood", "failed", "tried")


def save_outcomes(path: str, per_patch: Dict[str, Dict[tuple, tuple]]) -> None:
    """Writes per_patch (patch -> voxel -> (c1, folded c1, stood, failed, tried)) as JSON; a voxel
    without a standing pose has c1 null."""
    patches = {}
    for name in sorted(per_patch):
        rows = per_patch[name]
        vox = list(rows)  # the scoring order, so scores from the file sum in the same order
        patches[name] = {"voxels": [[int(x) for x in v] for v in vox]}
        for k, field in enumerate(OUTCOME_FIELDS):
            col = [rows[v][k] for v in vox]
            patches[name][field] = ([None if np.isnan(x) else float(x) for x in col] if k < 2
                                    else [int(x) for x in col])
    with open(path, "w") as f:
        json.dump({"format": OUTCOMES_FORMAT, "patches": patches}, f, separators=(",", ":"))
        f.write("\n")


def load_outcomes(path: str) -> Dict[str, Dict[tuple, tuple]]:
    with open(path) as f:
        d = json.load(f)
    if d.get("format") != OUTCOMES_FORMAT:
        raise ValueError(f"{path}: not a {OUTCOMES_FORMAT} file")
    out: Dict[str, Dict[tuple, tuple]] = {}
    for name, p in d["patches"].items():
        n = len(p["voxels"])
        if any(len(p[k]) != n for k in OUTCOME_FIELDS):
            raise ValueError(f"{path}: patch {name}: columns of different lengths")
        out[name] = {tuple(v): (np.nan if p["c1"][i] is None else p["c1"][i],
                                np.nan if p["folded"][i] is None else p["folded"][i],
                                p["stood"][i], p["failed"][i], p["tried"][i])
                     for i, v in enumerate(p["voxels"])}
    return out


def cmd_score(a) -> int:
    kin = {os.path.splitext(os.path.basename(p))[0]: p for p in a.kinematic}
    cols: Dict[str, List[np.ndarray]] = {"physics": [], "folded": [], "kinematic": [], "stratum": []}
    preds: Dict[str, List[np.ndarray]] = {m: [] for m in a.models}
    stood = failed = tried = unplaced = 0
    # Per patch: voxel -> (physics c1, folded c1, stood, failed, tried). A voxel in several physics
    # files of one patch takes the values of the file given last (a relabelled subset given after
    # the set it corrects); --outcomes files come before every --physics file.
    per_patch: Dict[str, Dict[tuple, tuple]] = {}
    for opath in a.outcomes:
        for name, rows in load_outcomes(opath).items():
            per_patch.setdefault(name, {}).update(rows)
    for ppath in a.physics:
        name = os.path.splitext(os.path.basename(ppath))[0].split("_physics")[0]
        P = lab.read(ppath)
        c1p, folded, n_stood, n_failed, n_tried = physics_c1(P)
        rows = per_patch.setdefault(name, {})
        for i in np.flatnonzero(P.evaluated):
            rows[tuple(P.support[i])] = (c1p[i], folded[i], int(n_stood[i]), int(n_failed[i]), int(n_tried[i]))
    if not per_patch:
        print("physics: nothing to score (no --physics or --outcomes)", file=sys.stderr)
        return 2
    for name in per_patch:
        if name not in kin:
            print(f"physics: no kinematic file for patch {name}", file=sys.stderr)
            return 2
    if a.save_outcomes:
        save_outcomes(a.save_outcomes, per_patch)
    for name, rows in per_patch.items():
        K = lab.read(kin[name])
        kindex = {tuple(v): i for i, v in enumerate(K.support)}
        missing = [v for v in rows if v not in kindex]
        if missing:
            print(f"physics: patch {name}: {len(missing)} voxels are not support voxels of {kin[name]}, "
                  f"e.g. {missing[0]}", file=sys.stderr)
            return 2
        vals = list(rows.values())
        krows = np.array([kindex[v] for v in rows], dtype=np.int64)
        c1p = np.array([r[0] for r in vals], dtype=np.float64)
        c1k = lab.aggregate(K, 0)[0][krows]
        cols["physics"].append(c1p)
        cols["folded"].append(np.array([r[1] for r in vals], dtype=np.float64))
        cols["kinematic"].append(c1k)
        cols["stratum"].append(np.digitize(c1k, STRATA[1:-1]))
        stood += sum(r[2] for r in vals)
        failed += sum(r[3] for r in vals)
        tried += sum(r[4] for r in vals)
        unplaced += int(np.isnan(c1p).sum())
        for m, v in predict(a.models, K, krows, a.input_mode).items():
            preds[m].append(v)
    c = {k: np.concatenate(v) for k, v in cols.items()}
    result = {"voxels": int(len(c["physics"])), "voxels_without_a_standing_pose": unplaced,
              "poses_stood": stood, "stand_failed": failed, "poses_placed": tried,
              "kinematic_vs_physics_rmse": rmse(c["kinematic"], c["physics"]),
              "kinematic_vs_physics_folded_rmse": rmse(c["kinematic"], c["folded"]),
              "physics_c1_mean": float(np.nanmean(c["physics"])), "models": {}, "strata": list(STRATA),
              "voxels_per_stratum": [int(((c["stratum"] == s) & ~np.isnan(c["physics"])).sum())
                                     for s in range(len(STRATA) - 1)],
              "kinematic_vs_physics_rmse_per_stratum": [rmse(c["kinematic"][c["stratum"] == s],
                                                             c["physics"][c["stratum"] == s])
                                                        for s in range(len(STRATA) - 1)]}
    for m, v in preds.items():
        p = np.concatenate(v)
        per = [rmse(p[c["stratum"] == s], c["physics"][c["stratum"] == s]) for s in range(len(STRATA) - 1)]
        result["models"][m] = {"model_vs_physics_rmse": rmse(p, c["physics"]),
                               "model_vs_kinematic_rmse": rmse(p, c["kinematic"]),
                               "model_vs_physics_rmse_per_stratum": per}
    text = json.dumps(result)
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="physics-labelled evaluation set")
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("select")
    s.add_argument("--labels", nargs="+", required=True, help="kinematic label files of validation patches")
    s.add_argument("--per-patch", type=int, default=100)
    s.add_argument("--seed", type=int, default=17)
    s.add_argument("--headings", type=int, default=12)
    s.add_argument("--trials", type=int, default=3)
    s.add_argument("--generator-args", default="--min-objects 300 --max-objects 1000",
                   help="further voxtrav-sim terrain arguments the patches were generated with")
    s.add_argument("--out", required=True)
    s.add_argument("--tag", help="a further selection: skips voxels of the earlier ones in --out and "
                                 "writes <patch>.<tag>.voxels.txt and plan.<tag>.json (patches <patch>_physics_<tag>)")
    r = sub.add_parser("score")
    r.add_argument("--kinematic", nargs="+", required=True)
    r.add_argument("--physics", nargs="*", default=[], help="physics label files (<patch>_physics*.h5)")
    r.add_argument("--outcomes", nargs="*", default=[], help="outcome files written by --save-outcomes")
    r.add_argument("--save-outcomes", help="write the merged outcomes (every voxel scored) to this JSON file")
    r.add_argument("--models", nargs="*", default=[])
    r.add_argument("--input-mode", choices=cr.INPUT_MODES, default="surface")
    r.add_argument("--json")
    a = p.parse_args(argv)
    return cmd_select(a) if a.cmd == "select" else cmd_score(a)


if __name__ == "__main__":
    sys.exit(main())

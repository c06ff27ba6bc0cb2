"""Calibration of the kinematic checker's limits against physics labels: fitted on one set of
physics-labelled patches (training side), scored on another (held out).

    PYTHONPATH=sim_pipeline/python:weights_format/python /usr/bin/python3 -m voxtrav_train.calibrate \\
        --sim build/release/sim_pipeline/voxtrav-sim \\
        --fit physics_train/labels/train_*_physics.h5 \\
        --score physics/labels/val_*_physics.h5 physics/labels/val_*_physics_b.h5 \\
        --plan physics_train/plan.json physics/plan.json physics/plan.b.json \\
        --out-limits calib/limits.json --json calib/report.json
    voxtrav-sim label ... --backend kinematic --kinematic-limits calib/limits.json   # use the fit

Same cases as physics: each physics file's patch is regenerated from its generator arguments (its
entry in a `label_dask` plan, as `physics select` writes it; without one, from the file's `source`
and --generator-args), and the kinematic checker runs on exactly the file's support voxels, with
its headings, its trial count and its trial seed (attribute `seed`), so the start poses are the
ones physics started from (both backends place poses with the same code and seed; checked: a
pose placed in one and not in the other is counted as `pose_status_mismatch` and left out).
Every candidate limit set of a step is evaluated in one `voxtrav-sim label --limit-sets` run per
patch (the patch is generated, voxelized and its poses placed once; the sets reuse them).

Which poses count: those that physics placed and that stood (status placed). Poses whose 2 s
stand failed in physics, prescreened poses and poses not placed are left out of both sides and
counted (`stand_failed`, `prescreened`, `not_placed` by reason); a voxel without a counted pose
has no c1 and is left out (counted).

Error: per voxel, c1 = successes / trials over its counted poses and all six commands, for physics
and for the checker; the objective is the RMSE over the voxels of the fit set. Also reported:
binary agreement of the (pose, command) cases (rate >= 0.5 on both sides or on neither, as
`voxtrav-sim compare`), of the voxels (c1 >= 0.5), and how many cases pass on each side.

Search: coordinate descent over every KinematicLimits field that decides an outcome (PARAMS, with
their ranges); round 0 tries each parameter's whole grid with the others held, later rounds a
window of +-3 steps at half the previous step around the current value, until a round changes
nothing (after round 1) or --rounds. Ties keep the current value. Candidates must keep
step_up <= body_bottom <= body_height (`feasible`; --no-constraints lifts it). path_step and path_yaw_step are
not limits but the checker's sampling of the path (smaller only checks more samples; 0.1 m is the
voxel size), so they stay at their defaults.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Sequence, Tuple

import h5py
import numpy as np

from . import labels as lab
from . import physics as ph

# (field, lowest, highest, coarse step): every KinematicLimits field that decides an outcome. The
# zone sizes stay within what the robot's body can be (ANYmal C: about 0.93 x 0.53 m, base
# underside about 0.35-0.45 m above the feet); the heights and the slope span easy to hopeless.
PARAMS: Tuple[Tuple[str, float, float, float], ...] = (
    ("step_up", 0.0, 0.30, 0.02),
    ("max_drop", 0.05, 0.60, 0.05),
    ("max_slope", 0.05, 1.20, 0.05),
    ("body_bottom", 0.20, 0.70, 0.04),
    ("body_height", 0.30, 1.00, 0.05),
    ("leg_length", 0.40, 1.40, 0.10),
    ("footprint_length", 0.60, 1.60, 0.10),
    ("footprint_width", 0.30, 0.90, 0.05),
    ("randomize", 0.0, 0.30, 0.05),
)


def feasible(k: dict) -> bool:
    """The zones as the checker defines them: legs' zone from step_up up to body_bottom, body's zone
    from there up to body_height (with body_bottom > body_height the body's zone, and with it
    footprint_length, would silently drop out)."""
    return k["step_up"] <= k["body_bottom"] <= k["body_height"]
FIXED = ("path_step", "path_yaw_step")
LABEL_FLAGS = {"step_up": "--step-up", "max_drop": "--max-drop", "max_slope": "--max-slope",
               "body_bottom": "--body-bottom", "body_height": "--body-height", "leg_length": "--leg-length",
               "footprint_length": "--footprint-length", "footprint_width": "--footprint-width",
               "randomize": "--limit-randomize"}
# `voxtrav-sim label` options of a plan entry that are replaced here (value-taking, then flags).
_DROP_VALUE = {"--backend", "--headings", "--trials", "--voxels", "--threads", "--label-seed", "--shard", "--out",
               "--kinematic-limits", "--limit-sets", *LABEL_FLAGS.values()}
_DROP_FLAG = {"--resume", "--prescreen", "--quiet"}
NOT_PLACED = {1: "no_ground", 2: "tilt", 3: "uneven", 4: "spawn_collision"}


@dataclasses.dataclass
class Patch:
    name: str
    path: str
    args: List[str]            # voxtrav-sim generator arguments
    support: np.ndarray        # [N, 3]
    evaluated: np.ndarray      # [N] bool
    status: np.ndarray         # [N, H] physics pose status
    successes: np.ndarray      # [N, H, 6] physics success counts
    trials: int
    seed: int
    occupancy_digest: str      # of the physics file's occupancy, to check the regenerated patch
    kin_status: np.ndarray = None  # [N, H] pose status of the kinematic run (set by the first run)

    @property
    def headings(self) -> int:
        return self.status.shape[1]


def generator_args(args: Sequence[str]) -> List[str]:
    """A plan entry's `voxtrav-sim label` arguments without the labelling options set here."""
    out, i = [], 0
    while i < len(args):
        a = args[i]
        if a in _DROP_VALUE:
            i += 2
        elif a in _DROP_FLAG:
            i += 1
        else:
            out.append(a)
            i += 1
    return out


def load_plans(paths: Sequence[str]) -> Dict[str, List[str]]:
    plans: Dict[str, List[str]] = {}
    for p in paths:
        for entry in json.load(open(p)):
            plans[entry["name"]] = list(entry["args"])
    return plans


def load_patch(path: str, plans: Dict[str, List[str]], default_generator_args: str) -> Patch:
    L = lab.read(path)
    with h5py.File(path, "r") as f:
        seed = int(f.attrs["seed"])
        backend = lab._text(f.attrs.get("backend", ""))
        shards = int(f.attrs.get("shard_count", 1))
    if shards > 1:
        raise SystemExit(f"calibrate: {path} is one of {shards} shards; merge them first (voxtrav-sim merge)")
    if backend != "mujoco":
        print(f"calibrate: {path} was written by the {backend or 'unknown'} backend, not mujoco", file=sys.stderr)
    name = os.path.splitext(os.path.basename(path))[0]
    if name in plans:
        args = generator_args(plans[name])
    elif L.source.startswith("generated:"):
        args = ph.generator_args(L.source) + ["--size", str(round(L.occupancy.shape[0] * L.resolution, 6)),
                                              *default_generator_args.split()]
        print(f"calibrate: {name}: no plan entry; regenerating with {' '.join(args)}", file=sys.stderr)
    else:
        raise SystemExit(f"calibrate: {path}: no plan entry named {name} and not a generated patch ({L.source})")
    return Patch(name, path, args, L.support, L.evaluated, L.pose_status, L.successes, L.trials, seed,
                 occupancy_digest(L.occupancy))


def occupancy_digest(occ: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(occ).tobytes() + str(occ.shape).encode()).hexdigest()


def run_sets(sim: str, patch: Patch, sets: List[dict], kin_trials: int, threads: int, work: str):
    """(success counts [S, N, H, 6] of the kinematic checker with each limit set on the patch's poses,
    the sets with every field as the binary used them)."""
    fd, base = tempfile.mkstemp(prefix=patch.name + ".", dir=work)
    os.close(fd)
    vox, sets_path, out = base + ".voxels.txt", base + ".sets.json", base + ".h5"
    try:
        with open(vox, "w") as f:
            for ix, iy, iz in patch.support:
                f.write(f"{ix} {iy} {iz}\n")
        with open(sets_path, "w") as f:
            json.dump(sets, f)
        cmd = [sim, "label", *patch.args, "--backend", "kinematic", "--headings", str(patch.headings),
               "--trials", str(kin_trials), "--label-seed", str(patch.seed), "--voxels", vox,
               "--limit-sets", sets_path, "--threads", str(threads), "--quiet", "--out", out]
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"calibrate: {' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
        K = lab.read(out)
        with h5py.File(out, "r") as f:
            succ = f["limit_set_successes"][:]
            used = json.loads(lab._text(f.attrs["limit_sets"]))
    finally:
        for p in (base, vox, sets_path, out):
            if os.path.exists(p):
                os.remove(p)
    if not np.array_equal(K.support, patch.support):
        raise RuntimeError(f"calibrate: {patch.name}: the regenerated patch has other support voxels "
                           f"({len(K.support)} of {len(patch.support)} listed); wrong generator arguments?")
    if patch.kin_status is None:
        if occupancy_digest(K.occupancy) != patch.occupancy_digest:
            raise RuntimeError(f"calibrate: {patch.name}: the regenerated occupancy differs from the physics file's")
        patch.kin_status = K.pose_status
    return succ, used


def counted_poses(p: Patch) -> np.ndarray:
    """[N, H] poses that count: placed and stood in physics, placed by the kinematic run."""
    return (p.status == lab.STATUS_PLACED) & (p.kin_status == lab.STATUS_PLACED) & p.evaluated[:, None]


def pose_counts(patches: Sequence[Patch]) -> dict:
    c = {"voxels": 0, "voxels_used": 0, "voxels_without_a_counted_pose": 0, "poses": 0, "poses_used": 0,
         "stand_failed": 0, "prescreened": 0, "not_placed": {v: 0 for v in NOT_PLACED.values()},
         "pose_status_mismatch": 0}
    for p in patches:
        ev = p.evaluated
        st, ks = p.status[ev], p.kin_status[ev]
        used = counted_poses(p)[ev]
        c["voxels"] += int(ev.sum())
        c["voxels_used"] += int(used.any(axis=1).sum())
        c["poses"] += int(st.size)
        c["poses_used"] += int(used.sum())
        c["stand_failed"] += int((st == lab.STATUS_STAND_FAILED).sum())
        c["prescreened"] += int((st == lab.STATUS_PRESCREENED).sum())
        for code, name in NOT_PLACED.items():
            c["not_placed"][name] += int((st == code).sum())
        # physics' placement outcome (stand failed and prescreened poses were placed) vs the checker's
        placed_as = np.where((st == lab.STATUS_STAND_FAILED) | (st == lab.STATUS_PRESCREENED), lab.STATUS_PLACED, st)
        c["pose_status_mismatch"] += int((placed_as != ks).sum())
    c["voxels_without_a_counted_pose"] = c["voxels"] - c["voxels_used"]
    return c


def metrics(patches: Sequence[Patch], kin: Sequence[np.ndarray], kin_trials: int) -> dict:
    """Error of one limit set: kin[i] = [N, H, 6] checker successes on patches[i]."""
    vp, vk, cp, ck = [], [], [], []
    for p, s in zip(patches, kin):
        m = counted_poses(p)
        n = m.sum(axis=1)
        keep = n > 0
        ps = (p.successes.astype(np.float64) * m[:, :, None]).sum(axis=(1, 2))
        ks = (s.astype(np.float64) * m[:, :, None]).sum(axis=(1, 2))
        vp.append(ps[keep] / (n[keep] * 6.0 * p.trials))
        vk.append(ks[keep] / (n[keep] * 6.0 * kin_trials))
        cp.append(p.successes[m].astype(np.float64).ravel() / p.trials)
        ck.append(s[m].astype(np.float64).ravel() / kin_trials)
    vp, vk, cp, ck = (np.concatenate(x) if x else np.zeros(0) for x in (vp, vk, cp, ck))
    if not len(vp):
        return {"rmse": float("nan"), "voxels": 0}
    return {"rmse": float(np.sqrt(np.mean((vp - vk) ** 2))),
            "mean_abs_difference": float(np.mean(np.abs(vp - vk))),
            "voxel_binary_agreement": float(np.mean((vp >= 0.5) == (vk >= 0.5))),
            "binary_agreement": float(np.mean((cp >= 0.5) == (ck >= 0.5))),
            "cases": int(len(cp)), "cases_pass_physics": int((cp >= 0.5).sum()),
            "cases_pass_kinematic": int((ck >= 0.5).sum()),
            "physics_c1_mean": float(vp.mean()), "kinematic_c1_mean": float(vk.mean()), "voxels": int(len(vp))}


class Evaluator:
    """Limit sets -> metrics on a set of patches, one voxtrav-sim run per patch per batch, cached."""

    def __init__(self, sim, patches, kin_trials, threads, jobs, work):
        self.sim, self.patches, self.kin_trials = sim, patches, kin_trials
        self.threads, self.jobs, self.work = threads, jobs, work
        self.cache: Dict[tuple, dict] = {}
        self.runs = 0
        self.sets_run = 0

    @staticmethod
    def key(limits: dict) -> tuple:
        return tuple(sorted((k, round(float(v), 9)) for k, v in limits.items()))

    def __call__(self, sets: List[dict]) -> List[dict]:
        todo = []
        for s in sets:
            if self.key(s) not in self.cache and self.key(s) not in (self.key(t) for t in todo):
                todo.append(s)
        if todo:
            with cf.ThreadPoolExecutor(max_workers=self.jobs) as ex:
                futs = [ex.submit(run_sets, self.sim, p, todo, self.kin_trials, self.threads, self.work)
                        for p in self.patches]
                per_patch = [f.result()[0] for f in futs]
            self.runs += len(self.patches)
            self.sets_run += len(todo)
            for i, s in enumerate(todo):
                self.cache[self.key(s)] = metrics(self.patches, [pp[i] for pp in per_patch], self.kin_trials)
        return [self.cache[self.key(s)] for s in sets]


def defaults(sim: str, patch: Patch, kin_trials: int, work: str) -> dict:
    """Every field of KinematicLimits at its default, as the binary reports it (a run with set {})."""
    return dict(run_sets(sim, patch, [{}], kin_trials, 1, work)[1][0])


def candidates(name: str, lo: float, hi: float, step: float, current: float, rnd: int) -> List[float]:
    if rnd == 0:
        vals = np.arange(lo, hi + 1e-9, step)
    else:
        st = step / 2 ** rnd
        vals = current + st * np.arange(-3, 4)
        vals = vals[(vals >= lo - 1e-9) & (vals <= hi + 1e-9)]
    vals = sorted({round(float(v), 6) for v in vals} | {round(float(current), 6)})
    return vals


def fit(ev: Evaluator, start: dict, rounds: int, log=None, constrained: bool = True) -> Tuple[dict, List[dict]]:
    cur = dict(start)
    best = ev([cur])[0]["rmse"]
    trace = [{"round": -1, "param": None, "value": None, "rmse": best}]
    for rnd in range(rounds):
        changed = False
        for name, lo, hi, step in PARAMS:
            vals = [v for v in candidates(name, lo, hi, step, cur[name], rnd)
                    if not constrained or v == cur[name] or feasible({**cur, name: v})]
            sets = [{**cur, name: v} for v in vals]
            res = [m["rmse"] for m in ev(sets)]
            i = int(np.argmin(res))
            if res[i] < best - 1e-12:
                ties = [j for j, r in enumerate(res) if r <= res[i] + 1e-12]
                i = min(ties, key=lambda j: abs(vals[j] - cur[name]))
                cur[name], best, changed = vals[i], res[i], True
            trace.append({"round": rnd, "param": name, "value": cur[name], "rmse": best})
            if log:
                log(f"calibrate: round {rnd} {name} = {cur[name]:g}: fit RMSE {best:.4f} "
                    f"({ev.sets_run} sets, {ev.runs} runs)")
        if not changed and rnd >= 1:
            break
    return cur, trace


def label_flags(limits: dict) -> List[str]:
    out = []
    for k, flag in LABEL_FLAGS.items():
        out += [flag, f"{limits[k]:g}"]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="fit the kinematic limits to physics labels (module docstring)")
    p.add_argument("--sim", default=os.environ.get("VOXTRAV_SIM", "voxtrav-sim"), help="voxtrav-sim binary")
    p.add_argument("--fit", nargs="+", required=True, help="physics label files of the fit set (training side)")
    p.add_argument("--score", nargs="*", default=[], help="physics label files scored with the fit (held out)")
    p.add_argument("--plan", nargs="*", default=[], help="label_dask plans naming the patches' generator arguments")
    p.add_argument("--generator-args", default="--min-objects 300 --max-objects 1000",
                   help="further generator arguments for files without a plan entry")
    p.add_argument("--start", help="JSON object of limits to start from (default: the binary's defaults)")
    p.add_argument("--kinematic-trials", type=int, default=0, help="checker trials per case (default: as physics)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--no-constraints", action="store_true", help="let candidates break step_up <= body_bottom <= body_height")
    p.add_argument("--threads", type=int, default=1, help="threads per voxtrav-sim run")
    p.add_argument("--jobs", type=int, default=1, help="voxtrav-sim runs at once (one per patch)")
    p.add_argument("--work", help="folder for temporary files (default: a new temporary folder)")
    p.add_argument("--out-limits", help="write the fitted limits here (voxtrav-sim label --kinematic-limits FILE)")
    p.add_argument("--json", help="write the report here")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    t0, c0 = time.time(), os.times()
    log = None if a.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    work = a.work or tempfile.mkdtemp(prefix="voxtrav-calibrate.")
    os.makedirs(work, exist_ok=True)
    plans = load_plans(a.plan)
    fit_p = [load_patch(f, plans, a.generator_args) for f in a.fit]
    score_p = [load_patch(f, plans, a.generator_args) for f in a.score]
    trials = {q.trials for q in fit_p + score_p}
    kin_trials = a.kinematic_trials or max(trials)

    d = defaults(a.sim, fit_p[0], kin_trials, work)
    start = dict(d)
    if a.start:
        extra = json.load(open(a.start))
        unknown = set(extra) - set(d)
        if unknown:
            raise SystemExit(f"calibrate: --start {a.start}: unknown limits {sorted(unknown)}")
        start.update(extra)
    ev_fit = Evaluator(a.sim, fit_p, kin_trials, a.threads, a.jobs, work)
    before_fit = ev_fit([d])[0]
    fitted, trace = fit(ev_fit, start, a.rounds, log, not a.no_constraints)
    after_fit = ev_fit([fitted])[0]
    result = {
        "fitted_limits": fitted, "default_limits": d, "start_limits": start,
        "searched": {n: {"range": [lo, hi], "coarse_step": st} for n, lo, hi, st in PARAMS},
        "fixed": {n: d[n] for n in FIXED}, "constrained": not a.no_constraints, "label_flags": " ".join(label_flags(fitted)),
        "kinematic_trials": kin_trials, "physics_trials": sorted(trials),
        "fit": {"files": a.fit, **pose_counts(fit_p), "default": before_fit, "fitted": after_fit},
        "trace": trace, "limit_sets_evaluated": ev_fit.sets_run, "voxtrav_sim_runs": ev_fit.runs,
    }
    if score_p:
        ev_score = Evaluator(a.sim, score_p, kin_trials, a.threads, a.jobs, work)
        before, after = ev_score([d, fitted])
        result["score"] = {"files": a.score, **pose_counts(score_p), "default": before, "fitted": after}
        result["voxtrav_sim_runs"] += ev_score.runs
    c1 = os.times()
    result["seconds"] = round(time.time() - t0, 1)
    result["cpu_seconds"] = round((c1.children_user + c1.children_system + c1.user + c1.system)
                                  - (c0.children_user + c0.children_system + c0.user + c0.system), 1)
    if a.out_limits:
        with open(a.out_limits, "w") as f:
            json.dump(fitted, f, indent=1)
            f.write("\n")
    text = json.dumps(result, indent=None if a.quiet else 1)
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
    if not a.work:
        try:
            os.rmdir(work)
        except OSError:
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())

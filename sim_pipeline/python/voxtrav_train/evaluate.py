"""Evaluation in the paper's metric, on the C++ executor the robot runs.

    /usr/bin/python3 -m voxtrav_train.evaluate --runs runs/m1_c1 runs/m2_c1 ... \
        --split train=crops/train.npz --split val=crops/val.npz --split test=crops/test.npz \
        --table docs/training/table.md --renders docs/training

For every run directory (model_fp32.vxw, model_int8.vxw from train.py / export.py) and split: RMSE
over TP, FN and FP voxels (metric.py) of the fp32 and the int8 file, run through
_voxtrav_native.Network, i.e. runtime/src/network with its own pruning. Writes the table in the
layout of the paper's Table II (M1 / M2 x c = 1 / 4 / 18 x train / val / test) as markdown with
the paper's numbers beside, a JSON line per result on stdout, and PNG renders (top view, label and
prediction side by side, blue = safe to red = risky) of a few crops of each split.

Printed beside every model, per split (the issue's "a model that does not beat both trivial
baselines clearly is not shippable"):
  keep_nothing    nothing kept: every target counts at prediction 0;
  mean_value      every occupied input cell kept at the training targets' mean traversability;
  value_only      the fp32 model's values with the true pruning mask enforced (kept set = the
                  targets), so it measures the risk values alone, not which voxels are kept;
  sweep           the paper's RMSE of the fp32 file at every pruning threshold of export.THRESHOLDS
                  on the sweep split (validation by default).
--json writes docs/training/table.json: one object per run in the issue's schema.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Dict, List

import numpy as np
import voxtrav_weights as vw

from . import crops as cr
from . import metric
from .model import MEANINGS
# The C++ executor's scores live in scoring (shared with export and train); their names stay here.
from .scoring import THRESHOLDS, rmse, run_model, threshold_sweep  # noqa: F401

PAPER = {("m1", 1): (0.124, 0.131, 0.101), ("m1", 4): (0.232, 0.236, 0.162),
         ("m1", 18): (0.450, 0.465, 0.385), ("m2", 1): (0.119, 0.126, 0.097),
         ("m2", 4): (0.221, 0.226, 0.155), ("m2", 18): (0.438, 0.450, 0.379)}


def baselines(crops: List[cr.Crop], channels: int, mean: np.ndarray) -> Dict[str, metric.Rmse]:
    """The two trivial baselines on `crops` (metric.keep_nothing, metric.mean_value)."""
    out = {"keep_nothing": metric.Rmse(), "mean_value": metric.Rmse()}
    for c in crops:
        out["keep_nothing"].add(metric.keep_nothing(c, channels))
        out["mean_value"].add(metric.mean_value(c, channels, mean))
    return out


def value_only(fp32_path: str, crops: List[cr.Crop], channels: int) -> metric.Rmse:
    """RMSE of the fp32 file's values on the true kept set: the folded torch network
    (model.from_model_file, equal to the C++ executor within 1e-4) with every level's pruning mask
    forced to the downsampled targets, so TP = targets and FP = FN = 0."""
    import torch
    from .model import from_model_file
    net = from_model_file(fp32_path)
    r = metric.Rmse()
    with torch.no_grad():
        for c in crops:
            keep, _ = metric.level_targets([c], net.levels)
            out = net([c.inputs], keep)
            r.add(metric.rmse_terms(out.coords.coords[0], torch.sigmoid(out.logits).numpy(), c, channels))
    return r


def top_view(coords: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """[80, 80] value of the highest cell of every column (NaN where none)."""
    img = np.full(cr.WINDOW[:2], np.nan)
    top = np.full(cr.WINDOW[:2], -1)
    for (i, j, k), v in zip(coords, vals):
        if k > top[i, j]:
            top[i, j] = k
            img[i, j] = v
    return img


def draw_top(ax, crop: cr.Crop, coords: np.ndarray, vals: np.ndarray):
    """The three top views (input height, label, prediction; channel 0) on axes ax[0..2]; returns
    the traversability image for a colour bar (blue safe to red risky, 0..1)."""
    occ = top_view(crop.inputs, crop.inputs[:, 2].astype(float))
    lab = top_view(crop.targets, crop.c1)
    pred = top_view(coords, vals[:, 0] if len(vals) else vals)
    ax[0].imshow(occ.T, origin="lower", cmap="gray")
    ax[0].set_title("input: height of the top occupied voxel")
    for a_, img, t in ((ax[1], lab, "label (flood-filled targets)"), (ax[2], pred, "prediction (kept voxels)")):
        a_.imshow(np.where(np.isnan(occ), np.nan, 0.0).T, origin="lower", cmap="gray", vmin=-1, vmax=1, alpha=0.3)
        im = a_.imshow(img.T, origin="lower", cmap="coolwarm_r", vmin=0, vmax=1)
        a_.set_title(t)
    for a_ in ax:
        a_.set_xlabel("i (forward)")
        a_.set_ylabel("j (left)")
    return im


def render(path: str, crop: cr.Crop, coords: np.ndarray, vals: np.ndarray, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(12, 4.2))
    im = draw_top(ax, crop, coords, vals)
    fig.colorbar(im, ax=ax[2], label="traversability (blue safe, red risky)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _f(v, nd=3) -> str:
    return "-" if v is None or (isinstance(v, float) and np.isnan(v)) else f"{v:.{nd}f}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="paper-metric evaluation of trained runs")
    p.add_argument("--runs", nargs="+", required=True)
    p.add_argument("--split", action="append", required=True, help="name=crops.npz[,more.npz]")
    p.add_argument("--table", help="markdown table to write")
    p.add_argument("--json", help="table.json to write (one object per run)")
    p.add_argument("--renders", help="directory for PNG renders")
    p.add_argument("--render-crops", type=int, default=2)
    p.add_argument("--mean-from", default="train",
                   help="split whose targets give the mean_value baseline's traversability")
    p.add_argument("--sweep-split", default="val", help="split of the pruning-threshold sweep")
    p.add_argument("--shipped", nargs="+", default=["m2_c1", "m2_c4", "m2_c18"],
                   help="run directory names of the shipped models (models/)")
    p.add_argument("--input-mode", default="geometry", help="input mode the crops were cut in")
    p.add_argument("--physics", help="`physics score --json` output whose models are these runs' files "
                                     "(fills rmse.physics and kinematic_vs_physics_rmse; null without it)")
    a = p.parse_args(argv)
    splits: Dict[str, List[cr.Crop]] = {}
    for s in a.split:
        name, files = s.split("=", 1)
        splits[name] = [c for f in files.split(",") for c in cr.load(f)]
    mean_src = splits.get(a.mean_from) or next(iter(splits.values()))
    phys = {}
    if a.physics:
        with open(a.physics) as f:
            phys = json.load(f)
    base_cache: Dict[tuple, Dict[str, metric.Rmse]] = {}
    physics_cells: Dict[tuple, tuple] = {}  # (skips, c) -> model-vs-physics RMSE (fp32, int8)
    results, objects = {}, []
    for run in a.runs:
        fp32 = os.path.join(run, "model_fp32.vxw")
        fp32_model = vw.read(fp32)
        arch = fp32_model.arch
        skips = "m1" if list(arch.decoder_skip) == [1, 1, 1, 1, 0] else "m2"
        ch = arch.output_channels
        mean = metric.label_mean(mean_src, ch)
        steps = fp32_model.metadata.get("provenance.steps", "?")
        obj = {"model": skips.upper(), "c": ch, "steps": steps,
               "shipped": os.path.basename(os.path.normpath(run)) in a.shipped, "input": a.input_mode,
               "prune_threshold": arch.prune_threshold, "rmse": {}, "rmse_int8": {}, "value_only_rmse": {},
               "baselines": {"keep_nothing": {}, "mean_value": {}}, "counts": {},
               "mean_traversability": [float(v) for v in mean],
               "kinematic_vs_physics_rmse": phys.get("kinematic_vs_physics_rmse")}
        for path, r in phys.get("models", {}).items():
            if os.path.dirname(os.path.abspath(path)) == os.path.abspath(run):
                key = "rmse" if path.endswith("fp32.vxw") else "rmse_int8"
                obj[key]["physics"] = r["model_vs_physics_rmse"]
        obj["rmse"].setdefault("physics", None)
        physics_cells[(skips, ch)] = (obj["rmse"]["physics"], obj["rmse_int8"].get("physics"))
        for name, crops in splits.items():
            row = {"run": run, "skips": skips, "channels": ch, "split": name, "crops": len(crops),
                   "steps": steps, "prune_threshold": arch.prune_threshold}
            for mode in ("fp32", "int8"):
                path = os.path.join(run, f"model_{mode}.vxw")
                if not os.path.exists(path):
                    continue
                r = rmse(path, crops, ch)
                row[f"rmse_{mode}"] = r.value
                row[f"tp_{mode}"], row[f"fp_{mode}"], row[f"fn_{mode}"] = r.tp, r.fp, r.fn
            key = (name, ch)
            if key not in base_cache:
                base_cache[key] = baselines(crops, ch, mean)
            for b, r in base_cache[key].items():
                row[f"baseline_{b}"] = r.value
                obj["baselines"][b][name] = r.value
            row["value_only_rmse"] = value_only(fp32, crops, ch).value
            if name == a.sweep_split:
                row["threshold_sweep"] = {f"{t:g}": v for t, v in threshold_sweep(fp32, crops, ch, THRESHOLDS).items()}
                obj["threshold_sweep"] = {"split": name, "rmse_fp32": row["threshold_sweep"]}
            obj["rmse"][name] = row.get("rmse_fp32")
            obj["rmse_int8"][name] = row.get("rmse_int8")
            obj["value_only_rmse"][name] = row["value_only_rmse"]
            obj["counts"][name] = {k: row[k] for k in ("tp_fp32", "fp_fp32", "fn_fp32") if k in row}
            results[(skips, ch, name)] = row
            print(json.dumps(row))
            if a.renders:
                os.makedirs(a.renders, exist_ok=True)
                model = os.path.join(run, "model_int8.vxw")
                if not os.path.exists(model):
                    model = fp32
                outs = run_model(model, crops[:a.render_crops])
                for k, (c, (coords, vals)) in enumerate(zip(crops, outs)):
                    render(os.path.join(a.renders, f"{skips}_c{ch}_{name}_{k}.png"), c, coords, vals,
                           f"{skips.upper()} c={ch} ({MEANINGS[ch]}), {name} crop {k}, "
                           f"{os.path.basename(model)}; channel 0 shown")
        objects.append(obj)
    if a.table:
        names = list(splits)
        lines = ["| model | c | steps | " + " | ".join(f"{n} fp32 | {n} int8" for n in names) +
                 " | physics fp32 | physics int8 | paper (train / val / test) |",
                 "|---|---|---|" + "---|---|" * len(names) + "---|---|---|"]
        diag = ["| model | c | split | model fp32 | keep nothing | mean value | value only | TP / FP / FN |",
                "|---|---|---|---|---|---|---|---|"]
        for skips in ("m1", "m2"):
            for ch in (1, 4, 18):
                if not any((skips, ch, n) in results for n in names):
                    continue
                cells = [str(next(results[(skips, ch, n)]["steps"] for n in names
                                  if (skips, ch, n) in results))]
                for n in names:
                    r = results.get((skips, ch, n), {})
                    cells.append(_f(r.get("rmse_fp32")))
                    cells.append(_f(r.get("rmse_int8")))
                    if r:
                        diag.append(f"| {skips.upper()} | {ch} | {n} | {_f(r.get('rmse_fp32'))} | "
                                    f"{_f(r['baseline_keep_nothing'])} | {_f(r['baseline_mean_value'])} | "
                                    f"{_f(r['value_only_rmse'])} | {r.get('tp_fp32', '-')} / "
                                    f"{r.get('fp_fp32', '-')} / {r.get('fn_fp32', '-')} |")
                cells += [_f(v) for v in physics_cells.get((skips, ch), (None, None))]
                paper = " / ".join(f"{v:.3f}" for v in PAPER[(skips, ch)])
                lines.append(f"| {skips.upper()} | {ch} | " + " | ".join(cells) + f" | {paper} |")
        if phys:
            lines += ["", f"Physics: RMSE against the MuJoCo success rate of the real policy on "
                          f"{phys['voxels'] - phys['voxels_without_a_standing_pose']} validation voxels "
                          f"(`voxtrav_train.physics`; a c=4 or c=18 model by the mean over its channels); "
                          f"the kinematic labels themselves: {_f(phys['kinematic_vs_physics_rmse'])}."]
        lines += ["", "Baselines and diagnostics (RMSE, paper metric; evaluate.py's docstring defines them):", ""]
        lines += diag
        sweeps = [r for r in results.values() if "threshold_sweep" in r]
        if sweeps:
            grid = list(sweeps[0]["threshold_sweep"])
            lines += ["", f"Pruning-threshold sweep on {a.sweep_split} (fp32 RMSE; the file's threshold marked *):", "",
                      "| model | c | " + " | ".join(grid) + " |", "|---|---|" + "---|" * len(grid)]
            for r in sweeps:
                cells = [_f(v) + ("*" if float(t) == r["prune_threshold"] else "")
                         for t, v in r["threshold_sweep"].items()]
                lines.append(f"| {r['skips'].upper()} | {r['channels']} | " + " | ".join(cells) + " |")
        os.makedirs(os.path.dirname(os.path.abspath(a.table)), exist_ok=True)
        with open(a.table, "w") as f:
            f.write("\n".join(lines) + "\n")
        print(f"evaluate: wrote {a.table}")
    if a.json:
        os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
        with open(a.json, "w") as f:
            json.dump(objects, f, indent=1)
            f.write("\n")
        print(f"evaluate: wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

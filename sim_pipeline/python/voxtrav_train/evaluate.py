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
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Dict, List

import numpy as np

from . import crops as cr
from . import metric
from .model import MEANINGS
from .native import native
from .export import MAX_VOXELS
from .model import vw

PAPER = {("m1", 1): (0.124, 0.131, 0.101), ("m1", 4): (0.232, 0.236, 0.162),
         ("m1", 18): (0.450, 0.465, 0.385), ("m2", 1): (0.119, 0.126, 0.097),
         ("m2", 4): (0.221, 0.226, 0.155), ("m2", 18): (0.438, 0.450, 0.379)}


def run_model(path: str, crops: List[cr.Crop]):
    """[(kept coords, traversability)] of the C++ executor on every crop."""
    net = native.Network(path, MAX_VOXELS)
    return [net.run(c.inputs) for c in crops]


def rmse(path: str, crops: List[cr.Crop], channels: int) -> metric.Rmse:
    r = metric.Rmse()
    for c, (coords, vals) in zip(crops, run_model(path, crops)):
        r.add(metric.rmse_terms(coords, vals, c, channels))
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


def render(path: str, crop: cr.Crop, coords: np.ndarray, vals: np.ndarray, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    occ = top_view(crop.inputs, crop.inputs[:, 2].astype(float))
    lab = top_view(crop.targets, crop.c1)
    pred = top_view(coords, vals[:, 0] if len(vals) else vals)
    fig, ax = plt.subplots(1, 3, figsize=(12, 4.2))
    ax[0].imshow(occ.T, origin="lower", cmap="gray")
    ax[0].set_title("input: height of the top occupied voxel")
    for a_, img, t in ((ax[1], lab, "label (flood-filled targets)"), (ax[2], pred, "prediction (kept voxels)")):
        a_.imshow(np.where(np.isnan(occ), np.nan, 0.0).T, origin="lower", cmap="gray", vmin=-1, vmax=1, alpha=0.3)
        im = a_.imshow(img.T, origin="lower", cmap="coolwarm_r", vmin=0, vmax=1)
        a_.set_title(t)
    for a_ in ax:
        a_.set_xlabel("i (forward)")
        a_.set_ylabel("j (left)")
    fig.colorbar(im, ax=ax[2], label="traversability (blue safe, red risky)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="paper-metric evaluation of trained runs")
    p.add_argument("--runs", nargs="+", required=True)
    p.add_argument("--split", action="append", required=True, help="name=crops.npz[,more.npz]")
    p.add_argument("--table", help="markdown table to write")
    p.add_argument("--renders", help="directory for PNG renders")
    p.add_argument("--render-crops", type=int, default=2)
    a = p.parse_args(argv)
    splits: Dict[str, List[cr.Crop]] = {}
    for s in a.split:
        name, files = s.split("=", 1)
        splits[name] = [c for f in files.split(",") for c in cr.load(f)]
    results = {}
    for run in a.runs:
        fp32 = os.path.join(run, "model_fp32.vxw")
        fp32_model = vw.read(fp32)
        arch = fp32_model.arch
        skips = "m1" if list(arch.decoder_skip) == [1, 1, 1, 1, 0] else "m2"
        ch = arch.output_channels
        for name, crops in splits.items():
            row = {"run": run, "skips": skips, "channels": ch, "split": name, "crops": len(crops),
                   "steps": fp32_model.metadata.get("provenance.steps", "?"),
                   "prune_threshold": arch.prune_threshold}
            for mode in ("fp32", "int8"):
                path = os.path.join(run, f"model_{mode}.vxw")
                if not os.path.exists(path):
                    continue
                r = rmse(path, crops, ch)
                row[f"rmse_{mode}"] = r.value
                row[f"tp_{mode}"], row[f"fp_{mode}"], row[f"fn_{mode}"] = r.tp, r.fp, r.fn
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
    if a.table:
        names = list(splits)
        lines = ["| model | c | steps | " + " | ".join(f"{n} fp32 | {n} int8" for n in names) +
                 " | paper (train / val / test) |",
                 "|---|---|---|" + "---|---|" * len(names) + "---|"]
        for skips in ("m1", "m2"):
            for ch in (1, 4, 18):
                if not any((skips, ch, n) in results for n in names):
                    continue
                cells = [str(next(results[(skips, ch, n)]["steps"] for n in names
                                  if (skips, ch, n) in results))]
                for n in names:
                    r = results.get((skips, ch, n), {})
                    cells.append(f"{r['rmse_fp32']:.3f}" if "rmse_fp32" in r else "-")
                    cells.append(f"{r['rmse_int8']:.3f}" if "rmse_int8" in r else "-")
                paper = " / ".join(f"{v:.3f}" for v in PAPER[(skips, ch)])
                lines.append(f"| {skips.upper()} | {ch} | " + " | ".join(cells) + f" | {paper} |")
        os.makedirs(os.path.dirname(os.path.abspath(a.table)), exist_ok=True)
        with open(a.table, "w") as f:
            f.write("\n".join(lines) + "\n")
        print(f"evaluate: wrote {a.table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

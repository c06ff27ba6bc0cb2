"""Export and quantization: fp32 model file (batch norm folded, written by train.py through
VoxtravNet.to_model_file) -> calibrated int8 model file, both with the C++ code the robot runs.

    /usr/bin/python3 -m voxtrav_train.export --run runs/m2_c1 --calib crops/train_*.npz [--crops 64]

First the pruning threshold is tuned on the calibration crops (tune_threshold; --keep-threshold
skips it). Calibration then runs the C++ fp32 executor, observed by model_export::RangeRecorder,
over calibration crops, so the activation ranges are those of the runtime's own graph, pruning
included; model_export::QuantizeModel then writes per-output-channel weight scales and per-tensor
activation scales (SPEC.md 4.1).
Writes <run>/model_int8.vxw and checks both files with `voxtrav-model check` when that tool is
built ($VOXTRAV_MODEL_TOOL, build/release/weights_format/voxtrav-model or on PATH).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
from typing import List

import numpy as np
import torch
import voxtrav_weights as vw

from . import crops as cr
from . import scoring
from .crops import MAX_VOXELS
from .model import VoxtravNet
from .native import REPO, native
from .scoring import THRESHOLDS

def calibrate(fp32_path: str, calib: List[cr.Crop]) -> List[float]:
    net = native.Network(fp32_path, MAX_VOXELS)
    net.record_ranges(True)
    for c in calib:
        net.run(c.inputs)
    return list(net.ranges())


def tune_threshold(fp32_path: str, crops: List[cr.Crop], channels: int, out_path: str):
    """Rewrites the fp32 file with the pruning threshold (arch.decoder.prune_threshold, one for
    every level) that minimises the paper's RMSE of the C++ executor on `crops` (training crops:
    the class-balanced BCE calibrates the logits for balanced classes, not for the metric).
    Returns {threshold: rmse}."""
    m = vw.read(fp32_path)
    scores = scoring.threshold_sweep(fp32_path, crops, channels, THRESHOLDS)
    best = min(scores, key=lambda t: scores[t])
    meta = dict(m.metadata)
    meta["provenance.prune_threshold_tuned_on"] = f"{len(crops)} training crops, grid {list(THRESHOLDS)}"
    vw.write(out_path, dataclasses.replace(m, arch=dataclasses.replace(m.arch, prune_threshold=float(best)),
                                           metadata=meta))
    return scores


def quantize(fp32_path: str, int8_path: str, calib: List[cr.Crop]) -> None:
    native.quantize(fp32_path, calibrate(fp32_path, calib), int8_path)


def model_tool() -> str:
    for p in (os.environ.get("VOXTRAV_MODEL_TOOL", ""),
              os.path.join(REPO, "build", "release", "weights_format", "voxtrav-model"),
              shutil.which("voxtrav-model") or ""):
        if p and os.access(p, os.X_OK):
            return p
    return ""


def check(path: str) -> None:
    tool = model_tool()
    if not tool:
        print(f"export: voxtrav-model not built; {path} not checked by it", file=sys.stderr)
        return
    r = subprocess.run([tool, "check", path], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"voxtrav-model check {path}: {r.stdout}{r.stderr}")


def parity(net: VoxtravNet, fp32_path: str, crops: List[cr.Crop]):
    """(max mean-absolute difference per crop, identical kept sets on every crop) between the torch
    model in eval mode and the C++ fp32 executor on the exported file."""
    cpp = native.Network(fp32_path, MAX_VOXELS)
    net.eval()
    worst, same = 0.0, True
    with torch.no_grad():
        for c in crops:
            out = net([c.inputs])
            ref_c = out.coords.coords[0]
            ref_v = torch.sigmoid(out.logits).numpy()
            got_c, got_v = cpp.run(c.inputs)
            if got_c.shape != ref_c.shape or not np.array_equal(got_c, ref_c):
                same = False
                continue
            if len(ref_v):
                worst = max(worst, float(np.abs(got_v - ref_v).mean()))
    return worst, same


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="calibrate and quantize a trained run's fp32 model")
    p.add_argument("--run", required=True, help="training output directory (model_fp32.vxw)")
    p.add_argument("--calib", nargs="+", required=True, help="calibration crop files (.npz)")
    p.add_argument("--crops", type=int, default=64, help="calibration crops used")
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--keep-threshold", action="store_true",
                   help="keep the trained file's pruning threshold (default: tune it on the calibration crops)")
    a = p.parse_args(argv)
    fp32 = os.path.join(a.run, "model_fp32.vxw")
    int8 = os.path.join(a.run, "model_int8.vxw")
    crops = [c for f in a.calib for c in cr.load(f)]
    rng = np.random.default_rng(a.seed)
    pick = rng.choice(len(crops), size=min(a.crops, len(crops)), replace=False)
    calib = [crops[i] for i in pick]
    if not a.keep_threshold:
        scores = tune_threshold(fp32, calib, vw.read(fp32).arch.output_channels, fp32)
        best = min(scores, key=lambda t: scores[t])
        print("export: pruning threshold " + ", ".join(f"{t:g}: {r:.4f}" for t, r in scores.items()) +
              f" -> {best:g}")
    quantize(fp32, int8, calib)
    check(fp32)
    check(int8)
    print(f"export: wrote {int8} ({os.path.getsize(int8)} bytes) from {len(pick)} calibration crops")
    return 0


if __name__ == "__main__":
    sys.exit(main())

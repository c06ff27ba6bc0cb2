"""The C++ executor's scores in the paper's metric: a model file run through
_voxtrav_native.Network (runtime/src/network with its own pruning) on crops, its RMSE over TP, FN
and FP voxels (metric.py), and the pruning-threshold sweep on the grid THRESHOLDS.

Shared by evaluate (Table II, baselines, renders), export (tune_threshold) and train (validation),
so neither of evaluate and export imports the other for it.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from typing import Dict, List

import voxtrav_weights as vw

from . import crops as cr
from . import metric
from .crops import MAX_VOXELS
from .native import native

# Pruning thresholds (arch.decoder.prune_threshold, one for every level) that export tunes over
# and evaluate and train sweep.
THRESHOLDS = (-1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


def run_model(path: str, crops: List[cr.Crop]):
    """[(kept coords, traversability)] of the C++ executor on every crop."""
    net = native.Network(path, MAX_VOXELS)
    return [net.run(c.inputs) for c in crops]


def rmse(path: str, crops: List[cr.Crop], channels: int) -> metric.Rmse:
    r = metric.Rmse()
    for c, (coords, vals) in zip(crops, run_model(path, crops)):
        r.add(metric.rmse_terms(coords, vals, c, channels))
    return r


def threshold_sweep(fp32_path: str, crops: List[cr.Crop], channels: int, grid) -> Dict[float, float]:
    """{pruning threshold: paper RMSE of the C++ executor} for the fp32 file re-written with each
    threshold of `grid` (arch.decoder.prune_threshold, one for every level)."""
    m = vw.read(fp32_path)
    scores = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = os.path.join(d, "sweep.vxw")
        for t in grid:
            vw.write(tmp, dataclasses.replace(m, arch=dataclasses.replace(m.arch, prune_threshold=float(t))))
            scores[float(t)] = rmse(tmp, crops, channels).value
    return scores

"""The paper's metric and the training losses, both over the crop's label semantics (crops.py).

RMSE over TP, FN and FP voxels: for the predicted (kept) set P and the target set T, a voxel of
P u T contributes (prediction - label)^2 per channel, where a voxel missing from P has prediction 0
("non-instantiated voxels count as traversability 0") and a voxel missing from T has label 0; true
negatives (in neither) are excluded, and so are `ignore` voxels (never evaluated by the labeller)
and undefined (NaN) label channels.
"""

from __future__ import annotations

import dataclasses
from typing import List

import numpy as np
import torch

from . import sparse
from .crops import Crop
from .model import ForwardOut


@dataclasses.dataclass
class Rmse:
    sum_sq: float = 0.0
    count: int = 0
    tp: int = 0
    fp: int = 0
    fn: int = 0

    def add(self, other: "Rmse") -> None:
        for f in dataclasses.fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))

    @property
    def value(self) -> float:
        return float(np.sqrt(self.sum_sq / self.count)) if self.count else float("nan")


def rmse_terms(coords: np.ndarray, values: np.ndarray, crop: Crop, channels: int) -> Rmse:
    """coords int32 [n, 3] kept level-0 cells, values [n, C] traversability in [0, 1]."""
    lab = crop.labels(channels)
    tkeys = sparse.pack(crop.targets)
    order = np.argsort(tkeys)
    tkeys = tkeys[order]
    lab = lab[order]
    ikeys = np.sort(sparse.pack(crop.ignore))
    in_t = sparse.member(coords, tkeys)
    in_i = sparse.member(coords, ikeys) & ~in_t
    r = Rmse()
    pk = sparse.pack(coords)
    # TP
    tp_rows = np.flatnonzero(in_t)
    lrows = np.searchsorted(tkeys, pk[tp_rows])
    d = values[tp_rows] - lab[lrows]
    ok = ~np.isnan(d)
    r.sum_sq += float(np.sum(d[ok] ** 2))
    r.count += int(ok.sum())
    r.tp = len(tp_rows)
    # FP (label 0)
    fp_rows = np.flatnonzero(~in_t & ~in_i)
    r.sum_sq += float(np.sum(values[fp_rows] ** 2))
    r.count += int(values[fp_rows].size)
    r.fp = len(fp_rows)
    # FN (prediction 0)
    found = np.zeros(len(tkeys), bool)
    found[lrows] = True
    fn_lab = lab[~found]
    ok = ~np.isnan(fn_lab)
    r.sum_sq += float(np.sum(fn_lab[ok] ** 2))
    r.count += int(ok.sum())
    r.fn = int((~found).sum())
    return r


def level_targets(crops: List[Crop], levels: int):
    """Per decoder level j (level L-1-j), per sample: sorted keys of the downsampled targets and
    of the ignore cells that hold no target."""
    keep, ign = [], []
    for j in range(levels):
        lv = levels - 1 - j
        kt, ki = [], []
        for c in crops:
            t = np.sort(sparse.pack(sparse.downsample(c.targets, lv)))
            i = np.sort(sparse.pack(sparse.downsample(c.ignore, lv)))
            kt.append(t)
            ki.append(np.setdiff1d(i, t, assume_unique=True))
        keep.append(kt)
        ign.append(ki)
    return keep, ign


def losses(out: ForwardOut, crops: List[Crop], keep, ign, channels: int, mse_weight: float = 5.0):
    """(total, per-level BCE list, MSE): class-balanced BCE of every decoder level's pruning logits
    against the downsampled target (ignore cells weigh 0), and MSE of the head's traversability on
    the true-positive voxels (with the enforced mask: every target voxel)."""
    bces = []
    for j, lv in enumerate(out.levels):
        y = np.concatenate([sparse.member(c, t) for c, t in zip(lv.candidates.coords, keep[j])])
        w = ~np.concatenate([sparse.member(c, i) for c, i in zip(lv.candidates.coords, ign[j])])
        pos = float((y & w).sum())
        neg = float((~y & w).sum())
        pw = torch.tensor(min(max(neg / max(pos, 1.0), 1.0), 100.0))
        yt = torch.from_numpy(y.astype(np.float32))
        wt = torch.from_numpy(w.astype(np.float32))
        l = torch.nn.functional.binary_cross_entropy_with_logits(lv.logits, yt, weight=wt, pos_weight=pw,
                                                                 reduction="sum")
        bces.append(l / max(wt.sum().item(), 1.0))
    preds, labs = [], []
    offs = out.coords.offsets
    for s, c in enumerate(crops):
        coords = out.coords.coords[s]
        tk = sparse.pack(c.targets)
        order = np.argsort(tk)
        rows = np.searchsorted(tk[order], sparse.pack(coords))
        rows = np.clip(rows, 0, max(len(tk) - 1, 0))
        hit = (tk[order][rows] == sparse.pack(coords)) if len(tk) else np.zeros(len(coords), bool)
        lab = c.labels(channels)[order][rows]
        lab = np.where(hit[:, None], lab, np.nan)
        labs.append(lab)
        preds.append(torch.arange(offs[s], offs[s + 1]))
    lab = torch.from_numpy(np.concatenate(labs).astype(np.float32))
    pred = torch.sigmoid(out.logits[torch.cat(preds)])
    ok = ~torch.isnan(lab)
    mse = ((pred - torch.nan_to_num(lab)) ** 2 * ok).sum() / ok.sum().clamp(min=1)
    total = sum(bces) + mse_weight * mse
    return total, [b.item() for b in bces], mse.item()


def keep_nothing(crop: Crop, channels: int) -> Rmse:
    """Trivial baseline: nothing kept, so every target is a false negative (prediction 0)."""
    return rmse_terms(np.zeros((0, 3), np.int32), np.zeros((0, channels), np.float32), crop, channels)


def mean_value(crop: Crop, channels: int, mean: np.ndarray) -> Rmse:
    """Trivial baseline: every occupied input cell kept at `mean` ([C], the training set's mean
    traversability per channel)."""
    vals = np.broadcast_to(np.asarray(mean, np.float32), (len(crop.inputs), channels))
    return rmse_terms(crop.inputs, vals, crop, channels)


def label_mean(crops: List[Crop], channels: int) -> np.ndarray:
    """[C] mean label over every target voxel of `crops` (undefined channels skipped)."""
    lab = np.concatenate([c.labels(channels) for c in crops])
    return np.nanmean(lab, axis=0).astype(np.float32)

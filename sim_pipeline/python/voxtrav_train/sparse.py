"""Sparse 3D convolution in plain PyTorch on the runtime's own rulebooks.

Theory of operation
-------------------
A batch is a list of per-sample coordinate sets (SparseBatch); their feature rows are stacked in
sample order into one [sum n_b, C] tensor, so batch norm sees the whole batch. Every coordinate
decision is taken by the C++ RulebookBuilder (kernels/rulebook.hpp) for each sample alone, exactly
as the runtime takes it for one window; the per-sample pair lists are then shifted by the
samples' row offsets and concatenated (a block-diagonal rulebook), so no voxel of one sample can
ever feed another.

A convolution with kernel volume K evaluates y[o] = b + sum_{(o, k, i) in pairs} W[k] x[i]:
  gather   cols[o * K + k] = x[i] for every pair (each (o, k) occurs at most once, by the rulebook's
           invariant), into a zero [n_out * K, C_in] matrix
  matmul   y = cols.view(n_out, K * C_in) @ W  (W in the file's [C_out, K, C_in] order, permuted)
  scatter  autograd's backward of the gather scatter-adds the column gradients back into x
This is the im2col form of gather-matmul-scatter-add: one GEMM per layer instead of K small ones.
Weights keep the model file's layout [C_out, K, C_in] so export is a plain copy.

Allocation: everything allocates (training code). Thread-safety: a builder per process.
"""

from __future__ import annotations

import dataclasses
from typing import List, Sequence, Tuple

import numpy as np
import torch

from .native import native


@dataclasses.dataclass
class SparseBatch:
    """Per-sample sorted unique int32 [n_b, 3] coordinates, all at `level`."""
    coords: List[np.ndarray]
    level: int

    @property
    def sizes(self) -> np.ndarray:
        return np.array([len(c) for c in self.coords], dtype=np.int64)

    @property
    def offsets(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(self.sizes)]).astype(np.int64)

    @property
    def n(self) -> int:
        return int(self.sizes.sum())


@dataclasses.dataclass
class ConvMap:
    """A batch's concatenated rulebook: column index o * K + k and input row of every pair."""
    cols: torch.Tensor   # int64 [P]
    rows: torch.Tensor   # int64 [P]
    n_out: int
    kvol: int


def _concat(parts: Sequence[Tuple[np.ndarray, np.ndarray, np.ndarray]], in_off: np.ndarray,
            out_off: np.ndarray, kvol: int) -> Tuple[np.ndarray, np.ndarray]:
    cols, rows = [], []
    for b, (offset_begin, ins, outs) in enumerate(parts):
        kid = np.repeat(np.arange(kvol, dtype=np.int64), np.diff(offset_begin.astype(np.int64)))
        cols.append((outs.astype(np.int64) + out_off[b]) * kvol + kid)
        rows.append(ins.astype(np.int64) + in_off[b])
    if not cols:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(cols), np.concatenate(rows)


def build(builder, batch: SparseBatch, kernel: int, transposed: bool) -> Tuple[SparseBatch, ConvMap]:
    """Strided (level -> level + 1) or generative transposed (level -> level - 1) map of a batch."""
    fn = builder.transposed if transposed else builder.strided
    outs, parts = [], []
    for c in batch.coords:
        oc, ob, ins, ous = fn(c, batch.level, kernel)
        outs.append(oc)
        parts.append((ob, ins, ous))
    out = SparseBatch(outs, batch.level + (-1 if transposed else 1))
    kvol = kernel ** 3
    cols, rows = _concat(parts, batch.offsets, out.offsets, kvol)
    return out, ConvMap(torch.from_numpy(cols), torch.from_numpy(rows), out.n, kvol)


def conv(x: torch.Tensor, cmap: ConvMap, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """y = sparse convolution of rows x [n_in, C_in] with weight [C_out, K, C_in] and bias [C_out]."""
    cout, kvol, cin = weight.shape
    if kvol != cmap.kvol or x.shape[1] != cin:
        raise ValueError(f"weight {tuple(weight.shape)} does not fit the map (K={cmap.kvol}) or "
                         f"input channels {x.shape[1]}")
    cols = x.new_zeros(cmap.n_out * kvol, cin).index_copy(0, cmap.cols, x.index_select(0, cmap.rows))
    w = weight.permute(1, 2, 0).reshape(kvol * cin, cout)
    return cols.view(cmap.n_out, kvol * cin) @ w + bias


def union(a: SparseBatch, b: SparseBatch) -> Tuple[SparseBatch, torch.Tensor, torch.Tensor]:
    """Per-sample union (kernels::UnionCoords) and the batch rows of a's and b's rows in it."""
    us, ma, mb = [], [], []
    off = 0
    for ca, cb in zip(a.coords, b.coords):
        u, map_a, map_b = native.union_coords(ca, cb)
        us.append(u)
        ma.append(map_a.astype(np.int64) + off)
        mb.append(map_b.astype(np.int64) + off)
        off += len(u)
    return (SparseBatch(us, a.level), torch.from_numpy(np.concatenate(ma)),
            torch.from_numpy(np.concatenate(mb)))


_KEY_BITS = 21  # per axis, as kernels/coords.hpp's coordinate keys


def pack(coords: np.ndarray) -> np.ndarray:
    """One int64 key per coordinate, ordered like the coordinates (x, then y, then z)."""
    c = coords.astype(np.int64)
    return (c[:, 0] << (2 * _KEY_BITS)) | (c[:, 1] << _KEY_BITS) | c[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    """int32 [n, 3] coordinates of pack's keys."""
    mask = (1 << _KEY_BITS) - 1
    return np.stack([keys >> (2 * _KEY_BITS), (keys >> _KEY_BITS) & mask, keys & mask], axis=1).astype(np.int32)


def member(coords: np.ndarray, sorted_keys: np.ndarray) -> np.ndarray:
    """Boolean [n]: is each coordinate's key in `sorted_keys` (ascending)?"""
    if len(sorted_keys) == 0 or len(coords) == 0:
        return np.zeros(len(coords), dtype=bool)
    k = pack(coords)
    pos = np.clip(np.searchsorted(sorted_keys, k), 0, len(sorted_keys) - 1)
    return sorted_keys[pos] == k


def downsample(coords: np.ndarray, levels: int) -> np.ndarray:
    """The sorted unique ancestors of level-0 coordinates `levels` levels up."""
    if len(coords) == 0:
        return np.zeros((0, 3), np.int32)
    return np.unique(coords >> levels, axis=0).astype(np.int32)

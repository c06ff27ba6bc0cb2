"""The traversability network exactly as the runtime executes it (runtime/.../network.hpp,
weights_format/SPEC.md section 3), built from the same Architecture the model file carries.

  enc i   strided sparse conv (kernel k_i, stride 2) -> BatchNorm -> ELU          level i+1
  dec j   generative transposed conv (kernel d_j) -> BatchNorm -> ELU            level L-1-j
          + encoder features of that level on the union of both sets (skip[j])
          1x1x1 pruning head -> logit; keep logit > prune_threshold (inference) or the target's
          downsampled voxels (training: "the correct pruning mask is enforced")
  head    1x1x1 conv to C channels; traversability = sigmoid

Batch norm is folded into the convolutions at export (export.py); in eval mode this module and
the folded file compute the same function. Coordinates are window cells (crops.py).
"""

from __future__ import annotations

import dataclasses
from typing import Dict, List, Optional

import numpy as np
import torch
import voxtrav_weights as vw
from torch import nn

from . import sparse
from .native import native

MEANINGS = {1: "total", 18: "orientation", 4: "motion_direction"}
SKIPS = {"m1": [1, 1, 1, 1, 0], "m2": [1, 1, 0, 0, 0]}


def architecture(skips: str = "m2", channels: int = 1) -> vw.Architecture:
    """The paper's network (encoder 8-16-32-64-128, kernel 4) with M1 or M2 skips, c outputs."""
    a = vw.Architecture(decoder_skip=list(SKIPS[skips]), output_channels=channels,
                        output_meaning=MEANINGS[channels])
    a.validate()
    return a


@dataclasses.dataclass
class LevelOut:
    """One decoder level of a forward pass: the candidate voxels and their pruning logits."""
    level: int
    candidates: sparse.SparseBatch   # the (union) set the pruning head scored
    logits: torch.Tensor             # [candidates.n]
    kept: sparse.SparseBatch


@dataclasses.dataclass
class ForwardOut:
    levels: List[LevelOut]
    coords: sparse.SparseBatch       # final kept level-0 voxels
    logits: torch.Tensor             # [coords.n, C] head logits (sigmoid = traversability)


class VoxtravNet(nn.Module):
    def __init__(self, arch: vw.Architecture, batch_norm: bool = True):
        """batch_norm=False builds the folded network of an exported file (from_model_file)."""
        super().__init__()
        arch.validate()
        self.arch = arch
        self.levels = arch.levels
        self.builder = native.RulebookBuilder(tuple(arch.input_dims))
        self.w = nn.ParameterDict()
        self.b = nn.ParameterDict()
        self.bn = nn.ModuleDict()
        self.act: List[str] = []  # layers followed by ELU (all but the pruning heads and the head)
        for name, cout, kvol, cin in arch.layers():
            key = name.replace(".", "_")
            std = (2.0 / (kvol * cin)) ** 0.5
            self.w[key] = nn.Parameter(torch.randn(cout, kvol, cin) * std)
            self.b[key] = nn.Parameter(torch.zeros(cout))
            if "prune" not in name and name != "head":
                if batch_norm:
                    self.bn[key] = nn.BatchNorm1d(cout)
                self.act.append(key)

    def _layer(self, name: str, x: torch.Tensor, cmap: Optional[sparse.ConvMap]) -> torch.Tensor:
        key = name.replace(".", "_")
        w, b = self.w[key], self.b[key]
        if cmap is None:  # 1x1x1
            y = x @ w[:, 0, :].t() + b
        else:
            y = sparse.conv(x, cmap, w, b)
        if key in self.bn:
            y = self.bn[key](y)
        if key in self.act:
            y = nn.functional.elu(y)
        return y

    def forward(self, inputs: List[np.ndarray],
                keep_targets: Optional[List[List[np.ndarray]]] = None) -> ForwardOut:
        """inputs: per sample sorted int32 [n, 3] occupied level-0 window cells.
        keep_targets: per decoder level j, per sample, the sorted packed keys (sparse.pack) of the
        voxels to keep (training); None = keep where the pruning logit exceeds the threshold."""
        a = self.arch
        batch = sparse.SparseBatch([np.ascontiguousarray(c, dtype=np.int32) for c in inputs], 0)
        x = torch.ones(batch.n, a.input_channels)
        enc_sets, enc_feats = [batch], [x]
        for i in range(self.levels):
            nxt, cmap = sparse.build(self.builder, enc_sets[-1], a.encoder_kernel[i], transposed=False)
            enc_feats.append(self._layer(f"enc{i}", enc_feats[-1], cmap))
            enc_sets.append(nxt)
        cur, f = enc_sets[-1], enc_feats[-1]
        outs: List[LevelOut] = []
        for j in range(self.levels):
            level = self.levels - 1 - j
            dset, cmap = sparse.build(self.builder, cur, a.decoder_kernel[j], transposed=True)
            d = self._layer(f"dec{j}", f, cmap)
            if a.decoder_skip[j]:
                uset, ma, mb = sparse.union(dset, enc_sets[level])
                e = enc_feats[level]
                u = d.new_zeros(uset.n, d.shape[1]).index_add(0, ma, d).index_add(0, mb, e)
                dset, d = uset, u
            logit = self._layer(f"dec{j}.prune", d, None)[:, 0]
            if keep_targets is not None:
                keep = np.concatenate([sparse.member(c, t) for c, t in zip(dset.coords, keep_targets[j])])
            else:
                keep = (logit.detach() > a.prune_threshold).numpy()
            offs = dset.offsets
            kept = sparse.SparseBatch([c[keep[offs[s]:offs[s + 1]]] for s, c in enumerate(dset.coords)],
                                      level)
            outs.append(LevelOut(level, dset, logit, kept))
            idx = torch.from_numpy(np.flatnonzero(keep))
            cur, f = kept, d.index_select(0, idx)
        head = self._layer("head", f, None)
        return ForwardOut(outs, cur, head)

    # --- export ---------------------------------------------------------------------------------

    def folded_tensors(self) -> Dict[str, np.ndarray]:
        """Every tensor of the fp32 model file, batch norm (running statistics) folded in:
        W' = W * g / sqrt(var + eps) per output channel, b' = (b - mean) * g / sqrt(var + eps) + beta."""
        t = {}
        with torch.no_grad():
            for name, _, _, _ in self.arch.layers():
                key = name.replace(".", "_")
                w = self.w[key].detach().double()
                b = self.b[key].detach().double()
                if key in self.bn:
                    bn = self.bn[key]
                    s = bn.weight.double() / torch.sqrt(bn.running_var.double() + bn.eps)
                    w = w * s[:, None, None]
                    b = (b - bn.running_mean.double()) * s + bn.bias.double()
                t[name + ".weight"] = w.float().numpy().copy()
                t[name + ".bias"] = b.float().numpy().copy()
        return t

    def to_model_file(self, path: str, metadata: Dict[str, vw.MetaValue]) -> None:
        arch = dataclasses.replace(self.arch, mode="fp32")
        vw.write(path, vw.Model(arch=arch, tensors=self.folded_tensors(), metadata=dict(metadata)))


def from_model_file(path: str) -> VoxtravNet:
    """The folded (batch-norm-free) network of an fp32 model file, for parity checks."""
    m = vw.read(path)
    if m.arch.mode != "fp32":
        raise ValueError(f"{path} is {m.arch.mode}, not fp32")
    net = VoxtravNet(m.arch, batch_norm=False)
    with torch.no_grad():
        for name, _, _, _ in m.arch.layers():
            key = name.replace(".", "_")
            net.w[key].copy_(torch.from_numpy(np.asarray(m.tensors[name + ".weight"], np.float32)))
            net.b[key].copy_(torch.from_numpy(np.asarray(m.tensors[name + ".bias"], np.float32)))
    return net.eval()

"""Sparse convolution on the C++ rulebooks against dense PyTorch convolution, and its gradients."""

import numpy as np
import pytest
import torch

from voxtrav_train import sparse
from voxtrav_train.native import native

D = 8


def random_set(rng, n, extent=D):
    keys = np.unique(sparse.pack(rng.integers(0, extent, size=(n, 3)).astype(np.int32)))
    return np.stack([keys >> 42, (keys >> 21) & 0x1FFFFF, keys & 0x1FFFFF], 1).astype(np.int32)


def dense(coords, feats, extent):
    v = torch.zeros(1, feats.shape[1], extent, extent, extent, dtype=feats.dtype)
    v[0, :, coords[:, 0], coords[:, 1], coords[:, 2]] = feats.t()
    return v


def test_strided_k4_equals_dense_conv3d():
    rng = np.random.default_rng(0)
    coords = random_set(rng, 120)
    cin, cout, k = 3, 5, 4
    x = torch.randn(len(coords), cin, dtype=torch.float64)
    w = torch.randn(cout, k ** 3, cin, dtype=torch.float64)
    b = torch.randn(cout, dtype=torch.float64)
    builder = native.RulebookBuilder((D, D, D))
    out, cmap = sparse.build(builder, sparse.SparseBatch([coords], 0), k, transposed=False)
    y = sparse.conv(x, cmap, w, b)
    # Offsets d = -1..2 per axis: conv3d with padding 1; weight index ((dx+1)*4 + (dy+1))*4 + (dz+1).
    w3 = w.reshape(cout, k, k, k, cin).permute(0, 4, 1, 2, 3)
    ref = torch.nn.functional.conv3d(dense(coords, x, D), w3, b, stride=2, padding=1)
    oc = out.coords[0]
    assert np.array_equal(oc, np.unique(coords // 2, axis=0)), "output set = occupied coarse cells"
    assert torch.allclose(y, ref[0, :, oc[:, 0], oc[:, 1], oc[:, 2]].t(), atol=1e-10)


def test_transposed_k2_equals_dense_conv_transpose3d():
    rng = np.random.default_rng(1)
    coarse = random_set(rng, 30, D // 2)
    cin, cout, k = 4, 2, 2
    x = torch.randn(len(coarse), cin, dtype=torch.float64)
    w = torch.randn(cout, k ** 3, cin, dtype=torch.float64)
    b = torch.randn(cout, dtype=torch.float64)
    builder = native.RulebookBuilder((D, D, D))
    out, cmap = sparse.build(builder, sparse.SparseBatch([coarse], 1), k, transposed=True)
    assert len(out.coords[0]) == 8 * len(coarse), "every coarse voxel spawns its 8 children"
    y = sparse.conv(x, cmap, w, b)
    wt = w.reshape(cout, k, k, k, cin).permute(4, 0, 1, 2, 3)
    ref = torch.nn.functional.conv_transpose3d(dense(coarse, x, D // 2), wt, b, stride=2)
    oc = out.coords[0]
    assert torch.allclose(y, ref[0, :, oc[:, 0], oc[:, 1], oc[:, 2]].t(), atol=1e-10)


@pytest.mark.parametrize("transposed", [False, True])
def test_gradients(transposed):
    rng = np.random.default_rng(2)
    coords = random_set(rng, 40, D // 2 if transposed else D)
    builder = native.RulebookBuilder((D, D, D))
    _, cmap = sparse.build(builder, sparse.SparseBatch([coords], 1 if transposed else 0),
                           2 if transposed else 4, transposed=transposed)
    x = torch.randn(len(coords), 2, dtype=torch.float64, requires_grad=True)
    w = torch.randn(3, cmap.kvol, 2, dtype=torch.float64, requires_grad=True)
    b = torch.randn(3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x_, w_, b_: sparse.conv(x_, cmap, w_, b_), (x, w, b))


def test_batch_rulebook_is_block_diagonal():
    rng = np.random.default_rng(3)
    a, b_ = random_set(rng, 60), random_set(rng, 80)
    builder = native.RulebookBuilder((D, D, D))
    w = torch.randn(4, 64, 1, dtype=torch.float64)
    bias = torch.zeros(4, dtype=torch.float64)
    _, both = sparse.build(builder, sparse.SparseBatch([a, b_], 0), 4, transposed=False)
    y = sparse.conv(torch.ones(len(a) + len(b_), 1, dtype=torch.float64), both, w, bias)
    _, ma = sparse.build(builder, sparse.SparseBatch([a], 0), 4, transposed=False)
    _, mb = sparse.build(builder, sparse.SparseBatch([b_], 0), 4, transposed=False)
    ya = sparse.conv(torch.ones(len(a), 1, dtype=torch.float64), ma, w, bias)
    yb = sparse.conv(torch.ones(len(b_), 1, dtype=torch.float64), mb, w, bias)
    assert torch.equal(y, torch.cat([ya, yb]))

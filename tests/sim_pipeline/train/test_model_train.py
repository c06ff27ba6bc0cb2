"""The network against the C++ executor, export and quantization, and the training command
(single process with resume, and two processes under torchrun)."""

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from voxtrav_train import crops as cr, evaluate, export, sparse, train
from voxtrav_train.model import VoxtravNet, architecture, from_model_file

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
SHIPPED = os.path.join(REPO, "models")


def randomized(skips, channels, seed=0):
    """A network with random weights and random batch-norm statistics, in eval mode; the pruning
    heads are biased to keep about half of the voxels so the decoder has work at every level."""
    torch.manual_seed(seed)
    net = VoxtravNet(architecture(skips, channels))
    with torch.no_grad():
        for bn in net.bn.values():
            bn.running_mean.uniform_(-0.5, 0.5)
            bn.running_var.uniform_(0.5, 2.0)
            bn.weight.uniform_(0.5, 1.5)
            bn.bias.uniform_(-0.2, 0.2)
        for k in net.w:
            if "prune" in k:
                net.w[k].mul_(0.1)
                net.b[k].fill_(0.05)
    return net.eval()


@pytest.mark.parametrize("skips,channels", [("m2", 1), ("m1", 18), ("m2", 4)])
def test_folded_export_matches_torch_and_cpp(crops, tmp_path, skips, channels):
    net = randomized(skips, channels)
    path = str(tmp_path / "m.vxw")
    net.to_model_file(path, {"provenance.dataset": "test"})
    export.check(path)
    worst, same = export.parity(net, path, cr.load(crops))
    assert same, "the C++ executor must keep exactly the voxels torch keeps"
    assert worst <= 1e-4
    folded = from_model_file(path)
    worst2, same2 = export.parity(folded, path, cr.load(crops))
    assert same2 and worst2 <= 1e-4


def test_batched_forward_equals_single(crops):
    net = randomized("m2", 1)
    cs = cr.load(crops)[:3]
    with torch.no_grad():
        both = net([c.inputs for c in cs])
        offs = both.coords.offsets
        for s, c in enumerate(cs):
            one = net([c.inputs])
            assert np.array_equal(one.coords.coords[0], both.coords.coords[s])
            assert torch.allclose(one.logits, both.logits[offs[s]:offs[s + 1]], atol=1e-5)


def test_training_learns_resumes_and_exports(crops, tmp_path):
    a = str(tmp_path / "a")
    args = ["--train", crops, "--val", crops, "--steps", "8", "--batch", "2", "--ckpt-every", "4",
            "--val-every", "8", "--no-progress", "--seed", "3"]
    assert train.main(args + ["--out", a]) == 0
    hist = train.json.load(open(os.path.join(a, "history.json")))
    assert len(hist["val"]) == 1 and np.isfinite(hist["val"][0]["rmse"])
    assert os.path.getsize(os.path.join(a, "loss.png")) > 1000
    # Interrupted at step 4 and resumed == 8 steps in one go.
    b = str(tmp_path / "b")
    assert train.main(args + ["--out", b, "--stop-at", "4"]) == 0
    assert torch.load(os.path.join(b, "checkpoint.pt"))["step"] == 4
    assert not os.path.exists(os.path.join(b, "model_fp32.vxw"))
    assert train.main(args + ["--out", b, "--resume"]) == 0
    wa = torch.load(os.path.join(a, "checkpoint.pt"))["model"]
    wb = torch.load(os.path.join(b, "checkpoint.pt"))["model"]
    for k in wa:
        assert torch.equal(wa[k], wb[k]), k
    export.main(["--run", a, "--calib", crops, "--crops", "4"])
    assert os.path.exists(os.path.join(a, "model_int8.vxw"))
    export.check(os.path.join(a, "model_int8.vxw"))


def test_training_initialised_from_another_run(crops, tmp_path):
    """--init-from starts a new run from another run's weights (fresh optimiser), with target
    dropout, the blind spot and the lift (all three on, so their code runs) recorded in the
    provenance; a learning rate of ~0 keeps those weights."""
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    args = ["--train", crops, "--val", crops, "--batch", "2", "--ckpt-every", "1", "--val-every", "100",
            "--no-progress", "--final-from", "last"]
    assert train.main(args + ["--steps", "2", "--seed", "3", "--out", a]) == 0
    init = os.path.join(a, "checkpoint.pt")
    assert train.main(args + ["--steps", "1", "--seed", "8", "--lr", "1e-12", "--target-dropout", "0.5",
                              "--blind-spot", "0.6", "--lift", "2", "--init-from", init, "--out", b]) == 0
    wa, wb = torch.load(init)["model"], torch.load(os.path.join(b, "checkpoint.pt"))["model"]
    weights = [k for k in wa if wa[k].is_floating_point() and "running" not in k]  # not batch-norm statistics
    assert weights and all(torch.allclose(wa[k], wb[k], atol=1e-6) for k in weights)
    # Negative control: the same run without --init-from ends far from a's weights.
    c = str(tmp_path / "c")
    assert train.main(args + ["--steps", "1", "--seed", "8", "--lr", "1e-12", "--out", c]) == 0
    wc = torch.load(os.path.join(c, "checkpoint.pt"))["model"]
    assert not all(torch.allclose(wa[k], wc[k], atol=1e-3) for k in weights)
    from voxtrav_train.model import vw
    meta = vw.read(os.path.join(b, "model_fp32.vxw")).metadata
    assert meta["provenance.init_from"] == init and meta["provenance.target_dropout"] == 0.5
    assert meta["provenance.blind_spot_m"] == 0.6 and meta["provenance.lift"] == 2


def test_training_lowers_the_loss(crops, tmp_path):
    """60 steps on two fixed crops: the running loss at the end is well under the first one, and the
    validation point beats the untrained network's."""
    out = str(tmp_path / "fit")
    cs = cr.load(crops)[:2]
    two = str(tmp_path / "two.npz")
    cr.save(two, cs)
    args = ["--train", two, "--val", two, "--steps", "60", "--batch", "2", "--lr", "3e-3", "--val-every", "60",
            "--ckpt-every", "60", "--no-progress", "--seed", "4", "--final-from", "last", "--out", out]
    assert train.main(args) == 0
    hist = train.json.load(open(os.path.join(out, "history.json")))
    first, last = hist["train"][0]["loss"], hist["train"][-1]["loss"]
    assert last < 0.6 * first, (first, last)
    assert hist["val"][-1]["rmse"] < hist["val_baselines"]["keep_nothing"], hist


def test_training_on_the_fly_from_patches_resumes_bit_identically(patch, crops, tmp_path):
    args = ["--patches", patch, "--allow-edge", "--val", crops, "--steps", "6", "--batch", "2",
            "--ckpt-every", "3", "--val-every", "3", "--no-progress", "--seed", "5"]
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    assert train.main(args + ["--out", a]) == 0
    assert train.main(args + ["--out", b, "--stop-at", "3"]) == 0
    # A snapshot of the interrupted run: its best weights (step 3) in a model file elsewhere, the
    # run untouched (no model file, same checkpoint), so the resume below still matches `a`.
    snap = str(tmp_path / "snap")
    ck = os.path.getmtime(os.path.join(b, "checkpoint.pt"))
    assert train.main(args + ["--out", b, "--resume", "--snapshot", snap]) == 0
    from voxtrav_train.model import vw
    sm = vw.read(os.path.join(snap, "model_fp32.vxw")).metadata
    assert sm["provenance.steps"] == 3 and sm["provenance.steps_trained"] == 3
    assert sm["provenance.steps_scheduled"] == 6
    assert not os.path.exists(os.path.join(b, "model_fp32.vxw"))
    assert os.path.getmtime(os.path.join(b, "checkpoint.pt")) == ck
    assert train.main(args + ["--out", str(tmp_path / "none"), "--resume", "--snapshot", snap]) == 2
    assert train.main(args + ["--out", b, "--resume"]) == 0
    wa = torch.load(os.path.join(a, "checkpoint.pt"))["model"]
    wb = torch.load(os.path.join(b, "checkpoint.pt"))["model"]
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    hist = train.json.load(open(os.path.join(a, "history.json")))
    best = min(hist["val"], key=lambda h: h["rmse"])
    assert torch.load(os.path.join(a, "best.pt"))["step"] == best["step"]
    meta = vw.read(os.path.join(a, "model_fp32.vxw")).metadata
    assert meta["provenance.steps"] == best["step"] and meta["provenance.steps_trained"] == 6
    assert meta["provenance.input_mode"] == "surface" and meta["provenance.seed"] == 5
    assert len(meta["provenance.dataset_sha256"]) == 16


def test_training_on_lidar_inputs(patch, scene, crops, tmp_path):
    out = str(tmp_path / "lidar")
    assert train.main(["--patches", patch, "--allow-edge", "--input-mode", "lidar", "--scenes",
                       os.path.dirname(scene), "--val", crops, "--steps", "2", "--batch", "2",
                       "--no-progress", "--out", out]) == 0
    from voxtrav_train.model import vw
    assert vw.read(os.path.join(out, "model_fp32.vxw")).metadata["provenance.input_mode"] == "lidar"


def test_two_process_training_under_torchrun(crops, tmp_path):
    out = str(tmp_path / "ddp")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
                        # Debian torch 1.13 on Python 3.11: the default "0" of --redirects / --tee
                        # parses to None (IntFlag iteration skips 0) and torchrun crashes; "1" works.
                        "--redirects", "1", "--tee", "1", "--log_dir", str(tmp_path / "logs"),
                        "-m", "voxtrav_train.train", "--train", crops, "--steps", "3", "--batch", "4",
                        "--no-progress", "--out", out], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 ranks in sync" in r.stdout
    assert os.path.exists(os.path.join(out, "model_fp32.vxw"))


def test_shipped_model_parity_and_int8_rmse(crops):
    """The committed default model: the C++ fp32 executor equals torch on held-out crops, and the
    int8 file's RMSE is within 0.01 of the fp32 file's."""
    fp32 = os.path.join(SHIPPED, "voxtrav_fp32.vxw")
    int8 = os.path.join(SHIPPED, "voxtrav.vxw")
    assert os.path.exists(fp32) and os.path.exists(int8), "models/ must hold the shipped model"
    cs = cr.load(crops)
    worst, same = export.parity(from_model_file(fp32), fp32, cs)
    assert same and worst <= 1e-4
    r32 = evaluate.rmse(fp32, cs, 1).value
    r8 = evaluate.rmse(int8, cs, 1).value
    assert abs(r8 - r32) <= 0.01, (r32, r8)
    # Pruning decisions: int8 and fp32 keep or drop the same voxel (over every input voxel and
    # every kept one) at least 99 % of the time; the value difference is reported.
    disagree = population = 0
    diffs = []
    for c, (ca, va), (cb, vb) in zip(cs, evaluate.run_model(fp32, cs), evaluate.run_model(int8, cs)):
        ka, kb = sparse.pack(ca), sparse.pack(cb)
        population += len(np.union1d(np.union1d(ka, kb), sparse.pack(c.inputs)))
        disagree += len(np.setxor1d(ka, kb))
        _, ia, ib = np.intersect1d(ka, kb, return_indices=True)
        diffs.append(np.abs(va[ia] - vb[ib]).ravel())
    d = np.concatenate(diffs)
    print(f"shipped model: fp32 RMSE {r32:.4f}, int8 {r8:.4f}; decisions agree on "
          f"{1 - disagree / population:.4%}; |int8 - fp32| mean {d.mean():.4f} max {d.max():.4f}")
    assert disagree <= 0.01 * population

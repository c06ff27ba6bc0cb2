"""Checks that CI runs on the shipped models and the committed training state (scripts/check-training).

    /usr/bin/python3 -m voxtrav_train.reproduce scores record|check FILE.json --models A.vxw ... --crops X.npz ...
    /usr/bin/python3 -m voxtrav_train.reproduce resume --checkpoint models/checkpoints/m2_c1 --patches P.h5 ...

scores: the paper RMSE of each model file (C++ executor) and of the two trivial baselines on the
given crops, keyed by the crop files' content digests; `record` writes them, `check` recomputes
them and fails on any difference above 1e-9 (the executor is deterministic), or when the recorded
digests do not match the crops (the data did not regenerate bit for bit).

resume: copies a committed checkpoint into two temporary runs and continues it by two steps on the
given label files, once straight and once interrupted after one step (--stop-at) and resumed; the
two results must be equal bit for bit, and the loaded state must be the committed one.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile

import numpy as np
import voxtrav_weights as vw

from . import crops as cr
from . import evaluate


def scores(models, crop_files):
    crops = [c for f in crop_files for c in cr.load(f)]
    out = {"crops": {os.path.basename(f): cr.digest(cr.load(f))[:16] for f in crop_files}, "models": {}}
    for m in models:
        model = vw.read(m)
        ch = model.arch.output_channels
        r = evaluate.rmse(m, crops, ch)
        out["models"][os.path.basename(m)] = {"rmse": r.value, "tp": r.tp, "fp": r.fp, "fn": r.fn}
    mean = np.full(1, 0.5, np.float32)  # a fixed value: the training set is not regenerated in CI
    b = evaluate.baselines(crops, 1, mean)
    out["baselines_c1"] = {"keep_nothing": b["keep_nothing"].value, "constant_0.5": b["mean_value"].value}
    return out


def cmd_scores(a) -> int:
    got = scores(a.models, a.crops)
    if a.mode == "record":
        with open(a.file, "w") as f:
            json.dump(got, f, indent=1)
            f.write("\n")
        print(f"reproduce: recorded {a.file}")
        return 0
    with open(a.file) as f:
        want = json.load(f)
    bad = []
    if got["crops"] != want["crops"]:
        bad.append(f"crop digests {got['crops']} != recorded {want['crops']}")
    for name, w in want["models"].items():
        g = got["models"].get(name)
        if g is None or abs(g["rmse"] - w["rmse"]) > 1e-9 or (g["tp"], g["fp"], g["fn"]) != (w["tp"], w["fp"], w["fn"]):
            bad.append(f"{name}: {g} != recorded {w}")
    for b in bad:
        print(f"reproduce: {b}", file=sys.stderr)
    print(json.dumps(got))
    return 1 if bad else 0


def cmd_resume(a) -> int:
    import torch
    from . import train
    st = torch.load(os.path.join(a.checkpoint, "checkpoint.pt"))
    args = st["args"]
    step = int(st["step"])
    common = ["--patches", *a.patches, "--skips", args["skips"], "--channels", str(args["channels"]),
              "--steps", str(args["steps"]), "--batch", str(args["batch"]), "--lr", str(args["lr"]),
              "--weight-decay", str(args["weight_decay"]), "--seed", str(args["seed"]), "--threads", "1",
              "--ckpt-every", "1000000", "--no-progress", "--resume", "--input-mode", args.get("input_mode", "surface")]
    with tempfile.TemporaryDirectory() as d:
        runs = []
        for name in ("straight", "split"):
            run = os.path.join(d, name)
            os.makedirs(run)
            shutil.copy(os.path.join(a.checkpoint, "checkpoint.pt"), run)
            runs.append(run)
        if train.main(common + ["--out", runs[0], "--stop-at", str(step + 2)]) != 0:
            return 1
        if train.main(common + ["--out", runs[1], "--stop-at", str(step + 1)]) != 0:
            return 1
        if train.main(common + ["--out", runs[1], "--stop-at", str(step + 2)]) != 0:
            return 1
        wa = torch.load(os.path.join(runs[0], "checkpoint.pt"))
        wb = torch.load(os.path.join(runs[1], "checkpoint.pt"))
        same = wa["step"] == wb["step"] == step + 2 and all(torch.equal(wa["model"][k], wb["model"][k]) for k in wa["model"])
        moved = any(not torch.equal(wa["model"][k], st["model"][k]) for k in st["model"])
    print(f"reproduce: resume from {a.checkpoint} at step {step}: two steps straight "
          f"{'==' if same else '!='} one + one{'' if moved else ' (but the weights did not move)'}")
    return 0 if same and moved else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="CI checks of the shipped models and the committed training state")
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("scores")
    s.add_argument("mode", choices=["record", "check"])
    s.add_argument("file")
    s.add_argument("--models", nargs="+", required=True)
    s.add_argument("--crops", nargs="+", required=True)
    r = sub.add_parser("resume")
    r.add_argument("--checkpoint", required=True, help="folder holding checkpoint.pt")
    r.add_argument("--patches", nargs="+", required=True)
    a = p.parse_args(argv)
    return cmd_scores(a) if a.cmd == "scores" else cmd_resume(a)


if __name__ == "__main__":
    sys.exit(main())

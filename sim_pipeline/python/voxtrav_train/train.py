"""voxtrav training command.

    /usr/bin/python3 -m voxtrav_train.train --patches labels/train_*.h5 --val crops/val_*.npz \
        --skips m2 --channels 1 --steps 30000 --out runs/m2_c1
    (or --train crops/train_*.npz: a fixed set of pre-cut crops instead of crops drawn on the fly)
    torchrun --standalone --nproc_per_node 2 -m voxtrav_train.train ...   (gloo, CPU)
    ... --out runs/m2_c1 --resume --snapshot snap/   (an unfinished run's best weights as a model file)
    ... --init-from runs/m2_c1/best.pt --target-dropout 0.5 --blind-spot 0.6 --out runs/m2_c1_blind
        (fine-tune: sparse ground and the ground a standing robot cannot see)

(with sim_pipeline/python and weights_format/python on PYTHONPATH, or both packages installed).
AdamW with a 1cycle schedule to --lr (1e-3), batch --batch (8) crops per step (per process:
batch / world size), the pruning masks enforced from the targets, augmentation on every draw.
Every --ckpt-every steps and at the end it writes <out>/checkpoint.pt (model, optimiser, schedule,
step, history; --resume continues from it bit-identically in a single process), <out>/history.json
and <out>/loss.png; at the end <out>/model_fp32.vxw (batch norm folded). Multi-process: each rank draws its own crops from its own
seeded stream, DistributedDataParallel all-reduces the gradients; rank 0 writes the files.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import List

import numpy as np
import torch
import torch.distributed as dist

from . import crops as cr
from . import digests
from . import metric
from .model import VoxtravNet, architecture


def parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--patches", nargs="+", help="training label files (.h5): crops drawn on the fly")
    src.add_argument("--train", nargs="+", help="training crop files (.npz, crops.save)")
    p.add_argument("--input-mode", choices=cr.INPUT_MODES, default="surface", help="with --patches")
    p.add_argument("--scenes", help="with --patches and --input-mode lidar: the directory of the "
                   "patches' scene files (<label stem>.scene, voxtrav_train.scenes)")
    p.add_argument("--allow-edge", action="store_true",
                   help="with --patches: also windows that run off the patch (maps smaller than a window)")
    p.add_argument("--final-from", choices=["best", "last"], default="best")
    p.add_argument("--val", nargs="*", default=[], help="validation crop files")
    p.add_argument("--skips", choices=["m1", "m2"], default="m2")
    p.add_argument("--channels", type=int, choices=[1, 4, 18], default=1)
    p.add_argument("--steps", type=int, default=4000)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=0, help="torch intra-op threads (0: torch's default)")
    p.add_argument("--ckpt-every", type=int, default=200)
    p.add_argument("--val-every", type=int, default=500)
    p.add_argument("--val-crops", type=int, default=64, help="validation crops per evaluation")
    p.add_argument("--out", required=True)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--stop-at", type=int, default=0,
                   help="stop (with a checkpoint) at this step without finishing the schedule")
    p.add_argument("--target-dropout", type=float, default=0.0,
                   help="drop up to this fraction of a crop's target cells from its input (they stay "
                   "targets; crops.augment): robustness to sparse ground")
    p.add_argument("--blind-spot", type=float, default=0.0, metavar="M",
                   help="in half the crops, hide the ground under the base from the input in a band across "
                   "the heading of half-width up to M metres, or a disc (it stays target; crops.augment): "
                   "the robot's own blind spot")
    p.add_argument("--lift", type=int, default=0, metavar="K",
                   help="move each crop up or down by a random whole number of cells in [-K, K] "
                   "(crops.lift_crop): a base height that varies")
    p.add_argument("--init-from", metavar="CKPT",
                   help="start a new run from the model weights of a checkpoint (checkpoint.pt or best.pt "
                   "of another run; fresh optimiser and schedule); ignored when --resume finds this run's own")
    p.add_argument("--snapshot", metavar="DIR",
                   help="with --resume: train nothing, write DIR/model_fp32.vxw from the run's checkpoint "
                   "(its best by validation with --final-from best) as the end of the run would, and exit; "
                   "the run itself is left as it is and continues later")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def load_all(paths: List[str]) -> List[cr.Crop]:
    out: List[cr.Crop] = []
    for p in paths:
        out.extend(cr.load(p))
    return out


def validate(net: VoxtravNet, crops: List[cr.Crop], channels: int, tmp_dir: str):
    """(lowest RMSE, its pruning threshold): the paper's RMSE of the C++ executor running the
    current weights (batch norm folded, as export writes them) on `crops`, at every threshold of
    scoring.THRESHOLDS."""
    from . import scoring
    path = os.path.join(tmp_dir, "val_model.vxw")
    net.eval()
    net.to_model_file(path, {})
    net.train()
    scores = scoring.threshold_sweep(path, crops, channels, scoring.THRESHOLDS)
    os.remove(path)
    best = min(scores, key=lambda t: scores[t])
    return scores[best], best


def plot(history, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    steps = [h["step"] for h in history["train"]]
    ax[0].plot(steps, [h["loss"] for h in history["train"]], label="total")
    ax[0].plot(steps, [h["bce"] for h in history["train"]], label="pruning BCE (sum of levels)")
    ax[0].plot(steps, [h["mse"] for h in history["train"]], label="traversability MSE")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("step")
    ax[0].legend()
    ax[0].set_title("training loss (running mean)")
    if history["val"]:
        ax[1].plot([h["step"] for h in history["val"]], [h["rmse"] for h in history["val"]], "o-",
                   label="model (C++ executor, best pruning threshold)")
        for key, name in (("keep_nothing", "baseline: keep nothing"), ("mean_value", "baseline: mean value")):
            if key in history.get("val_baselines", {}):
                ax[1].axhline(history["val_baselines"][key], ls="--", color="gray" if key == "mean_value" else "k",
                              label=name)
        ax[1].legend()
    else:
        ax[1].text(0.5, 0.5, "no validation set given", ha="center", transform=ax[1].transAxes)
    ax[1].set_xlabel("step")
    ax[1].set_title("validation RMSE (TP+FN+FP)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def git_commit() -> str:
    """The checkout's commit, with "-dirty" when tracked files differ from it."""
    here = os.path.dirname(__file__)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=here, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=here, check=True).stdout.strip()
        return commit + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_model(net: VoxtravNet, a, step: int, best_ckpt: str, history, path: str, world: int,
                crops: int) -> None:
    """Write `path` (fp32 model file, batch norm folded) from net's weights at `step`, or from the
    best checkpoint's weights with --final-from best, with the provenance metadata. Loads the
    best checkpoint into net."""
    final_step = step
    if a.final_from == "best" and os.path.exists(best_ckpt):
        st = torch.load(best_ckpt)
        net.load_state_dict(st["model"])
        final_step = st["step"]
    net.eval()
    data = a.patches or a.train
    meta = {"provenance.trainer": "sim_pipeline/python/voxtrav_train", "provenance.commit": git_commit(),
            "provenance.date": time.strftime("%Y-%m-%d"), "provenance.steps": int(final_step),
            "provenance.steps_trained": int(step), "provenance.steps_scheduled": int(a.steps),
            "provenance.seed": int(a.seed), "provenance.target_dropout": float(a.target_dropout),
            "provenance.blind_spot_m": float(a.blind_spot), "provenance.lift": int(a.lift),
            "provenance.init_from": a.init_from or "",
            "provenance.batch": int(a.batch), "provenance.world_size": int(world),
            "provenance.lr": float(a.lr), "provenance.input_mode": a.input_mode if a.patches else "crops",
            "provenance.dataset": ",".join(sorted({os.path.basename(p) for p in data})),
            "provenance.dataset_sha256": ",".join(digests.digest(p) for p in sorted(data)),
            "provenance.crops": int(crops)}
    if history["val"]:
        pick = [h for h in history["val"] if h["step"] == final_step] or history["val"][-1:]
        meta["provenance.metric.val_rmse"] = float(pick[0]["rmse"])
    net.to_model_file(path, meta)
    print(f"train: wrote {path} (weights of step {final_step} of {step} trained, {a.steps} scheduled)")


def main(argv=None) -> int:
    a = parse(argv)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    if world > 1:
        dist.init_process_group("gloo")
    if a.threads:
        torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    train = load_all(a.train) if a.train else []
    stream = (cr.CropStream.from_files(a.patches, a.input_mode, not a.allow_edge, scenes=a.scenes)
              if a.patches else None)
    val = load_all(a.val)
    if not train and stream is None:
        print("train: no training crops", file=sys.stderr)
        return 2
    arch = architecture(a.skips, a.channels)
    net = VoxtravNet(arch)
    model = torch.nn.parallel.DistributedDataParallel(net) if world > 1 else net
    opt = torch.optim.AdamW(net.parameters(), lr=a.lr, weight_decay=a.weight_decay)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=a.steps)
    per_rank = max(1, a.batch // world)
    rng = np.random.default_rng([a.seed, rank])
    history = {"train": [], "val": []}
    step = 0
    ckpt = os.path.join(a.out, "checkpoint.pt")
    if a.init_from and not (a.resume and os.path.exists(ckpt)):
        net.load_state_dict(torch.load(a.init_from)["model"])
        if rank == 0:
            print(f"train: initialised from the weights of {a.init_from}")
    if a.resume and os.path.exists(ckpt):
        st = torch.load(ckpt)
        net.load_state_dict(st["model"])
        opt.load_state_dict(st["opt"])
        sched.load_state_dict(st["sched"])
        step, history = st["step"], st["history"]
        rng.bit_generator.state = st["rng"][rank] if rank < len(st["rng"]) else rng.bit_generator.state
        torch.set_rng_state(st["torch_rng"])
        if rank == 0:
            print(f"train: resumed from {ckpt} at step {step}")
    best_ckpt = os.path.join(a.out, "best.pt")
    if a.snapshot:
        if step == 0:
            print(f"train: --snapshot needs a checkpoint in {a.out} (and --resume)", file=sys.stderr)
            return 2
        os.makedirs(a.snapshot, exist_ok=True)
        write_model(net, a, step, best_ckpt, history, os.path.join(a.snapshot, "model_fp32.vxw"), world,
                    len(train) if train else -1)
        return 0
    val_subset = val[:a.val_crops]
    if val_subset and "val_baselines" not in history:
        from . import evaluate
        mean = metric.label_mean(train[:256] if train else [stream.next(np.random.default_rng(0)) for _ in range(64)],
                                 a.channels)
        history["val_baselines"] = {k: r.value for k, r in evaluate.baselines(val_subset, a.channels, mean).items()}
    bar = None
    if rank == 0 and not a.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=a.steps, initial=step, unit="step", dynamic_ncols=True)
    keep_cache = {}
    run_loss = run_bce = run_mse = None
    t0 = time.time()

    def save():
        if rank != 0:
            return
        rngs = [rng.bit_generator.state]
        tmp = ckpt + ".tmp"
        torch.save({"model": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                    "step": step, "history": history, "rng": rngs, "torch_rng": torch.get_rng_state(),
                    "args": vars(a)}, tmp)
        os.replace(tmp, ckpt)
        with open(os.path.join(a.out, "history.json"), "w") as f:
            json.dump(history, f)
        plot(history, os.path.join(a.out, "loss.png"))

    net.train()
    while step < a.steps:
        if stream is not None:
            batch = [stream.next(rng) for _ in range(per_rank)]
            key = None
        else:
            idx = rng.integers(len(train), size=per_rank)
            batch = [train[i] for i in idx]
            key = tuple(int(i) for i in idx)
        inputs = [cr.augment(c, rng, target_drop_max=a.target_dropout, blind_max_m=a.blind_spot) for c in batch]
        if a.lift:
            lifts = rng.integers(-a.lift, a.lift + 1, size=len(batch))
            batch = [cr.lift_crop(c, int(dk)) for c, dk in zip(batch, lifts)]
            inputs = [cr.lift(x, int(dk)) for x, dk in zip(inputs, lifts)]
            key = None  # the keep masks follow the moved targets
        if key is None or key not in keep_cache:
            keep_cache.clear()
            keep_cache[key] = metric.level_targets(batch, arch.levels)
        keep, ign = keep_cache[key]
        out = model(inputs, keep)
        loss, bces, mse = metric.losses(out, batch, keep, ign, a.channels)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        step += 1
        lv = loss.item()
        run_loss = lv if run_loss is None else 0.95 * run_loss + 0.05 * lv
        run_bce = sum(bces) if run_bce is None else 0.95 * run_bce + 0.05 * sum(bces)
        run_mse = mse if run_mse is None else 0.95 * run_mse + 0.05 * mse
        if step % 10 == 0 or step == a.steps:
            history["train"].append({"step": step, "loss": run_loss, "bce": run_bce, "mse": run_mse,
                                     "lr": sched.get_last_lr()[0], "seconds": time.time() - t0})
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{run_loss:.3f}", mse=f"{run_mse:.4f}")
        if val_subset and rank == 0 and (step % a.val_every == 0 or step == a.steps):
            v, thr = validate(net, val_subset, a.channels, a.out)
            history["val"].append({"step": step, "rmse": v, "threshold": thr})
            if v <= min(h["rmse"] for h in history["val"]):
                tmp = best_ckpt + ".tmp"
                torch.save({"model": net.state_dict(), "step": step, "rmse": v, "threshold": thr}, tmp)
                os.replace(tmp, best_ckpt)
            msg = f"step {step}: val RMSE {v:.4f} (threshold {thr:g})"
            if bar is not None:
                bar.write(msg)
            else:
                print(f"train: {msg}", flush=True)
        if step % a.ckpt_every == 0 or step == a.steps or step == a.stop_at:
            save()
        if step == a.stop_at:
            if bar is not None:
                bar.close()
            print(f"train: stopped at step {step} (--stop-at); continue with --resume")
            return 0
    if bar is not None:
        bar.close()
    if rank == 0:
        write_model(net, a, step, best_ckpt, history, os.path.join(a.out, "model_fp32.vxw"), world,
                    len(train) if train else -1)
        print(f"train: {step} steps in {time.time() - t0:.0f} s; wrote {a.out}/model_fp32.vxw")
    if world > 1:
        # DDP keeps the replicas identical; prove it before declaring success.
        flat = torch.cat([p.detach().reshape(-1) for p in net.parameters()]).double()
        sums = torch.stack([flat.sum(), (flat * torch.arange(len(flat), dtype=torch.float64)).sum()])
        gathered = [torch.zeros_like(sums) for _ in range(world)]
        dist.all_gather(gathered, sums)
        if any(not torch.equal(g, gathered[0]) for g in gathered):
            print(f"train: rank {rank}: parameters differ between ranks", file=sys.stderr)
            return 1
        if rank == 0:
            print(f"train: {world} ranks in sync")
        dist.barrier()
        dist.destroy_process_group()
    return 0


if __name__ == "__main__":
    sys.exit(main())

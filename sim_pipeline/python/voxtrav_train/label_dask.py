"""Labelling many patches on a Dask cluster (Debian python3-distributed): shards as tasks,
preempted shards resumed, shards merged.

    /usr/bin/python3 -m voxtrav_train.label_dask --sim build/release/sim_pipeline/voxtrav-sim \
        --plan plan.json --out labels/ --shards 8 [--workers 2 | --scheduler tcp://host:8786]

plan.json: [{"name": "train_1", "args": ["--seed", "101", "--size", "32", ...]}, ...], each entry
the `voxtrav-sim label` arguments of one patch (everything but --shard, --out, --resume, --quiet).

Theory of operation. Every trial's randomness is seeded by (seed, voxel, heading, command, trial)
(docs/sim_pipeline.md), so a patch split into N shards (voxel index % N == i) and merged is the
unsharded file bit for bit, whichever worker ran which shard and however often it was restarted.
One task per (patch, shard) runs `voxtrav-sim label ... --shard i/N --resume` into
<out>/<name>.shard<i>of<N>.h5. A worker that dies or is preempted mid-shard leaves the shard's
checkpoint (<file>.ckpt, appended after every block of voxels); Dask re-runs the task (`retries`)
on any worker sharing the output folder, and --resume continues from that checkpoint. A merge task
per patch waits on its shards, runs `voxtrav-sim merge` into <out>/<name>.h5 and removes the shard
files. Patches whose merged file exists are skipped, so re-running the command after a crash of
the whole cluster also resumes. The output folder must be shared by all workers (one machine, or
a network file system on a cluster).

Without --scheduler, a LocalCluster of --workers processes with one thread each is started.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from typing import Dict, List, Sequence


def shard_path(out: str, name: str, i: int, n: int) -> str:
    return os.path.join(out, f"{name}.shard{i}of{n}.h5")


def run_shard(sim: str, args: Sequence[str], out_file: str, i: int, n: int, threads: int) -> str:
    """One shard (runs on a worker). Idempotent: a finished shard file is kept; a checkpoint left
    by an earlier, interrupted attempt is continued. Raises on failure, so Dask retries it."""
    if os.path.exists(out_file):
        return out_file
    cmd = [sim, "label", *args, "--shard", f"{i}/{n}", "--threads", str(threads), "--resume", "--quiet",
           "--out", out_file]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}: {r.stderr.strip()[-500:]}")
    return out_file


def run_merge(sim: str, out_file: str, *shards: str) -> str:
    """Merges a patch's shard files into out_file and removes them (runs on a worker)."""
    if not os.path.exists(out_file):
        tmp = out_file + ".merging.h5"
        cmd = [sim, "merge", "--out", tmp, *shards]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}: {r.stderr.strip()[-500:]}")
        os.replace(tmp, out_file)
    for s in shards:
        if os.path.exists(s):
            os.remove(s)
    return out_file


def label_all(client, sim: str, plan: List[Dict], out: str, shards: int, threads: int = 1,
              retries: int = 3) -> List[str]:
    """Submits every missing patch of `plan` to `client` and waits; returns the merged files in
    plan order. `sim` and `out` must be valid paths on every worker."""
    os.makedirs(out, exist_ok=True)
    merged = []
    for p in plan:
        target = os.path.join(out, p["name"] + ".h5")
        if os.path.exists(target):
            merged.append(target)
            continue
        parts = [client.submit(run_shard, sim, list(p["args"]), shard_path(out, p["name"], i, shards), i, shards,
                               threads, pure=False, retries=retries, key=f"label-{p['name']}-{i}of{shards}")
                 for i in range(shards)]
        merged.append(client.submit(run_merge, sim, target, *parts, pure=False, retries=retries,
                                    key=f"merge-{p['name']}"))
    return [m if isinstance(m, str) else m.result() for m in merged]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="label patches on a Dask cluster (shards, resume, merge)")
    p.add_argument("--sim", required=True, help="voxtrav-sim binary (same path on every worker)")
    p.add_argument("--plan", required=True, help="JSON list of {name, args}")
    p.add_argument("--out", required=True, help="output folder shared by every worker")
    p.add_argument("--shards", type=int, default=8)
    p.add_argument("--threads", type=int, default=1, help="voxtrav-sim --threads per shard")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="LocalCluster worker processes")
    a = p.parse_args(argv)
    from dask.distributed import Client, LocalCluster
    with open(a.plan) as f:
        plan = json.load(f)
    sim = os.path.abspath(a.sim)
    out = os.path.abspath(a.out)
    if a.scheduler:
        client = Client(a.scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
    try:
        files = label_all(client, sim, plan, out, a.shards, a.threads)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    for fpath in files:
        print(f"label_dask: {fpath}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

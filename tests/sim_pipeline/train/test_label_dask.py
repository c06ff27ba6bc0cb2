"""The Dask labelling runner (voxtrav_train.label_dask) on a LocalCluster with two worker processes:
the merged file equals one unsharded process's labels bit for bit, also when a shard's first
attempt is interrupted mid-way (it is retried and resumes from its checkpoint)."""

import json
import os
import stat
import subprocess

import pytest

from voxtrav_train import labels as lab, label_dask

ARGS = ["--seed", "9", "--size", "6", "--min-objects", "300", "--max-objects", "600", "--mode", "stepped",
        "--library", "heldout", "--backend", "kinematic", "--headings", "36", "--trials", "1"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    sim = os.environ["VOXTRAV_SIM"]
    out = tmp_path_factory.mktemp("ref") / "one.h5"
    subprocess.run([sim, "label", *ARGS, "--threads", "1", "--quiet", "--out", str(out)], check=True)
    return lab.digest(lab.read(str(out)))


def interrupting_sim(tmp_path):
    """A voxtrav-sim wrapper whose first run of shard 0 is stopped by SIGINT after 0.3 s (it then
    writes its checkpoint and exits non-zero, as a preempted job does); every other run is plain."""
    marker = tmp_path / "interrupted"
    wrapper = tmp_path / "sim.sh"
    wrapper.write_text(f"""#!/bin/sh
case "$*" in
  *"--shard 0/"*) if [ ! -e {marker} ]; then touch {marker}; timeout -s INT 0.3 "{os.environ['VOXTRAV_SIM']}" "$@"; exit 75; fi;;
esac
exec "{os.environ['VOXTRAV_SIM']}" "$@"
""")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    return str(wrapper), marker


def test_two_workers_merge_equals_one_process(reference, tmp_path):
    from dask.distributed import Client, LocalCluster
    sim, marker = interrupting_sim(tmp_path)
    out = tmp_path / "labels"
    plan = [{"name": "p9", "args": ARGS}]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        files = label_dask.label_all(client, sim, plan, str(out), shards=3)
        workers = {w for w in client.run(os.getpid).values()}
    assert marker.exists(), "the first attempt of shard 0 was interrupted"
    assert len(workers) == 2
    assert files == [str(out / "p9.h5")]
    assert lab.digest(lab.read(files[0])) == reference
    assert sorted(os.listdir(out)) == ["p9.h5"], "shard files and checkpoints are removed after the merge"


def test_cli_skips_finished_patches(reference, tmp_path):
    out = tmp_path / "labels"
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps([{"name": "p9", "args": ARGS}]))
    cmd = ["/usr/bin/python3", "-m", "voxtrav_train.label_dask", "--sim", os.environ["VOXTRAV_SIM"],
           "--plan", str(plan), "--out", str(out), "--shards", "2", "--workers", "2"]
    subprocess.run(cmd, check=True, capture_output=True)
    first = (out / "p9.h5").stat().st_mtime_ns
    assert lab.digest(lab.read(str(out / "p9.h5"))) == reference
    subprocess.run(cmd, check=True, capture_output=True)
    assert (out / "p9.h5").stat().st_mtime_ns == first, "a merged patch is not labelled again"

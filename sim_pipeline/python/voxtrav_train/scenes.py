"""The patches' scene files, for the "lidar" input mode of the crops (crops.py).

    /usr/bin/python3 -m voxtrav_train.scenes --plan labels/plan.json --sim voxtrav-sim \
        --out scenes/ [--check labels/]

For every entry of the labelling plan (scripts/train-default writes labels/plan.json: a name and
the `voxtrav-sim label` arguments per patch) runs `voxtrav-sim terrain` with the entry's terrain
arguments into <out>/<name>.scene (the generator is a pure function of them, so the scene is the
labelled patch's). With --check, every scene is voxelized (`voxtrav-sim voxelize`) and must equal
the occupancy of <check>/<name>.h5 voxel for voxel: the LiDAR is cast into the geometry the labels
were computed on. Existing scene files are kept (and checked). Exit status 1 on a mismatch.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

# The options of `voxtrav-sim label` that `voxtrav-sim terrain` also takes (the generator's); each
# takes one value.
TERRAIN_OPTIONS = ("--seed", "--size", "--mode", "--amplitude", "--wavelength", "--step-height",
                   "--min-objects", "--max-objects", "--floating", "--clear-radius", "--library")


def terrain_args(label_args):
    """The terrain generator's options out of one plan entry's `voxtrav-sim label` arguments."""
    out = []
    for i, a in enumerate(label_args):
        if a in TERRAIN_OPTIONS:
            out += [a, label_args[i + 1]]
    return out


def matches(sim: str, scene: str, labels: str) -> bool:
    with tempfile.TemporaryDirectory() as d:
        grid = os.path.join(d, "grid.h5")
        subprocess.run([sim, "voxelize", "--scene", scene, "--out", grid], check=True,
                       stdout=subprocess.DEVNULL)
        with h5py.File(grid, "r") as g, h5py.File(labels, "r") as f:
            a, b = g["occupancy"][()], f["occupancy"][()]
    return a.shape == b.shape and bool(np.array_equal(a != 0, b != 0))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="the labelled patches' scene files (lidar crops)")
    p.add_argument("--plan", required=True, help="labels/plan.json of scripts/train-default")
    p.add_argument("--sim", required=True, help="the voxtrav-sim binary")
    p.add_argument("--out", required=True, help="directory of the scene files")
    p.add_argument("--only", nargs="*", help="plan entries to make (default: every one)")
    p.add_argument("--check", help="directory of the label files to check the scenes against")
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    with open(a.plan) as f:
        plan = json.load(f)
    bad = 0
    for entry in plan:
        name = entry["name"]
        if a.only and name not in a.only:
            continue
        scene = os.path.join(a.out, name + ".scene")
        if not os.path.exists(scene):
            subprocess.run([a.sim, "terrain", *terrain_args(entry["args"]), "--out", scene + ".tmp"],
                           check=True, stdout=subprocess.DEVNULL)
            os.replace(scene + ".tmp", scene)
        if a.check:
            ok = matches(a.sim, scene, os.path.join(a.check, name + ".h5"))
            bad += not ok
            print(f"scenes: {scene}: {'voxelizes to' if ok else 'DIFFERS from'} {name}.h5")
        else:
            print(f"scenes: {scene}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

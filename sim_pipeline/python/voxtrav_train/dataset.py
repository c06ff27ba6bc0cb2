"""Cuts training crops out of label files.

    /usr/bin/python3 -m voxtrav_train.dataset --labels labels_7.h5 [...] --per-patch 64 \
        --seed 1 --out crops/train.npz

Per label file, --per-patch crops (inputs in --input-mode, windows wholly on the patch unless
--allow-edge, which real maps use; --input-mode lidar needs --scenes DIR with each patch's scene
file, DIR/<label stem>.scene) at random traversable start poses with random whole-step yaws
(crops.PatchCropper.sample); the split into train / validation / test is by patch (one output
file per split, chosen by the caller), never by crop.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import crops as cr
from . import labels as lab


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="cut 80 x 80 x 40 training crops out of label files")
    p.add_argument("--labels", nargs="+", required=True)
    p.add_argument("--per-patch", type=int, default=64)
    p.add_argument("--min-targets", type=int, default=50)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--input-mode", choices=cr.INPUT_MODES, default="surface")
    p.add_argument("--allow-edge", action="store_true",
                   help="also windows that run off the map (real maps, whose edge is the scan's)")
    p.add_argument("--scenes", help="directory of the patches' scene files, <label stem>.scene "
                   "(--input-mode lidar)")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    out = []
    for path in a.labels:
        cropper = cr.PatchCropper(lab.read(path), a.input_mode, inside=not a.allow_edge,
                                  scene=cr.scene_path(a.scenes, path))
        got = cropper.sample(a.per_patch, rng, a.min_targets)
        out.extend(got)
        n_in = np.mean([len(c.inputs) for c in got]) if got else 0
        n_t = np.mean([len(c.targets) for c in got]) if got else 0
        print(f"dataset: {path}: {len(got)} crops, mean {n_in:.0f} occupied / {n_t:.0f} target voxels")
    if not out:
        print("dataset: no crops (no traversable start poses?)", file=sys.stderr)
        return 1
    cr.save(a.out, out)
    print(f"dataset: wrote {len(out)} crops to {a.out} (digest {cr.digest(out)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

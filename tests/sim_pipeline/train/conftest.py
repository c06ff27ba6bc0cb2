"""Fixtures of the training-pipeline tests: a small kinematically labelled patch (labelled once per
session by the voxtrav-sim binary CTest passes in $VOXTRAV_SIM), crops cut from it, and its scene
file (the lidar input mode)."""

import os
import subprocess

import numpy as np
import pytest


@pytest.fixture(scope="session")
def patch(tmp_path_factory):
    sim = os.environ.get("VOXTRAV_SIM")
    assert sim and os.access(sim, os.X_OK), "VOXTRAV_SIM must name the voxtrav-sim binary"
    out = tmp_path_factory.mktemp("labels") / "patch.h5"
    subprocess.run([sim, "label", "--seed", "5", "--size", "7", "--min-objects", "150",
                    "--max-objects", "400", "--backend", "kinematic", "--headings", "36",
                    "--trials", "1", "--threads", "2", "--quiet", "--out", str(out)], check=True)
    return str(out)


@pytest.fixture(scope="session")
def crops(patch, tmp_path_factory):
    from voxtrav_train import crops as cr, labels as lab
    # The 7 m patch is smaller than a window: its crops run off the patch (inside=False).
    got = cr.PatchCropper(lab.read(patch), inside=False).sample(6, np.random.default_rng(4), min_targets=30)
    assert len(got) >= 4, "the fixture patch must give crops"
    path = tmp_path_factory.mktemp("crops") / "crops.npz"
    cr.save(str(path), got)
    return str(path)


@pytest.fixture(scope="session")
def scene(patch, tmp_path_factory):
    """The fixture patch's scene file, made as scripts/train-default makes them (voxtrav_train.scenes
    from a plan entry with conftest's labelling arguments)."""
    import json
    from voxtrav_train import scenes
    d = tmp_path_factory.mktemp("scenes")
    plan = d / "plan.json"
    plan.write_text(json.dumps([{"name": "patch", "args": [
        "--seed", "5", "--size", "7", "--min-objects", "150", "--max-objects", "400",
        "--backend", "kinematic", "--headings", "36", "--trials", "1"]}]))
    labels_dir = os.path.dirname(patch)
    assert scenes.main(["--plan", str(plan), "--sim", os.environ["VOXTRAV_SIM"], "--out", str(d),
                        "--check", labels_dir]) == 0
    return str(d / "patch.scene")

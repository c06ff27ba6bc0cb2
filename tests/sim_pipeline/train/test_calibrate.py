"""Calibration of the kinematic limits against physics labels (voxtrav_train.calibrate) on a 9 m
patch: against a reference labelled with known limits (some of its stands marked failed) the fit
must recover a near-zero error, the failed stands must be left out and counted, and the fitted
limits file must reproduce the fit through `voxtrav-sim label --kinematic-limits`; against a real
MuJoCo file, the checker must place exactly the poses physics placed."""

import json
import os
import subprocess

import h5py
import numpy as np
import pytest

from voxtrav_train import calibrate as cal, labels as lab

GEN = ["--seed", "23", "--size", "9", "--mode", "stepped", "--min-objects", "60", "--max-objects", "120"]
TRUTH = {"step_up": 0.16, "body_bottom": 0.30, "footprint_width": 0.40, "max_slope": 0.30}
FAILED = 5


def sim():
    return os.environ["VOXTRAV_SIM"]


def label(out, *extra):
    subprocess.run([sim(), "label", *GEN, "--quiet", "--out", str(out), *extra], check=True,
                   stdout=subprocess.DEVNULL)
    return str(out)


@pytest.fixture(scope="module")
def voxels(tmp_path_factory):
    """30 support voxels of the patch 1.5 m inside its edge where at least 3 of 4 headings are
    placed, evenly over the list."""
    d = tmp_path_factory.mktemp("calib")
    L = lab.read(label(d / "all.h5", "--backend", "kinematic", "--headings", "4", "--trials", "1"))
    inside = np.flatnonzero((L.support[:, :2] >= 15).all(axis=1) & (L.support[:, :2] < 75).all(axis=1) &
                            ((L.pose_status == lab.STATUS_PLACED).sum(axis=1) >= 3))
    rows = inside[np.linspace(0, len(inside) - 1, 30).astype(int)]
    path = d / "voxels.txt"
    np.savetxt(path, L.support[rows], fmt="%d")
    return str(path)


@pytest.fixture(scope="module")
def reference(voxels, tmp_path_factory):
    """A 'physics' file labelled by the checker with the TRUTH limits, FAILED of its stands failed
    (trial seed not the terrain's: the calibration must take the file's)."""
    d = tmp_path_factory.mktemp("ref")
    flags = [x for k, v in TRUTH.items() for x in (cal.LABEL_FLAGS[k], str(v))]
    out = label(d / "ref_physics.h5", "--backend", "kinematic", "--headings", "4", "--trials", "2",
                "--label-seed", "99", "--voxels", voxels, *flags)
    with h5py.File(out, "r+") as f:
        st, succ = f["pose_status"][:], f["successes"][:]
        # stands fail at poses that pass some command: folded into 0 they would be errors
        cand = np.argwhere((st == lab.STATUS_PLACED) & (succ.sum(axis=2) > 0))
        assert len(cand) >= 2 * FAILED
        for v, h in cand[np.linspace(0, len(cand) - 1, FAILED).astype(int)]:
            st[v, h] = lab.STATUS_STAND_FAILED
            succ[v, h] = 0
        f["pose_status"][...] = st
        f["successes"][...] = succ
        del f.attrs["backend"]
        f.attrs["backend"] = "mujoco"
    return out


def test_fit_recovers_known_limits_and_leaves_failed_stands_out(reference, tmp_path):
    limits, report = tmp_path / "limits.json", tmp_path / "report.json"
    assert cal.main(["--sim", sim(), "--fit", reference, "--plan", write_plan(tmp_path, "ref_physics"),
                     "--rounds", "2", "--out-limits", str(limits), "--json", str(report), "--quiet"]) == 0
    r = json.load(open(report))
    fit = r["fit"]
    assert fit["stand_failed"] == FAILED, "failed stands counted"
    assert fit["pose_status_mismatch"] == 0, "the checker placed exactly the reference's poses"
    placed = int((lab.read(reference).pose_status == lab.STATUS_PLACED).sum())
    assert fit["poses_used"] == placed, "failed stands are not among the poses used"
    assert fit["poses"] == fit["poses_used"] + FAILED + sum(fit["not_placed"].values())
    before, after = fit["default"]["rmse"], fit["fitted"]["rmse"]
    assert before > 0.05, "the default limits differ from the reference's on this patch"
    assert after < 0.3 * before and after < 0.03, (before, after, r["fitted_limits"])
    assert fit["fitted"]["binary_agreement"] > fit["default"]["binary_agreement"]

    # Failed stands left out: with the true limits the error is exactly 0; folding them into a
    # success rate of 0 (what the label file's own aggregate does) would not be.
    patch = cal.load_patch(reference, {"ref_physics": cal.generator_args(GEN)}, "")
    truth = {**r["default_limits"], **TRUTH}
    (succ_default, succ_truth), used = cal.run_sets(sim(), patch, [{}, truth], 2, 1, str(tmp_path))
    assert cal.metrics([patch], [succ_truth], 2)["rmse"] == 0.0
    folded = cal.Patch(**{**patch.__dict__, "status": np.where(patch.status == lab.STATUS_STAND_FAILED,
                                                                lab.STATUS_PLACED, patch.status)})
    assert cal.metrics([folded], [succ_truth], 2)["rmse"] > 0.0
    # A limit set evaluates like a plain `label` run with those limits (the reference's own counts
    # at its placed poses), and {} is the binary's defaults.
    m = patch.status == lab.STATUS_PLACED
    assert np.array_equal(succ_truth[m], patch.successes[m])
    assert used[0] == r["default_limits"]

    # The written limits drive `voxtrav-sim label` and reproduce the fit's error.
    fitted = json.load(open(limits))
    assert fitted == r["fitted_limits"] and set(fitted) == set(r["default_limits"])
    out = label(tmp_path / "fitted.h5", "--backend", "kinematic", "--headings", "4", "--trials", "2",
                "--label-seed", "99", "--voxels", patch_voxels(patch, tmp_path), "--kinematic-limits", str(limits))
    K = lab.read(out)
    assert np.isclose(cal.metrics([patch], [K.successes], 2)["rmse"], after, atol=1e-12)


def test_real_physics_file_has_the_checkers_poses(voxels, tmp_path):
    few = tmp_path / "few.txt"
    np.savetxt(few, np.loadtxt(voxels, dtype=np.int64)[::6], fmt="%d")  # 5 voxels
    phys = label(tmp_path / "p_physics.h5", "--backend", "mujoco", "--headings", "4", "--trials", "1",
                 "--voxels", str(few), "--threads", "2")
    report = tmp_path / "r.json"
    assert cal.main(["--sim", sim(), "--fit", phys, "--plan", write_plan(tmp_path, "p_physics"),
                     "--rounds", "0", "--json", str(report), "--quiet"]) == 0
    fit = json.load(open(report))["fit"]
    P = lab.read(phys)
    assert fit["voxels"] == len(P.support) == 5
    assert fit["pose_status_mismatch"] == 0, "the checker placed exactly the poses physics placed"
    assert fit["stand_failed"] == int((P.pose_status == lab.STATUS_STAND_FAILED).sum())
    assert fit["poses_used"] == int((P.pose_status == lab.STATUS_PLACED).sum()) >= 5
    assert 0.0 <= fit["default"]["rmse"] <= 1.0


def write_plan(d, name):
    path = os.path.join(str(d), f"plan_{name}.json")
    with open(path, "w") as f:
        json.dump([{"name": name, "args": GEN + ["--backend", "mujoco", "--headings", "4", "--voxels", "x"]}], f)
    return path


def patch_voxels(patch, d):
    path = os.path.join(str(d), "patch_voxels.txt")
    np.savetxt(path, patch.support, fmt="%d")
    return path

"""The physics evaluation set end to end on a small patch: stratified selection from kinematic
labels, a MuJoCo labelling run of exactly those voxels with the plan `select` writes, and scoring
of the shipped model against physics and the kinematic labels against physics."""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from voxtrav_train import evaluate, labels as lab, label_dask, physics

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
GEN = ["--seed", "21", "--size", "9", "--min-objects", "60", "--max-objects", "120", "--library", "heldout"]


@pytest.fixture(scope="module")
def kinematic(tmp_path_factory):
    out = tmp_path_factory.mktemp("kin") / "val_21.h5"
    subprocess.run([os.environ["VOXTRAV_SIM"], "label", *GEN, "--backend", "kinematic", "--headings", "36",
                    "--trials", "1", "--threads", "2", "--quiet", "--out", str(out)], check=True)
    return str(out)


def test_selection_is_stratified_inside_and_deterministic(kinematic):
    L = lab.read(kinematic)
    a = physics.select(L, 40, np.random.default_rng(1))
    b = physics.select(L, 40, np.random.default_rng(1))
    assert np.array_equal(a, b) and len(a) > 10
    assert len(np.unique(a)) == len(a)
    c1 = lab.aggregate(L, 0)[0][a]
    strata = np.digitize(c1, physics.STRATA[1:-1])
    assert len(np.unique(strata)) >= 2, "more than one stratum drawn"
    assert np.bincount(strata).max() <= 10, "at most per_patch / strata from one stratum"
    X = L.occupancy.shape[0]
    assert (L.support[a, 0] >= 40).all() and (L.support[a, 0] < X - 40).all()


def test_a_tagged_selection_draws_new_voxels_only(kinematic, tmp_path):
    out = str(tmp_path)
    common = ["select", "--labels", kinematic, "--per-patch", "20", "--out", out]
    assert physics.main(common) == 0
    assert physics.main(common + ["--tag", "b", "--seed", "17"]) == 0
    first = {tuple(v) for v in np.loadtxt(os.path.join(out, "val_21.voxels.txt"), dtype=np.int64, ndmin=2)}
    more = {tuple(v) for v in np.loadtxt(os.path.join(out, "val_21.b.voxels.txt"), dtype=np.int64, ndmin=2)}
    assert first and more and not first & more, "the same seed would redraw the first selection"
    plan = json.load(open(os.path.join(out, "plan.b.json")))
    assert plan[0]["name"] == "val_21_physics_b" and plan[0]["args"][-1].endswith("val_21.b.voxels.txt")


def test_physics_labels_and_score(kinematic, crops, tmp_path):
    out = tmp_path / "phys"
    assert physics.main(["select", "--labels", kinematic, "--per-patch", "8", "--headings", "4", "--trials", "1",
                         "--generator-args", "--min-objects 60 --max-objects 120", "--out", str(out)]) == 0
    plan = json.load(open(out / "plan.json"))
    assert len(plan) == 1 and "--voxels" in plan[0]["args"] and "mujoco" in plan[0]["args"]
    pfile = label_dask.run_shard(os.environ["VOXTRAV_SIM"], plan[0]["args"], str(out / "val_21_physics.h5"),
                                 0, 1, 2)
    P, K = lab.read(pfile), lab.read(kinematic)
    listed = np.loadtxt(out / "val_21.voxels.txt", dtype=np.int64, ndmin=2)
    assert {tuple(v) for v in P.support} == {tuple(v) for v in listed}, "exactly the listed voxels"
    assert P.evaluated.all()
    assert np.array_equal(P.occupancy, K.occupancy), "physics ran on the same generated terrain"
    model = os.path.join(REPO, "models", "voxtrav_fp32.vxw")
    res_path = tmp_path / "score.json"
    assert physics.main(["score", "--kinematic", kinematic, "--physics", pfile, "--models", model,
                         "--json", str(res_path)]) == 0
    r = json.load(open(res_path))
    assert r["voxels"] == len(listed)
    assert r["poses_stood"] > 0, "some poses stood in physics"
    assert r["poses_placed"] == r["poses_stood"] + r["stand_failed"]
    k = r["kinematic_vs_physics_rmse"]
    m = r["models"][model]["model_vs_physics_rmse"]
    assert 0.0 <= k <= 1.0 and 0.0 <= m <= 1.0

    # The outcomes file keeps what scoring needs: scoring from it alone gives the same result, bit
    # for bit, without the physics label file.
    outcomes = tmp_path / "outcomes.json"
    assert physics.main(["score", "--kinematic", kinematic, "--physics", pfile, "--models", model,
                         "--save-outcomes", str(outcomes), "--json", str(tmp_path / "s1.json")]) == 0
    assert os.path.getsize(outcomes) < os.path.getsize(pfile) / 20
    assert physics.main(["score", "--kinematic", kinematic, "--outcomes", str(outcomes), "--models", model,
                         "--json", str(tmp_path / "s2.json")]) == 0
    assert open(tmp_path / "s2.json").read() == open(res_path).read()
    assert physics.main(["score", "--kinematic", kinematic, "--models", model]) == 2, "nothing to score"
    other = tmp_path / "val_22.h5"
    shutil.copy(kinematic, other)
    assert physics.main(["score", "--kinematic", str(other), "--outcomes", str(outcomes)]) == 2, \
        "outcomes of a patch without its kinematic file"

    # A relabelled subset (two voxels, other trial seeds) given after the full file replaces those
    # voxels' values instead of adding them; given first, the full file's values win.
    sub = out / "val_21.fix.voxels.txt"
    np.savetxt(sub, listed[:2], fmt="%d")
    args = list(plan[0]["args"])
    args[args.index("--voxels") + 1] = str(sub)
    fix = label_dask.run_shard(os.environ["VOXTRAV_SIM"], args + ["--label-seed", "99"],
                               str(out / "val_21_physics_fix.h5"), 0, 1, 2)
    scores = []
    for files in ([pfile, fix], [fix, pfile]):
        path = tmp_path / "score_fix.json"
        assert physics.main(["score", "--kinematic", kinematic, "--physics", *files, "--json", str(path)]) == 0
        scores.append(json.load(open(path)))
    assert scores[0]["voxels"] == scores[1]["voxels"] == len(listed), "each voxel once"
    assert scores[1]["poses_placed"] == r["poses_placed"] and scores[1]["poses_stood"] == r["poses_stood"]
    F = lab.read(fix)
    tried_p, tried_f = physics.physics_c1(P)[4], physics.physics_c1(F)[4]
    fixed = {tuple(v) for v in F.support[F.evaluated]}
    assert len(fixed) == 2
    expect = r["poses_placed"] - sum(int(t) for v, t in zip(P.support, tried_p) if tuple(v) in fixed) + \
        int(tried_f[F.evaluated].sum())
    assert scores[0]["poses_placed"] == expect, "the two voxels' placements come from the fix file"

    # Table II's physics column: evaluate picks each run's models out of the score file.
    run = tmp_path / "m2_c1"
    run.mkdir()
    shutil.copy(model, run / "model_fp32.vxw")
    shutil.copy(os.path.join(REPO, "models", "voxtrav.vxw"), run / "model_int8.vxw")
    run_score = tmp_path / "run_score.json"
    assert physics.main(["score", "--kinematic", kinematic, "--physics", pfile, "--models",
                         str(run / "model_fp32.vxw"), str(run / "model_int8.vxw"), "--json", str(run_score)]) == 0
    s = json.load(open(run_score))
    assert evaluate.main(["--runs", str(run), "--split", f"val={crops}", "--physics", str(run_score),
                          "--table", str(tmp_path / "table.md"), "--json", str(tmp_path / "table.json")]) == 0
    t = json.load(open(tmp_path / "table.json"))[0]
    assert t["rmse"]["physics"] == s["models"][str(run / "model_fp32.vxw")]["model_vs_physics_rmse"]
    assert t["rmse_int8"]["physics"] == s["models"][str(run / "model_int8.vxw")]["model_vs_physics_rmse"]
    assert t["kinematic_vs_physics_rmse"] == s["kinematic_vs_physics_rmse"]
    assert "| physics fp32 | physics int8 |" in open(tmp_path / "table.md").read()

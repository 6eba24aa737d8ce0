"""dexmani_warp.evaluation.protocol (evaluate_run) and the evaluate command on tiny checkpoints: the JSON,
the landscape, refused outputs and a killed evaluation that continues."""

import json
import math
import os
import pathlib
import sys

import numpy as np
import pytest
import torch

from dexmani_warp import evaluation
from dexmani_warp.commands import evaluate as evaluate_command
from dexmani_warp.commands import train
from dexmani_warp.evaluation import protocol

torch.set_num_threads(1)
ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "rl"))
from rl_priors import tiny_frozen_prior  # noqa: E402

TINY = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--episode-length", "6", "--save-every", "1"]


@pytest.fixture(autouse=True)
def _single_process(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    """A PPO checkpoint of the training command after one CPU iteration (2 worlds, 6-step episodes)."""
    out = tmp_path_factory.mktemp("ppo") / "run"
    argv = ["--task", "cap", "--method", "ppo", *TINY, "--iterations", "1", "--no-eval", "--out", str(out)]
    assert train.main(argv) == 0
    return out


def test_config_and_path_errors(tmp_path):
    with pytest.raises(ValueError, match="--episodes-per-object"):
        evaluation.EvalConfig(episodes_per_object=0)
    with pytest.raises(ValueError, match="--splits"):
        evaluation.EvalConfig(splits=("seen", "train"))
    with pytest.raises(SystemExit, match=r"\[evaluate\] --splits"):
        evaluate_command.main([str(tmp_path), "--splits", "seen,train"])
    with pytest.raises(SystemExit, match="no checkpoint"):
        protocol.evaluate_run(tmp_path, evaluation.EvalConfig(device="cpu"))
    bad = tmp_path / "x.pt"
    torch.save({"weights": 1}, bad)
    with pytest.raises(SystemExit, match="not a train/run.py checkpoint"):
        protocol.evaluate_run(bad, evaluation.EvalConfig(device="cpu"))


def test_evaluate_tiny_ppo_checkpoint_writes_per_object_json(ppo_run, capsys):
    with pytest.raises(SystemExit, match="none of them in cap/unseen"):
        protocol.evaluate_run(
            ppo_run, evaluation.EvalConfig(device="cpu", objects=("cap_00",), progress=False)
        )
    # three seen objects on 2 worlds: two object groups (two envs) per seed; 1 episode each, two seeds
    argv = [
        str(ppo_run / "checkpoint.pt"),
        "--device",
        "cpu",
        "--num-envs",
        "2",
        "--episodes-per-object",
        "1",
    ]
    argv += ["--seeds", "2", "--objects", "cap_00,cap_01,cap_02,cap_u01", "--episode-length", "5"]
    assert evaluate_command.main(argv) == 0
    printed = capsys.readouterr().out
    assert "[eval] cap/leap ppo seen (mean action): success" in printed and "eval_1x2.json" in printed
    path = ppo_run / "eval_1x2.json"
    rep = json.loads(path.read_text())
    assert not [f for f in os.listdir(ppo_run) if f.endswith(".tmp")]
    assert rep["format"] == "dexmani_warp.eval/1"
    assert rep["run"]["method"] == "ppo" and rep["run"]["task"] == "cap" and rep["run"]["iterations"] == 1
    assert rep["run"]["preset"] == "cpu" and rep["run"]["env_steps"] == 16
    prov = rep["provenance"]
    assert len(prov["git_commit"]) == 40 and prov["device"] == "cpu" and prov["command"][1:] == argv
    assert {"torch", "warp-lang", "newton", "rsl-rl-lib", "monalysa"} <= set(prov["versions"])
    st = rep["settings"]
    assert st["episodes_per_object"] == 1 and st["seeds"] == 2 and st["policy"] == "mean"
    assert st["episode_length"] == 5 and st["seed_values"] == [1000, 1001] and st["control_hz"] == 20.0
    assert st["object_groups"]["seen"] == [["cap_00", "cap_01"], ["cap_02"]]
    assert set(rep["results"]) == {"mean"}
    seen, unseen = rep["results"]["mean"]["seen"], rep["results"]["mean"]["unseen"]
    assert sorted(seen["per_object"]) == ["cap_00", "cap_01", "cap_02"] and list(unseen["per_object"]) == [
        "cap_u01"
    ]
    for name, o in seen["per_object"].items():
        assert o["episodes_per_seed"] == [1, 1], name
        assert len(o["success_rate"]["per_seed"]) == 2
    assert seen["episodes_per_seed"] == [3, 3] and unseen["episodes_per_seed"] == [1, 1]
    for k in ("success_rate", "mean_angle", "episode_length", "tci", "ldlj", "sparc"):
        assert {"mean", "std", "per_seed"} <= set(seen[k]), k
    assert 0.0 <= seen["success_rate"]["mean"] <= 1.0
    assert seen["episode_length"]["mean"] <= 5 and seen["mean_angle"]["std"] is not None
    # one 5-step episode has 4 velocity samples: LDLJ / SPARC defined unless the cap never moved
    assert all(n <= 1 for n in unseen["ldlj_defined_per_seed"])
    tci = [v for v in seen["tci"]["per_seed"] if v is not None]
    assert all(0.0 < v <= 1.0 for v in tci)
    assert seen["not_counted"]["finished_past_quota"] >= 0
    assert rep["landscape"] is None  # ppo has no guidance


def test_evaluate_dexmani_run_with_landscape(tmp_path):
    """A DexMani checkpoint (tiny random prior): the mean-action landscape and the sampled policy."""
    from dexmani_warp.prior import export_frozen

    prior = tiny_frozen_prior("dexmani")
    prior.cfg = prior.config
    export_frozen(prior, tmp_path / "dexmani.pt")
    out = tmp_path / "dm"
    argv = ["--method", "dexmani", "--prior", str(tmp_path / "dexmani.pt"), *TINY, "--iterations", "1"]
    assert train.main([*argv, "--no-eval", "--out", str(out)]) == 0
    cfg = evaluation.EvalConfig(
        episodes_per_object=1,
        seeds=1,
        policy="both",
        splits=("seen",),
        num_envs=1,
        device="cpu",
        episode_length=8,
        objects=("cap_03",),
        tag="tiny",
        landscape_candidates=16,
        landscape_grid=9,
        progress=False,
    )
    rep = protocol.evaluate_run(out, cfg)
    assert json.loads((out / "eval_tiny.json").read_text())["run"]["guidance"] == "energy"
    assert set(rep["results"]) == {"mean", "sample"}
    assert rep["results"]["sample"]["seen"]["per_object"]["cap_03"]["episodes_per_seed"] == [1]
    land = rep["landscape"]
    assert land is not None, "no state with two fingertips in contact in 8 steps"
    assert land["object"] == "cap_03" and land["policy"] == "mean" and land["split"] == "seen"
    g = land["grid"]
    assert len(g["ticks"]) == 9 and len(g["energy"]) == 9 and all(len(r) == 9 for r in g["energy"])
    assert any(v is not None for r in g["energy"] for v in r)
    assert len(land["candidates"]["s"]) == 17  # a0 and 16 perturbations
    p = land["picks"]
    assert set(p) == {"zero", "energy", "shuffled", "greedy-m"}
    assert p["zero"]["s"] == p["zero"]["t"] == 0.0
    # e1 points at the energy pick, e2 spans greedy-M's: both lie in the plane, the energy pick on e1
    assert p["energy"]["off_plane"] < 1e-5 and abs(p["energy"]["t"]) < 1e-5 and p["energy"]["s"] >= 0
    assert p["greedy-m"]["off_plane"] < 1e-5
    # the energy pick is the argmin of the draw, a0 (zero guidance) one of its candidates
    e = [v for v in land["candidates"]["energy"] if v is not None]
    assert p["energy"]["energy"] == pytest.approx(min(e))
    if p["zero"]["energy"] is not None:
        assert p["energy"]["energy"] <= p["zero"]["energy"]
    assert math.isclose(np.linalg.norm(land["axes"]["e1"]), 1.0, rel_tol=1e-5)
    assert abs(np.dot(land["axes"]["e1"], land["axes"]["e2"])) < 1e-5


def test_existing_output_is_refused_and_a_killed_evaluation_continues(ppo_run, tmp_path, monkeypatch, capsys):
    """eval_<tag>.json is replaced only with --overwrite; --out is checked before the checkpoint is read; the
    finished rollouts of a killed evaluation are kept and the same command continues from them; a CPU run of
    the full protocol says its estimated time before it starts."""
    base = [str(ppo_run), "--device", "cpu", "--num-envs", "1", "--episodes-per-object", "1"]
    base += ["--splits", "seen"]
    base += ["--objects", "cap_00", "--episode-length", "4", "--no-quality", "--tag", "part", "--seeds", "2"]
    real = protocol.rollout
    calls = []

    def killed_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(protocol, "rollout", killed_second)
    with pytest.raises(KeyboardInterrupt):
        evaluate_command.main(base)
    partial = ppo_run / "eval_part.partial.json"
    assert json.loads(partial.read_text())["pieces"].keys() == {"mean/seen/1000/0"}
    assert not (ppo_run / "eval_part.json").exists()
    calls.clear()
    monkeypatch.setattr(protocol, "rollout", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert evaluate_command.main(base) == 0
    assert len(calls) == 1 and "continuing" in capsys.readouterr().out  # only the seed that was missing
    rep = json.loads((ppo_run / "eval_part.json").read_text())
    assert rep["results"]["mean"]["seen"]["episodes_per_seed"] == [1, 1] and not partial.exists()
    before = (ppo_run / "eval_part.json").read_bytes()
    with pytest.raises(SystemExit, match=r"eval_part.json: exists .*pass --overwrite to replace it"):
        evaluate_command.main(base)
    assert (ppo_run / "eval_part.json").read_bytes() == before
    assert evaluate_command.main([*base, "--overwrite"]) == 0
    # --out below a file: refused before the checkpoint is read
    assembly = protocol.TrainingAssembly
    monkeypatch.setattr(
        protocol, "TrainingAssembly", lambda *a, **k: pytest.fail("read the checkpoint first")
    )
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit, match="is a file, not a folder"):
        evaluate_command.main([*base, "--out", str(tmp_path / "file" / "e.json")])
    # the paper's protocol on the CPU: the estimate comes first
    monkeypatch.setattr(protocol, "TrainingAssembly", assembly)
    monkeypatch.setattr(protocol, "rollout", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        evaluate_command.main([str(ppo_run), "--device", "cpu", "--tag", "full"])
    note = capsys.readouterr().out
    assert "1000 episodes per object x 3 seed(s)" in note and " h at ~" in note and "--seeds 1" in note

"""train/evaluate.py: exact episodes per object, unbiased quotas, statistics, a tiny checkpoint's JSON."""

import itertools
import json
import math
import os
import pathlib
import sys
import types

import numpy as np
import pytest
import torch
from script_loader import load_script

torch.set_num_threads(1)
ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "rl"))
from rl_priors import tiny_frozen_prior  # noqa: E402

TINY = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--episode-length", "6", "--save-every", "1"]


def _load(name: str):
    return load_script(f"train/{name}.py")


@pytest.fixture(autouse=True)
def _single_process(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    """A PPO checkpoint of train/run.py after one CPU iteration (2 worlds, 6-step episodes)."""
    out = tmp_path_factory.mktemp("ppo") / "run"
    argv = ["--task", "cap", "--method", "ppo", *TINY, "--iterations", "1", "--no-eval", "--out", str(out)]
    assert _load("run").main(argv) == 0
    return out


# ---- quotas and the rollout loop on a stand-in env ---------------------------------------------------------
def test_world_quotas_share_exactly():
    ev = _load("evaluate")
    q = ev.world_quotas(torch.tensor([0, 0, 0, 1, 1, 2]), 3, 4)
    assert q.tolist() == [2, 1, 1, 2, 2, 4]
    for k, n in ((0, 3), (1, 2), (2, 1)):
        assert int(q[torch.tensor([0, 0, 0, 1, 1, 2]) == k].sum()) == 4, (k, n)
    with pytest.raises(ValueError, match="no world holds it"):
        ev.world_quotas(torch.tensor([0, 0]), 2, 3)
    # the fewest worlds with the smallest largest quota: 1000 x 10 caps on 4096 worlds is quota 3 either way
    assert ev.world_count(1000, 10, 4096) == 3340 and ev.world_count(1000, 4, 4096) == 4000
    for E, k, n in itertools.product((1, 2, 7, 1000), (1, 2, 3, 10), (3, 4, 100, 1000)):
        if k > n:  # evaluate_run splits such a split into object groups first
            with pytest.raises(ValueError, match="world_count"):
                ev.world_count(E, k, n)
            continue
        w = ev.world_count(E, k, n)
        assert k <= w <= min(n, E * k) and w % k == 0, (E, k, n, w)


class _CoinEnv:
    """Worlds whose episodes succeed with p = 0.5; a success ends after 2 steps, a failure after 10."""

    def __init__(self, world_object, names, seed=0):
        self.world_object = torch.tensor(world_object)
        self.num_envs, self.device, self.max_episode_length = len(world_object), "cpu", 10
        self.scene = types.SimpleNamespace(object_names=names)
        self.cfg = types.SimpleNamespace(sim=types.SimpleNamespace(control_hz=20.0))
        self.gen = torch.Generator().manual_seed(seed)
        n = self.num_envs
        self.t, self.will = torch.zeros(n, dtype=torch.long), torch.zeros(n, dtype=torch.bool)
        self.last_success = torch.zeros(n, dtype=torch.bool)
        self.last_episode_angle = torch.zeros(n)
        self._draw(torch.ones(n, dtype=torch.bool))

    def _draw(self, mask):
        self.will = torch.where(mask, torch.rand(self.num_envs, generator=self.gen) < 0.5, self.will)

    def get_observations(self):
        return torch.zeros(self.num_envs, 1)

    def step(self, action):
        self.t += 1
        done = self.t >= torch.where(self.will, 2, 10)
        self.last_success = torch.where(done, self.will, self.last_success)
        self.last_episode_angle = torch.where(done, self.will.float() * 6.3, self.last_episode_angle)
        self.t.masked_fill_(done, 0)
        self._draw(done)
        return self.get_observations(), torch.zeros(self.num_envs), done.long(), {}


def test_rollout_counts_exact_episodes_without_favouring_short_ones():
    ev = _load("evaluate")
    env = _CoinEnv([0, 0, 0, 1, 1], ["a", "b"])
    eps, counts = ev.rollout(env, env, lambda obs: obs, 200, quality=False)
    assert [sum(e["object"] == o for e in eps) for o in ("a", "b")] == [200, 200]
    # successes end 5x sooner: counting the first 200 episodes to end would give ~0.83, the quotas ~0.5
    for o in ("a", "b"):
        rate = np.mean([e["success"] for e in eps if e["object"] == o])
        assert abs(rate - 0.5) < 0.12, (o, rate)
    assert all(e["length"] == (2 if e["success"] else 10) for e in eps)
    assert counts["worlds"] == 5 and counts["finished_past_quota"] > 0  # quick worlds ran on, not counted
    assert counts["control_steps"] <= 100 * 10  # largest quota (100 for object b's 2 worlds) x 10 steps


def test_aggregate_mean_std_over_seeds_and_undefined_metrics():
    ev = _load("evaluate")

    def ep(obj, success, tci):
        return {"object": obj, "success": success, "angle": 1.0, "length": 5, "tci": tci}

    seed0 = [ep("a", True, 0.5), ep("b", False, float("nan"))]
    seed1 = [ep("a", False, 0.3), ep("b", False, 0.1)]
    for e in seed0 + seed1:
        e.update(ldlj=float("nan"), sparc=-2.0)
    r = ev.aggregate([seed0, seed1], ["a", "b"])
    assert r["success_rate"]["per_seed"] == [0.5, 0.0]
    assert r["success_rate"]["mean"] == pytest.approx(0.25)
    assert r["success_rate"]["std"] == pytest.approx(np.std([0.5, 0.0], ddof=1))
    assert r["tci"]["per_seed"] == [pytest.approx(0.5), pytest.approx(0.2)]  # NaN episodes left out
    assert r["tci_defined_per_seed"] == [1, 2]
    assert r["ldlj"]["mean"] is None and r["ldlj"]["per_seed"] == [None, None]
    assert r["tci_success"]["per_seed"][1] is None  # no successful episode in seed 1
    assert r["per_object"]["a"]["success_rate"]["per_seed"] == [1.0, 0.0]
    assert r["per_object"]["b"]["episodes_per_seed"] == [1, 1]
    one = ev.aggregate([seed0], ["a", "b"])
    assert one["success_rate"]["std"] is None  # one seed: no spread


def test_config_and_path_errors(tmp_path):
    ev = _load("evaluate")
    with pytest.raises(ValueError, match="--episodes-per-object"):
        ev.EvalConfig(episodes_per_object=0)
    with pytest.raises(ValueError, match="--splits"):
        ev.EvalConfig(splits=("seen", "train"))
    with pytest.raises(SystemExit, match=r"\[evaluate\] --splits"):
        ev.main([str(tmp_path), "--splits", "seen,train"])
    with pytest.raises(SystemExit, match="no checkpoint"):
        ev.evaluate_run(tmp_path, ev.EvalConfig(device="cpu"))
    bad = tmp_path / "x.pt"
    torch.save({"weights": 1}, bad)
    with pytest.raises(SystemExit, match="not a train/run.py checkpoint"):
        ev.evaluate_run(bad, ev.EvalConfig(device="cpu"))


# ---- a real checkpoint -------------------------------------------------------------------------------------
def test_evaluate_tiny_ppo_checkpoint_writes_per_object_json(ppo_run, capsys):
    ev = _load("evaluate")
    with pytest.raises(SystemExit, match="none of them in cap/unseen"):
        ev.evaluate_run(ppo_run, ev.EvalConfig(device="cpu", objects=("cap_00",), progress=False))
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
    assert ev.main(argv) == 0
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
    assert _load("run").main([*argv, "--no-eval", "--out", str(out)]) == 0
    ev = _load("evaluate")
    cfg = ev.EvalConfig(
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
    rep = ev.evaluate_run(out, cfg)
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
    ev = _load("evaluate")
    base = [str(ppo_run), "--device", "cpu", "--num-envs", "1", "--episodes-per-object", "1"]
    base += ["--splits", "seen"]
    base += ["--objects", "cap_00", "--episode-length", "4", "--no-quality", "--tag", "part", "--seeds", "2"]
    real = ev.rollout
    calls = []

    def killed_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(ev, "rollout", killed_second)
    with pytest.raises(KeyboardInterrupt):
        ev.main(base)
    partial = ppo_run / "eval_part.partial.json"
    assert json.loads(partial.read_text())["pieces"].keys() == {"mean/seen/1000/0"}
    assert not (ppo_run / "eval_part.json").exists()
    calls.clear()
    monkeypatch.setattr(ev, "rollout", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert ev.main(base) == 0
    assert len(calls) == 1 and "continuing" in capsys.readouterr().out  # only the seed that was missing
    rep = json.loads((ppo_run / "eval_part.json").read_text())
    assert rep["results"]["mean"]["seen"]["episodes_per_seed"] == [1, 1] and not partial.exists()
    before = (ppo_run / "eval_part.json").read_bytes()
    with pytest.raises(SystemExit, match=r"eval_part.json: exists .*pass --overwrite to replace it"):
        ev.main(base)
    assert (ppo_run / "eval_part.json").read_bytes() == before
    assert ev.main([*base, "--overwrite"]) == 0
    # --out below a file: refused before the checkpoint is read
    assembly = ev.TrainingAssembly
    monkeypatch.setattr(ev, "TrainingAssembly", lambda *a, **k: pytest.fail("read the checkpoint first"))
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit, match="is a file, not a folder"):
        ev.main([*base, "--out", str(tmp_path / "file" / "e.json")])
    # the paper's protocol on the CPU: the estimate comes first
    monkeypatch.setattr(ev, "TrainingAssembly", assembly)
    monkeypatch.setattr(ev, "rollout", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        ev.main([str(ppo_run), "--device", "cpu", "--tag", "full"])
    note = capsys.readouterr().out
    assert "1000 episodes per object x 3 seed(s)" in note and " h at ~" in note and "--seeds 1" in note


def test_an_interrupted_evaluation_is_summarized_without_its_checkpoint(tmp_path, capsys):
    ev = _load("evaluate")

    def eps(rate, obj):
        return [{"object": obj, "success": i < 10 * rate, "angle": 6.3, "length": 100, "tci": 0.1,
                 "ldlj": -20.0, "sparc": -4.0} for i in range(10)]  # fmt: skip

    pieces = {  # seen: seeds 1000 and 1001 finished both groups, 1002 one; unseen: seed 1000 only
        "mean/seen/1000/0": eps(0.2, "a"), "mean/seen/1000/1": eps(0.4, "b"),
        "mean/seen/1001/0": eps(0.6, "a"), "mean/seen/1001/1": eps(0.2, "b"),
        "mean/seen/1002/0": eps(1.0, "a"), "mean/unseen/1000/0": eps(0.5, "c"),
    }  # fmt: skip
    data = {"format": ev.FORMAT + "/partial", "fingerprint": {}, "pieces": {}}
    data["pieces"] = {k: {"episodes": v, "counts": {}} for k, v in pieces.items()}
    (tmp_path / "eval_10x3.partial.json").write_text(json.dumps(data))
    res = ev.partial_results(tmp_path / "eval_10x3.partial.json")
    seen, unseen = res["mean"]["seen"], res["mean"]["unseen"]
    assert seen["seeds"] == [1000, 1001] and seen["success_rate"]["mean"] == pytest.approx(0.35)
    assert unseen["seeds"] == [1000] and unseen["success_rate"]["mean"] == pytest.approx(0.5)
    argv = [str(tmp_path), "--episodes-per-object", "10", "--seeds", "3", "--summarize-partial"]
    assert ev.main(argv) == 0
    out = capsys.readouterr().out
    assert "seen (mean action), seeds [1000, 1001]: success 35.0 ± 7.1 %" in out
    (tmp_path / "eval_10x3.partial.json").write_text("{}")
    with pytest.raises(SystemExit, match="not a partial evaluation"):
        ev.main(argv)

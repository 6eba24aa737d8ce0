"""train/export.py: a checkpoint alone rebuilds and exports its policy (PPO: an MLP; DexMani: guidance)."""

import importlib
import json
import pathlib
import sys

import pytest
import torch

torch.set_num_threads(1)
ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "rl"))  # the RL tests' small prior helpers
from rl_priors import tiny_frozen_prior  # noqa: E402

from dexmani_warp.cli import run_main  # noqa: E402
from dexmani_warp.rl.build import build_from_checkpoint  # noqa: E402

TINY = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--episode-length", "6", "--save-every", "1"]


def _load(name):
    """The command module behind ``train/<name>.py`` (``run`` is ``dexmani_warp.commands.train``)."""
    return importlib.import_module(f"dexmani_warp.commands.{'train' if name == 'run' else name}")


@pytest.fixture(autouse=True)
def _single_process(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One-iteration PPO and DexMani runs of train/run.py (checkpoints with their configuration)."""
    from dexmani_warp.prior import export_frozen

    tmp = tmp_path_factory.mktemp("runs")
    prior = tiny_frozen_prior("dexmani")
    prior.cfg = prior.config  # export_frozen reads model.cfg
    export_frozen(prior, tmp / "prior.pt")
    run = _load("run")
    out = {}
    for method in ("ppo", "dexmani"):
        extra = ["--prior", str(tmp / "prior.pt")] if method == "dexmani" else []
        argv = [
            "--method",
            method,
            *extra,
            *TINY,
            "--iterations",
            "1",
            "--no-eval",
            "--out",
            str(tmp / method),
        ]
        assert run.main(argv) == 0
        out[method] = tmp / method / "checkpoint.pt"
    out["prior"] = tmp / "prior.pt"
    return out


def test_ppo_checkpoint_exports_as_an_mlp(runs, tmp_path):
    export = _load("export")
    assert export.main([str(runs["ppo"].parent), "--out", str(tmp_path)]) == 0  # a run folder is accepted
    meta = json.loads((tmp_path / "export.json").read_text())
    assert meta["method"] == "ppo" and [g for g, _ in meta["inputs"]["obs"]] == ["policy"]
    built, _ = build_from_checkpoint(runs["ppo"])
    actor = built.runner.alg.get_policy()
    obs = built.train_env.get_observations()
    x = 3.0 * torch.randn(4, meta["inputs"]["obs"][0][1], generator=torch.Generator().manual_seed(0))
    jit = torch.jit.load(str(tmp_path / "policy.pt"))
    with torch.no_grad():
        want = actor({"policy": x, **{k: v.expand(4, -1) for k, v in obs.items() if k != "policy"}})
        torch.testing.assert_close(jit(x), want.clamp(-1.0, 1.0), atol=1e-5, rtol=0)
    ort = pytest.importorskip("onnxruntime")
    (y,) = ort.InferenceSession(str(tmp_path / "policy.onnx")).run(None, {"obs": x.numpy()})
    torch.testing.assert_close(torch.from_numpy(y), jit(x), atol=1e-4, rtol=0)


def test_dexmani_checkpoint_exports_with_its_guidance(runs, tmp_path):
    from dexmani_warp.rl.deploy import deployment_module

    export = _load("export")
    assert export.main([str(runs["dexmani"]), "--out", str(tmp_path), "--no-onnx"]) == 0
    meta = json.loads((tmp_path / "export.json").read_text())
    assert (meta["method"], meta["guidance"], meta["files"]) == (
        "dexmani",
        "energy",
        {"torchscript": "policy.pt"},
    )
    built, _ = build_from_checkpoint(runs["dexmani"])
    actor = built.runner.alg.get_policy()
    x = torch.cat([built.train_env.get_observations()[g] for g, _ in meta["inputs"]["obs"]], -1)
    xi = torch.randn(1, *meta["inputs"]["xi"], generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        got = torch.jit.load(str(tmp_path / "policy.pt"))(x, xi)
        torch.testing.assert_close(got, deployment_module(actor)(x, xi), atol=1e-5, rtol=0)
    # the trained weights were loaded (not a fresh actor): the base MLP equals the checkpoint's
    saved = torch.load(runs["dexmani"], weights_only=False)["actor_state_dict"]
    torch.testing.assert_close(actor.state_dict()["base.0.weight"], saved["base.0.weight"])


def test_export_errors_are_one_line_and_name_the_file(runs, tmp_path, capsys):
    export = _load("export")
    bad = tmp_path / "checkpoint.pt"
    bad.write_bytes(runs["ppo"].read_bytes()[:2000])  # truncated
    assert run_main(export.main, [str(bad), "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}: not a readable checkpoint" in err
    assert not (tmp_path / "x").exists()  # refused before anything was written
    raw = torch.load(runs["dexmani"], weights_only=False)
    raw["infos"]["build"]["prior"] = str(tmp_path / "moved.pt")
    torch.save(raw, bad)
    assert run_main(export.main, [str(bad), "--out", str(tmp_path / "x")]) == 1
    assert "moved.pt does not exist" in capsys.readouterr().err
    assert (
        export.main([str(bad), "--out", str(tmp_path / "x"), "--prior", str(runs["prior"]), "--no-onnx"]) == 0
    )
    # an earlier export is replaced only with --overwrite
    before = (tmp_path / "x" / "policy.pt").read_bytes()
    again = [str(bad), "--out", str(tmp_path / "x"), "--prior", str(runs["prior"]), "--no-onnx"]
    with pytest.raises(SystemExit, match=r"earlier export \(export.json, policy.pt\); pass --overwrite"):
        export.main(again)
    assert (tmp_path / "x" / "policy.pt").read_bytes() == before
    assert export.main([*again, "--overwrite"]) == 0
    raw["infos"] = None  # an rsl_rl checkpoint saved by hand: nothing says how to rebuild it
    torch.save(raw, bad)
    assert run_main(export.main, [str(bad), "--out", str(tmp_path / "y")]) == 1
    assert "no training configuration" in capsys.readouterr().err

"""dexmani_warp.commands.train (train/run.py) end to end on CPU: PPO and DexMani runs, resume, the final
evaluation, method errors, 2-process gloo."""

import json
import os
import pathlib
import socket
import subprocess
import sys
import types

import pytest
import torch

from dexmani_warp.checkpoint_shards import shard_files

torch.set_num_threads(1)
ROOT = pathlib.Path(__file__).resolve().parents[2]
RUN = ROOT / "train" / "run.py"
sys.path.insert(0, str(ROOT / "tests" / "rl"))  # the RL tests' small prior helpers
from rl_priors import tiny_frozen_prior  # noqa: E402

from dexmani_warp.rl.build import BuildCfg, wrap_for_method  # noqa: E402

TINY = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--episode-length", "6", "--save-every", "1"]


def _load():
    from dexmani_warp.commands import train

    return train


def _tiny_prior(path, variant: str = "dexmani") -> str:
    """A real frozen prior file (random weights) at test size (``tests/rl/rl_priors.tiny_frozen_prior``)."""
    from dexmani_warp.prior import export_frozen

    prior = tiny_frozen_prior(variant)
    prior.cfg = prior.config  # export_frozen reads model.cfg
    export_frozen(prior, path)
    return str(path)


@pytest.fixture(autouse=True)
def _single_process(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


def test_train_resume_evaluate(tmp_path, capsys):
    run = _load()
    out = str(tmp_path / "run")
    base = ["--task", "cap", "--hand", "leap", "--method", "ppo", *TINY, "--out", out, "--seed", "1"]
    with pytest.raises(SystemExit, match="SimCfg.collide_every"):
        run.main(base + ["--iterations", "1", "--env", "sim.collide_every=0"])
    capsys.readouterr()
    shard = ["--checkpoint-shard-mib", "0.1"]  # the tensors in files of at most 100 KiB beside checkpoint.pt
    chunks = ["--save-every", "2", "--curve-every", "1"]  # one checkpoint, a curve row per iteration
    argv = base + ["--iterations", "2", "--no-eval", "--env", "sim.collide_every=2", *shard, *chunks]
    assert run.main(argv) == 0
    # two chunks: one TensorBoard file; rsl_rl's printout counts the run's iterations and steps (as the bar)
    printed = capsys.readouterr().out
    assert len(list(pathlib.Path(out).glob("events.out.tfevents*"))) == 1
    assert "Learning iteration 0/2" in printed and "Total steps: 32" in printed
    assert "Actor Model" not in printed and "Storing git diff" not in printed  # behind --verbose
    curve = json.load(open(os.path.join(out, "curve.json")))
    assert [r["iteration"] for r in curve] == [1, 2]
    assert curve[-1]["env_steps"] == 2 * 2 * 8  # iterations x envs x steps per env (cpu preset)
    assert all(0.0 <= r["success_rate"] <= 1.0 for r in curve) and curve[-1]["episodes"] >= 2
    assert all(r["row_overflow"] == 0 and 0 <= r["rows_peak"] <= 180 for r in curve)  # the njmax buffer
    assert all(r["contact_overflow"] == 0 and 0 <= r["contacts_peak"] <= 32 for r in curve)  # nconmax
    assert os.path.exists(os.path.join(out, "checkpoint.pt")) and os.path.exists(
        os.path.join(out, "curve.csv")
    )
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]
    ck = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=False)  # the settings: in the main file
    assert ck["infos"]["next_iter"] == 2 and ck["infos"]["method"] == "ppo" and len(ck["infos"]["curve"]) == 2
    shards = shard_files(os.path.join(out, "checkpoint.pt"))
    assert len(shards) == len(ck["__shards__"]) >= 2 and all(f.stat().st_size <= 0.1 * 2**20 for f in shards)

    # the mean action only: both policies (the default) are evaluated in test_baselines_train_and_evaluate,
    # test_dexmani_trains_and_evaluates_through_its_wrapper and tests/evaluation/test_protocol.py
    argv = ["--iterations", "1", "--resume", "--eval-envs", "16", "--eval-episodes", "1", "--eval-seeds", "1"]
    argv += ["--eval-policy", "mean"]
    with pytest.raises(
        SystemExit, match="trained with --protocol default, the command line gives --protocol paper"
    ):
        run.main(base + argv + ["--protocol", "paper"])
    assert run.main(["--out", out, "--device", "cpu", *argv]) == 0  # every setting from the checkpoint
    printed = capsys.readouterr().out
    assert "Learning iteration 2/3" in printed and "Total steps: 48" in printed  # continued, not restarted
    assert not shard_files(os.path.join(out, "checkpoint.pt"))  # saved as one file: the old shards are gone
    build = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=False)["infos"]["build"]
    assert (build["task"], build["env"], build["seed"], build["episode_length"]) == (
        "cap",
        ["sim.collide_every=2"],
        1,
        6,
    )
    assert build["num_envs"] == 2 and build["preset"] == "cpu"
    curve = json.load(open(os.path.join(out, "curve.json")))
    assert [r["iteration"] for r in curve] == [1, 2, 3]
    assert all(0.0 <= r["phantom_rate"] <= 0.01 for r in curve[2:])  # the default sensor model
    protocol = json.load(open(os.path.join(out, "eval_1x1.json")))  # the evaluation protocol's report
    assert protocol["run"]["protocol"] == "default" and protocol["settings"]["episodes_per_object"] == 1
    ev = json.load(open(os.path.join(out, "eval.json")))  # its figures
    assert {"seen", "unseen"} <= set(ev) and ev["unseen"]["episodes"] == 4  # 1 per unseen cap
    assert ev["source"] == "eval_1x1.json" and ev["seen"]["episodes"] == 10
    assert 0.0 <= ev["seen"]["success_rate"] <= 1.0
    # the checkpoint belongs to ppo: resuming it as another method is refused before any loading
    prior = _tiny_prior(tmp_path / "p.pt")
    with pytest.raises(
        SystemExit, match="was trained with --method ppo, the command line gives --method dexmani"
    ):
        run.main([*base[:4], "--method", "dexmani", "--prior", prior, *TINY, "--out", out, "--resume"])


def _recorded_run(tmp_path) -> tuple[pathlib.Path, dict]:
    """A run folder whose checkpoint records a BuildCfg with every setting off its default (no weights:
    ``--resume`` decides before it loads any)."""
    prior = _tiny_prior(tmp_path / "dexmani.pt")
    objects = tmp_path / "objects"
    objects.mkdir()
    cfg = BuildCfg(
        task="rotate",
        hand="leap",
        method="dexmani",
        guidance="zero",
        prior=prior,
        preset="cpu",
        num_envs=4,
        seed=3,
        encode_every=2,
        objects_root=str(objects),
        episode_length=7,
        protocol="paper",
        env=["reset.joint_noise=0.1", "sim.collide_every=2"],
        run_name="rotate_leap_dexmani-zero",
    )
    out = tmp_path / "run"
    out.mkdir()
    torch.save({"actor_state_dict": {}, "infos": {"build": cfg.to_dict()}}, out / "checkpoint.pt")
    return out, cfg.to_dict()


DISAGREE = {  # a value of each recorded setting's flag that differs from _recorded_run's
    "--task": "cap",
    "--hand": "allegro",
    "--objects-root": "elsewhere",
    "--method": "vta-e",
    "--guidance": "energy",
    "--prior": "other.pt",
    "--protocol": "default",
    "--env": "reset.joint_noise=0.2",
    "--num-envs": "8",
    "--seed": "4",
    "--preset": "throughput",
    "--episode-length": "9",
    "--encode-every": "1",
}


def test_resume_takes_every_setting_from_the_checkpoint(tmp_path):
    """--resume with no flags rebuilds the recorded run; each recorded flag that disagrees is refused in one
    line naming the setting and both values; flags that agree are accepted."""
    from dexmani_warp.dist_info import DistInfo

    run = _load()
    out, rec = _recorded_run(tmp_path)
    assert {flag for _, flag in run.RECORDED} == set(DISAGREE)
    (tmp_path / "other.pt").write_bytes(pathlib.Path(rec["prior"]).read_bytes())

    def plan(*flags):
        argv = ["--out", str(out), "--resume", "--device", "cpu", *flags]
        return run.plan_run(run.parse_args(argv), DistInfo.from_env(), run.given_flags(argv))

    p = plan()
    got = p.cfg.to_dict()
    for key in ("device", "compile_encoder"):
        got.pop(key), rec.pop(key)
    assert got == rec and p.tag == "dexmani-zero"
    assert (p.args.task, p.args.hand, p.args.num_envs, p.args.env) == (
        "rotate",
        "leap",
        4,
        ["reset.joint_noise=0.1", "sim.collide_every=2"],
    )
    for flag, value in DISAGREE.items():
        with pytest.raises(SystemExit) as e:
            plan(flag, value)
        msg = str(e.value)
        assert "\n" not in msg and msg.startswith("--resume: ") and f"gives {flag} {value}" in msg, msg
        field = flag[2:].replace("-", "_")
        before = " ".join(rec[field]) if isinstance(rec[field], list) else str(rec[field])
        assert f"trained with {flag} {before}" in msg, msg
    agree = [
        "--task",
        "rotate",
        "--num-envs",
        "4",
        "--env",
        "reset.joint_noise=0.1",
        "--env",
        "sim.collide_every=2",
        "--objects-root",
        rec["objects_root"],
    ]
    assert plan(*agree).cfg.to_dict()["env"] == ["reset.joint_noise=0.1", "sim.collide_every=2"]
    # a method without guidance: --guidance is refused as such
    torch.save(
        {"actor_state_dict": {}, "infos": {"build": BuildCfg(task="cap", method="ppo").to_dict()}},
        out / "checkpoint.pt",
    )
    with pytest.raises(SystemExit, match="trained with --method ppo, which uses no guidance"):
        plan("--guidance", "zero")


def test_dexmani_trains_and_evaluates_through_its_wrapper(tmp_path, monkeypatch):
    run = _load()
    prior = _tiny_prior(tmp_path / "dexmani.pt")
    stepped = []
    from dexmani_warp.rl.wrappers import MethodEnv

    rewrap = MethodEnv.rewrap
    monkeypatch.setattr(MethodEnv, "rewrap", lambda self, env: stepped.append(env) or rewrap(self, env))
    out = str(tmp_path / "dm")
    argv = [
        "--method",
        "dexmani",
        "--prior",
        prior,
        *TINY,
        "--out",
        out,
        "--iterations",
        "1",
        "--eval-envs",
        "16",
    ]
    assert run.main(argv) == 0
    ck = torch.load(os.path.join(out, "checkpoint.pt"), weights_only=False)
    assert (ck["infos"]["method"], ck["infos"]["guidance"]) == ("dexmani", "energy")
    actor = ck["actor_state_dict"]
    assert "log_stdr" in actor and any(k.startswith("res.") for k in actor)  # the residual actor, not an MLP
    ev = json.load(open(os.path.join(out, "eval.json")))
    assert ev["method"] == {"method": "dexmani", "guidance": "energy", "prior": prior}
    # the quick evaluation on the CPU: 2 episodes per object (10 seen caps, 4 unseen), one seed
    assert (ev["seen"]["episodes"], ev["unseen"]["episodes"], ev["source"]) == (20, 8, "eval_quick.json")
    # every split's env went through the method wrapper, once per evaluated policy (default --eval-policy
    # both: mean, sampled); the first one is wrapped when the policy is rebuilt on it, the others rewrapped
    assert [e.cfg.split for e in stepped] == ["unseen", "seen", "unseen"]


@pytest.mark.parametrize("method", ["vt", "vta-e"])
def test_baselines_train_and_evaluate(tmp_path, method):
    """An encoder-only baseline (vt) and the other residual method (vta-e: energy over human-pose changes)."""
    run = _load()
    prior = _tiny_prior(tmp_path / f"{method}.pt", method)
    out = tmp_path / method
    argv = ["--method", method, "--prior", prior, *TINY, "--out", str(out), "--iterations", "1"]
    assert run.main([*argv, "--eval-envs", "16", "--eval-policy", "both"]) == 0
    ev = json.load(open(out / "eval.json"))
    assert ev["method"]["method"] == method and ev["unseen"]["episodes"] == 8
    assert (ev["seen"]["policy"], ev["seen_sampled"]["policy"]) == ("mean", "sample")
    assert ev["unseen_sampled"]["episodes"] == 8
    assert ev["method"]["guidance"] == ("energy" if method == "vta-e" else None)
    actor = torch.load(out / "checkpoint.pt", weights_only=False)["actor_state_dict"]
    assert ("log_stdr" in actor) == (method == "vta-e")


def test_method_flag_errors_and_default_fallback(tmp_path, monkeypatch, capsys):
    run = _load()
    import dexmani_warp.prior.frozen as export

    missing = tmp_path / "pretrained"
    monkeypatch.setattr(export, "default_prior_path", lambda v="dexmani": missing / f"{v}.pt")
    with pytest.raises(SystemExit, match="--guidance zero: only the residual methods"):
        run.main(["--method", "vt", "--guidance", "zero", "--device", "cpu"])
    with pytest.raises(SystemExit, match="--method ppo uses no prior"):
        run.main(["--method", "ppo", "--prior", "x.pt", "--device", "cpu"])
    with pytest.raises(SystemExit, match="no such file"):
        run.main(["--method", "vtm", "--prior", str(tmp_path / "nope.pt"), "--device", "cpu"])
    want = (
        "python train/pretrain.py --variant vta-e --data data/human --out runs/prior/vta-e --install-default"
    )
    with pytest.raises(SystemExit, match="does not exist") as e:
        run.main(["--method", "vta-e", "--device", "cpu"])
    assert want in str(e.value)
    # the encoder is compiled by default on CUDA only (None = by device); both ways can be forced
    assert run.parse_args([]).compile_encoder is None
    assert run.parse_args(["--no-compile-encoder"]).compile_encoder is False
    assert run.parse_args(["--compile-encoder"]).compile_encoder is True
    # implicit default: dexmani with its shipped prior, or ppo (with a note) while that prior is missing
    assert run.resolve_method(run.parse_args([])) == ("ppo", "energy", None)
    assert "falls back to --method ppo" in capsys.readouterr().out
    missing.mkdir()
    _tiny_prior(missing / "dexmani.pt")
    assert run.resolve_method(run.parse_args(["--task", "faucet", "--hand", "xhand"])) == (
        "dexmani",
        "energy",
        str(missing / "dexmani.pt"),
    )
    # a prior of the wrong variant is refused by name
    vt = _tiny_prior(tmp_path / "vt.pt", "vt")
    env = types.SimpleNamespace(device="cpu")
    with pytest.raises(ValueError, match="variant"):
        wrap_for_method(BuildCfg(method="dexmani", prior=vt), env)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_gloo_processes_then_resume_in_one(tmp_path):
    """torchrun-style launch (RANK/WORLD_SIZE env): rank 0 writes everything, rank 1 nothing; G=2 -> G=1."""
    port, procs = str(_free_port()), []
    for rank in range(2):
        env = dict(
            os.environ,
            RANK=str(rank),
            LOCAL_RANK=str(rank),
            WORLD_SIZE="2",
            MASTER_ADDR="127.0.0.1",
            MASTER_PORT=port,
            OMP_NUM_THREADS="1",
        )
        argv = [
            sys.executable,
            str(RUN),
            "--method",
            "ppo",
            *TINY,
            "--iterations",
            "1",
            "--out",
            str(tmp_path / f"out{rank}"),
            "--seed",
            "3",
            "--eval-envs",
            "16",
            "--eval-policy",
            "mean",
        ]
        procs.append(
            subprocess.Popen(
                argv, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
            )
        )
    logs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], logs[0][-3000:] + logs[1][-3000:]
    out = tmp_path / "out0"
    assert (
        (out / "checkpoint.pt").is_file() and (out / "curve.json").is_file() and (out / "eval.json").is_file()
    )
    assert list(out.glob("events.out.tfevents*")), sorted(os.listdir(out))
    assert not (tmp_path / "out1").exists()  # rank 1 wrote nothing
    assert "x 2 process(es)" in logs[0] and "[run]" not in logs[1]
    curve = json.load(open(out / "curve.json"))
    assert curve[0]["env_steps"] == 2 * 2 * 8  # ranks x envs per rank x steps
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ck["infos"]["world_size"] == 2

    run = _load()
    assert (
        run.main(["--method", "ppo", *TINY, "--iterations", "1", "--out", str(out), "--resume", "--no-eval"])
        == 0
    )
    curve = json.load(open(out / "curve.json"))
    assert [r["iteration"] for r in curve] == [1, 2] and curve[1]["env_steps"] == 32 + 2 * 8
    ck2 = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ck2["infos"]["world_size"] == 1 and ck2["infos"]["next_iter"] == 2


def test_run_folder_is_never_replaced_silently_nor_left_half_made(tmp_path, monkeypatch):
    run = _load()
    out = tmp_path / "run"
    base = ["--method", "ppo", *TINY, "--iterations", "1", "--no-eval", "--out", str(out)]
    assert run.main(base) == 0
    before = (out / "checkpoint.pt").read_bytes()
    with pytest.raises(SystemExit, match="pass --resume to continue it, --overwrite to replace it"):
        run.main(base)
    with pytest.raises(SystemExit, match="pass one"):
        run.main([*base, "--resume", "--overwrite"])
    monkeypatch.setattr(run, "make_task_env", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):  # --overwrite, then the new run fails before a checkpoint
        run.main([*base, "--overwrite"])
    assert (out / "checkpoint.pt").read_bytes() == before  # the old run is back
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    with pytest.raises(RuntimeError, match="boom"):  # a new run that fails after starting leaves no folder
        run.main([*base[:-1], str(tmp_path / "new")])
    assert not (tmp_path / "new").exists()


def test_preflight_names_the_bad_file_before_building_anything(tmp_path, monkeypatch):
    """Corrupted checkpoint, manifest, object USD and hand USD, a missing split: one line each, fast."""
    import shutil

    run = _load()
    monkeypatch.setattr(run, "build", lambda *a, **k: pytest.fail("preflight let a bad input through"))
    out = tmp_path / "run"
    out.mkdir()
    (out / "checkpoint.pt").write_bytes(b"PK\x03\x04 truncated")
    base = ["--method", "ppo", *TINY, "--iterations", "1"]
    with pytest.raises(SystemExit, match=r"--resume: .*checkpoint.pt: not a readable checkpoint") as e:
        run.main([*base, "--out", str(out), "--resume"])
    assert "\n" not in str(e.value)
    objects = tmp_path / "objects"
    shutil.copytree(ROOT / "assets_usd" / "objects" / "cap" / "seen", objects / "cap" / "seen")
    new = ["--out", str(tmp_path / "new"), "--objects-root", str(objects)]
    fix = r"objects.build --out .*objects --no-docs"
    with pytest.raises(SystemExit, match=rf"cap/unseen: .*no manifest.*{fix}"):
        run.main([*base, *new])  # evaluation would need the unseen split: found before training
    assert not (tmp_path / "new").exists()
    usd = sorted((objects / "cap" / "seen").glob("*.usda"))[0]
    usd.write_text(usd.read_text()[:300] + "\n  garbage (\n")
    with pytest.raises(SystemExit, match=rf"object '{usd.stem}': .*{usd.name}:\d+:\d+: "):
        run.main([*base, *new, "--no-eval"])
    (objects / "cap" / "seen" / "manifest.json").write_text('{"format_version": 1, "objects": [')
    with pytest.raises(SystemExit, match=r"cap/seen: .*manifest.json: not valid JSON"):
        run.main([*base, *new, "--no-eval"])
    prior = tmp_path / "prior.pt"
    prior.write_bytes(pathlib.Path(_tiny_prior(tmp_path / "p.pt")).read_bytes()[:1000])
    with pytest.raises(SystemExit, match=rf"--prior: {prior}: not a readable frozen prior"):
        run.main(["--method", "dexmani", "--prior", str(prior), *base[2:], "--out", str(tmp_path / "d")])
    hand = tmp_path / "hand.usda"
    hand.write_text("#usda 1.0\n(\n  garbage\n")
    with pytest.raises(SystemExit, match=rf"--hand {hand}: {hand}:3:\d+: "):
        run.main([*base, "--hand", str(hand), "--out", str(tmp_path / "h")])


def test_a_bad_guidance_entry_is_refused_before_anything_is_built(tmp_path):
    run = _load()
    argv = ["--method", "dexmani", *TINY, "--out", str(tmp_path / "r"), "--no-eval"]
    with pytest.raises(SystemExit, match=r"guidance.min_gap=-1.*must be >= 0|min_gap: must be >= 0"):
        run.main([*argv, "--env", "guidance.min_gap=-1"])
    assert not (tmp_path / "r").exists()

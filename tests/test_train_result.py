"""bench/train_result.py: a train/run.py folder becomes a valid ``train`` result that the report tabulates."""

import json

import pytest
import torch
from script_loader import load_script

from dexmani_warp import results as R

TR = load_script("bench/train_result.py", "train_result")

ARGS = dict(
    task="cap", hand="leap", method="ppo", guidance=None, prior=None, preset="throughput", num_envs=256,
    iterations=400, device="cpu", out="runs/x", resume=True, overwrite=False, max_minutes=None, save_every=10,
    eval_envs=None, no_eval=True, eval_episodes=None, eval_seeds=None, eval_policy="both",
    episode_length=None, protocol="paper", env=[], seed=1, encode_every=1, compile_encoder=None,
    objects_root="", video=False, sim=[], debug=False,
)  # fmt: skip
CURVE = [
    {
        "iteration": 5,
        "env_steps": 20480,
        "episodes": 40,
        "success_rate": 0.0,
        "mean_angle": 0.3,
        "exploded": 1,
    },
    {
        "iteration": 15,
        "env_steps": 61440,
        "episodes": 70,
        "success_rate": 0.25,
        "mean_angle": 2.0,
        "exploded": 2,
    },
]


def _run_folder(tmp_path, **infos):
    run = tmp_path / "run"
    run.mkdir()
    build = {"task": "cap", "hand": "leap", "method": "ppo", "preset": "throughput", "num_envs": 256,
             "device": "cpu", "seed": 1, "sim": [], "protocol": "paper", "env": []}  # fmt: skip
    base = {"args": ARGS, "build": build, "curve": CURVE, "method": "ppo", "world_size": 2}
    torch.save({"iter": 15, "infos": base | infos}, run / "checkpoint.pt")
    return run


def test_a_run_folder_becomes_a_train_result(tmp_path):
    run = _run_folder(tmp_path)
    (run / "eval.json").write_text(
        json.dumps({"seen": {"success_rate": 0.5, "mean_angle": 4.0, "episodes": 8}})
    )
    out = tmp_path / "results" / "2026-12-17_cpu_train-x"
    assert TR.main([str(run), "--out", str(out), "--notes", "n"]) == 0

    res = R.load(out / "result.json")
    assert res["kind"] == "train" and res["device"]["gpu"] == "cpu" and res["notes"] == "n"
    row = res["figures"][0]
    assert (row["env_steps"], row["success_rate"], row["iterations"]) == (61440, 0.25, 15)
    assert row["num_envs"] == 512 and row["protocol"] == "paper" and row["exploded"] == 3
    assert row["eval"]["seen"] == {
        "success_rate": 0.5,
        "episodes": 8,
        "mean_angle_rad": 4.0,
        "policy": "mean",
    }
    assert res["settings"] == {"preset": "throughput", "protocol": "paper"}
    cmd = res["command"][0]
    assert cmd.startswith("python train/run.py --task cap --hand leap --method ppo")
    assert "--protocol paper" in cmd and "--seed 1" in cmd and "--no-eval" in cmd
    assert "--resume" not in cmd and "--eval-seeds" not in cmd  # how it was reopened / a default
    assert "--sim" not in cmd  # ARGS records the empty list of a flag train/run.py no longer has
    assert (out / "curve.csv").read_text().splitlines()[0].startswith("iteration,env_steps")


def test_a_folder_without_a_run_is_named(tmp_path):
    with pytest.raises(SystemExit, match="no checkpoint"):
        TR.main([str(tmp_path), "--out", str(tmp_path / "o")])
    run = _run_folder(tmp_path, curve=[])
    with pytest.raises(SystemExit, match="curve is empty"):
        TR.main([str(run), "--out", str(tmp_path / "o")])
    assert not (tmp_path / "o" / "result.json").exists()


def test_a_folder_without_its_checkpoint_is_read_with_its_command(tmp_path):
    run = tmp_path / "copied"
    run.mkdir()
    (run / "curve.json").write_text(json.dumps(CURVE))
    out = tmp_path / "o"
    cmd = (
        "python train/run.py --task cap --hand leap --method ppo --num-envs 256 --iterations 15 "
        "--device cuda "
        "--no-eval --protocol paper --env hand_drive=asset"
    )
    assert TR.main([str(run), "--out", str(out), "--device-name", "NVIDIA H200", "--command", cmd]) == 0
    res = R.load(out / "result.json")
    row = res["figures"][0]
    assert res["device"]["gpu"] == "h200" and row["env_steps"] == 61440 and row["num_envs"] == 256
    assert row["preset"] == "paper"  # what train/run.py plans: the protocol fixes the preset
    assert row["env"] == ["hand_drive=asset"] and row["protocol_settings"]["hand_drive"] == "vtdexmanip"
    assert "--env hand_drive=asset" in res["command"][0]
    with pytest.raises(SystemExit, match="not a train/run.py command"):
        TR.main([str(run), "--out", str(out), "--command", "python train/evaluate.py x"])

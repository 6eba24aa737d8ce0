"""train/record.py: a checkpoint (made without training) becomes a playable video with the expected frame
count (mp4 through opencv, GIF through Pillow), from the viewer camera; train/run.py --video records one."""

import pathlib
import sys

import numpy as np
import pytest
import torch
import warp as wp

torch.set_num_threads(1)
wp.config.quiet = True
ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "rl"))  # the RL tests' small prior helpers
from rl_priors import tiny_frozen_prior  # noqa: E402

TINY = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--episode-length", "6"]


@pytest.fixture(scope="module")
def run():
    from dexmani_warp.commands import train

    return train


@pytest.fixture(scope="module")
def record(run):
    from dexmani_warp.commands import record

    return record


def save_untrained(run, cfg, path) -> None:
    """A checkpoint of ``cfg``'s untrained networks, saved as train/run.py saves (runner + infos["build"])."""
    from dexmani_warp.rl.build import build

    built = build(cfg, runner_cls=run.make_runner_class())
    built.runner.save_now = True
    infos = {"curve": [], "next_iter": 0, "method": cfg.method, "guidance": cfg.guidance}
    built.runner.save(str(path), dict(infos, build=cfg.to_dict()))


@pytest.fixture(scope="module")
def checkpoint(run, tmp_path_factory):
    """A run folder with a PPO checkpoint (LEAP + Unscrew Cap, episodes of 6 control steps)."""
    from dexmani_warp.rl.build import BuildCfg

    out = tmp_path_factory.mktemp("run")
    cfg = BuildCfg(task="cap", hand="leap", preset="cpu", num_envs=2, device="cpu", episode_length=6)
    save_untrained(run, cfg, out / "checkpoint.pt")
    return out


def read_video(path) -> list[np.ndarray]:
    import cv2

    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened(), path
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            return frames
        frames.append(f[..., ::-1])  # BGR -> RGB


def test_mp4_from_a_run_folder(record, checkpoint, capsys):
    argv = [str(checkpoint), "--num-envs", "2", "--steps", "5", "--size", "64", "--device", "cpu"]
    assert record.main(argv) == 0
    frames = read_video(checkpoint / "rollout.mp4")  # the default --out
    assert len(frames) == 6  # the first before any step, then one per control step
    assert frames[0].shape == (64, 128, 3)  # two 64 px tiles side by side
    assert "6 frames at 20 fps" in capsys.readouterr().out
    assert frames[3].astype(float).std() > 20  # an image, not a blank frame
    # the video is replaced only with --overwrite, and refused before any env is built
    before = (checkpoint / "rollout.mp4").read_bytes()
    with pytest.raises(SystemExit, match=r"rollout.mp4: exists; pass --overwrite"):
        record.main(argv)
    assert (checkpoint / "rollout.mp4").read_bytes() == before
    assert record.main([*argv, "--overwrite"]) == 0


def test_viewer_camera_sees_the_moving_part_hand_and_base(record):
    """Per world, the traced shape ids cover the cap, and other bodies (hand, bottle) besides the table."""
    from dexmani_warp.tasks import make_env

    env = make_env("cap", "leap", 2, "cpu", objects=("cap_00", "cap_09"))
    cam = record.viewer_camera(env, record.ViewCfg(size=64))
    assert cam.render().shape == (2, 3, 64, 64)
    cam.raytrace()
    n = env.model.shape_count
    sid = wp.to_torch(cam.shape_id).view(torch.int32).long()
    sid = torch.where((sid >= 0) & (sid < n), sid, n)  # n: no hit
    body = torch.cat([torch.as_tensor(env.model.shape_body.numpy()), torch.tensor([-1])]).long()[sid]
    part = cam.is_object[sid].float().mean((1, 2))
    other = ((body >= 0) & ~cam.is_object[sid]).float().mean((1, 2))
    assert (part > 0.004).all() and (other > 0.1).all(), (part, other)  # cap_00: 1.5 cm, ~0.8 %


def test_gif_every_other_step_from_a_checkpoint_file(record, checkpoint, tmp_path):
    from PIL import Image

    out = tmp_path / "clip.gif"
    argv = [
        str(checkpoint / "checkpoint.pt"),
        "--num-envs",
        "3",
        "--steps",
        "4",
        "--every",
        "2",
        "--size",
        "48",
    ]
    assert record.main([*argv, "--device", "cpu", "--out", str(out), "--split", "unseen"]) == 0
    im = Image.open(out)
    assert im.n_frames == 3 and im.size == (96, 96) and im.info["duration"] == 100  # 2 x 2 grid, 10 fps
    assert [p.name for p in tmp_path.iterdir()] == ["clip.gif"]  # no temp file left


def test_dexmani_checkpoint_steps_through_its_method_wrapper(run, record, tmp_path, monkeypatch):
    """A residual-method checkpoint (its prior recorded) records through the MethodEnv's rewrap."""
    from dexmani_warp.prior import export_frozen
    from dexmani_warp.rl.build import BuildCfg
    from dexmani_warp.rl.wrappers import MethodEnv

    prior = tiny_frozen_prior("dexmani")
    prior.cfg = prior.config  # export_frozen reads model.cfg
    export_frozen(prior, tmp_path / "prior.pt")
    cfg = BuildCfg(method="dexmani", prior=str(tmp_path / "prior.pt"), preset="cpu", num_envs=2, device="cpu")
    save_untrained(run, cfg, tmp_path / "checkpoint.pt")
    stepped = []
    rewrap = MethodEnv.rewrap
    monkeypatch.setattr(MethodEnv, "rewrap", lambda self, env: stepped.append(env) or rewrap(self, env))
    # --worlds: the older name of --num-envs still works
    argv = [str(tmp_path), "--worlds", "2", "--steps", "2", "--size", "32", "--device", "cpu"]
    assert record.main(argv) == 0
    assert len(read_video(tmp_path / "rollout.mp4")) == 3
    assert [(e.num_envs, e.cfg.split) for e in stepped] == [(2, "seen")]


def test_bad_targets_and_formats(record, checkpoint, tmp_path):
    with pytest.raises(SystemExit, match="no checkpoint"):
        record.main([str(tmp_path / "nothing"), "--device", "cpu"])
    with pytest.raises(SystemExit, match=r"--out .*x\.png: expected one of \.mp4"):
        record.main([str(checkpoint), "--out", str(tmp_path / "x.png"), "--device", "cpu"])
    assert not (tmp_path / "x.png").exists()
    (tmp_path / "file").write_text("x")  # --out below a file: refused before the rollout
    with pytest.raises(SystemExit, match="is a file, not a folder"):
        record.main([str(checkpoint), "--out", str(tmp_path / "file" / "v.mp4"), "--device", "cpu"])


def test_hand_label_is_the_file_stem(run):
    assert run.hand_label("leap") == "leap"
    assert run.hand_label("some/dir/my.usda") == "my" and run.hand_label("/abs/x/hand_v2.usda/") == "hand_v2"


@pytest.mark.slow
def test_run_video_after_training_with_a_hand_path(run, tmp_path, monkeypatch):
    """--hand as a path names the run folder by its stem; --video writes <out>/rollout.mp4 of one episode."""
    from dexmani_warp.hands.loader import builtin_usd_path

    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.chdir(tmp_path)
    argv = ["--hand", builtin_usd_path("leap"), "--method", "ppo", *TINY, "--iterations", "1", "--no-eval"]
    assert run.main([*argv, "--video"]) == 0
    out = tmp_path / "runs" / "cap_leap_ppo"
    assert (out / "checkpoint.pt").is_file()
    assert len(read_video(out / "rollout.mp4")) == 6 + 1  # one episode of --episode-length 6

"""Record a rollout video of a trained policy: a few worlds side by side, object angle and success overlaid.

    python train/record.py runs/cap_leap_dexmani                  # -> runs/cap_leap_dexmani/rollout.mp4
    python train/record.py runs/cap_leap_dexmani/checkpoint.pt --split unseen --num-envs 4 --out unseen.mp4
    python train/record.py runs/rotate_leap_ppo --out rotate.gif --size 200 --every 2   # a GIF for a page

The checkpoint is loaded as ``train/run.py`` evaluates it: ``dexmani_warp.rl.build.build_from_checkpoint``
rebuilds the run's task, hand, method wrapper and networks from the configuration the checkpoint records, and
the env of ``--split`` with ``--num-envs`` worlds is stepped through the same method wrapper
(``wrap_eval_env``). Frames come from ``dexmani_warp.rl.vision.RobotCamera`` (its raycaster, no
randomisation) with a fixed viewer pose per world, on the Warp CPU device or on CUDA. ``--out`` picks the
format: .mp4 (MPEG-4 part 2), .avi (MJPEG), .webm (VP9) through opencv; .gif through Pillow (all frames are
kept in memory: use --size / --every for long clips). Files are written atomically.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from dexmani_warp.cli import (
    add_debug_flag,
    add_device,
    add_num_envs,
    add_out,
    add_seed,
    add_verbose_flag,
    quiet_startup,
)

VIDEO_EXT = {".mp4": "mp4v", ".avi": "MJPG", ".webm": "VP90"}  # opencv fourcc per container
FORMATS = (*VIDEO_EXT, ".gif")


@dataclass(frozen=True)
class ViewCfg:
    """Viewer camera of every world (where it looks and from how far: :func:`viewer_points`).

    ``azimuth`` / ``elevation`` rad of the eye about the look-at point (azimuth from world +x; the hand's
    fingers point along +x, so -60 deg sees the fingers' front and the thumb side); ``margin`` scales the
    distance at which the scene's extent fills the vertical field of view ``fov`` rad. ``object_color`` RGB
    in [0, 1] (the moving part, so it stands out from base and hand).
    """

    size: int = 320  # px, square tile per world
    fov: float = 0.8
    azimuth: float = math.radians(-60.0)
    elevation: float = math.radians(25.0)
    margin: float = 1.1
    object_color: tuple[float, float, float] = (0.95, 0.55, 0.15)


def viewer_points(env, cfg: ViewCfg) -> tuple[torch.Tensor, torch.Tensor]:
    """(eye, look-at) [N, 3] m, world frame, of each world's viewer camera, from the env at reset.

    The eye looks at the midpoint of the moving part's centre and the wrist, lowered by a tenth of the
    extent (so the base is in view too), from ``margin`` times the distance at which the extent fills the
    field of view; the extent is the larger of table-to-wrist + 5 cm and 1.3 x the hand's reach (wrist to
    farthest fingertip).
    """
    pose = env.object_pose  # [N, 7] moving body
    dev = pose.device
    top = torch.as_tensor(env.scene.object_top, dtype=torch.float32, device=dev)
    height = torch.as_tensor([o.height for o in env.scene.objects], dtype=torch.float32, device=dev)
    height = height[torch.as_tensor(env.scene.world_object, device=dev)]
    centre = torch.stack([pose[:, 0], pose[:, 1], top - 0.5 * height], -1)
    wrist = env.wrist_pos
    reach = (env.fingertip_world() - wrist[:, None]).norm(dim=-1).nan_to_num(0.0).amax(-1)
    extent = torch.maximum(wrist[:, 2] + 0.05, 1.3 * reach)
    look = 0.5 * (centre + wrist)
    look[:, 2] -= 0.1 * extent
    dist = cfg.margin * extent / (2.0 * math.tan(0.5 * cfg.fov))
    ce, se = math.cos(cfg.elevation), math.sin(cfg.elevation)
    d = torch.tensor([ce * math.cos(cfg.azimuth), ce * math.sin(cfg.azimuth), se], device=dev)
    return look + dist[:, None] * d, look


def viewer_camera(env, cfg: ViewCfg):
    """A ``RobotCamera`` on ``env`` without randomisation whose per-world eye and look-at are
    :func:`viewer_points`, held as the camera's wrist-frame offsets (its kernel places the camera from the
    hand's wrist, so the view follows a per-episode wrist draw)."""
    import warp as wp

    from dexmani_warp.quat import quat_mul, quat_rotate, quat_rotate_inv
    from dexmani_warp.rl.vision import CameraConfig, RobotCamera

    ccfg = CameraConfig(
        eye=(0.0, 0.0, 0.0), look_at=(0.0, 0.0, 0.0), fov=cfg.fov, randomize=False, background=(235, 235, 235)
    )
    cam = RobotCamera(env, ccfg, cfg.size)
    eye, look = viewer_points(env, cfg)
    root = wp.to_torch(env.state.body_q)[cam.root]  # [N, 7] hand root, as the camera kernel reads it
    wq = quat_mul(root[:, 3:], cam.r2w_q.expand(env.num_envs, 4))
    wpos = root[:, :3] + quat_rotate(root[:, 3:], cam.r2w_p.expand(env.num_envs, 3))
    cam.eye_off.copy_(quat_rotate_inv(wq, eye - wpos))
    cam.look_off.copy_(quat_rotate_inv(wq, look - wpos))
    cam.obj_color.copy_(torch.tensor(cfg.object_color, device=cam.device).expand(env.num_envs, 3))
    return cam


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float, color) -> None:
    """White-on-dark outlined text (readable on any background), in place on an RGB image."""
    import cv2

    thick = max(1, round(2 * scale))
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), thick + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, thick, cv2.LINE_AA)


def overlay(tile: np.ndarray, name: str, angle: float, goal: float, success: bool, t: float) -> np.ndarray:
    """Object name, task angle (deg, of the goal) and time on one world's RGB tile [S, S, 3]; SUCCESS once
    the world has reached the goal."""
    s = tile.shape[0] / 320.0  # text scale follows the tile size
    out = np.ascontiguousarray(tile)
    _text(out, name, (int(8 * s), int(22 * s)), 0.55 * s, (255, 255, 255))
    _text(out, f"angle {math.degrees(angle):.0f} / {math.degrees(goal):.0f} deg", (int(8 * s), int(44 * s)),
          0.55 * s, (255, 255, 255))  # fmt: skip
    _text(out, f"t = {t:4.1f} s", (int(8 * s), tile.shape[0] - int(10 * s)), 0.5 * s, (255, 255, 255))
    if success:
        _text(out, "SUCCESS", (tile.shape[1] - int(112 * s), int(22 * s)), 0.6 * s, (60, 220, 60))
    return out


def grid(tiles: list[np.ndarray]) -> np.ndarray:
    """Tiles [S, S, 3] in a near-square grid (empty cells dark grey)."""
    n = len(tiles)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    S = tiles[0].shape[0]
    out = np.full((rows * S, cols * S, 3), 40, np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, cols)
        out[r * S : (r + 1) * S, c * S : (c + 1) * S] = t
    return out


class FrameWriter:
    """Frames (RGB uint8 [H, W, 3]) into ``path``, in the format of ``fmt`` (a suffix of FORMATS)."""

    def __init__(self, path: str | os.PathLike, fps: float, fmt: str):
        if fmt not in FORMATS:
            raise ValueError(f"video format {fmt!r}: expected one of {', '.join(FORMATS)}")
        self.path, self.fps, self.fmt = Path(path), float(fps), fmt
        self.frames, self.count, self._vw = [], 0, None

    def write(self, rgb: np.ndarray) -> None:
        import cv2

        if self.fmt == ".gif":
            from PIL import Image

            self.frames.append(Image.fromarray(rgb).quantize(colors=255, method=Image.Quantize.MEDIANCUT))
        else:
            if self._vw is None:
                h, w = rgb.shape[:2]
                self._vw = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*VIDEO_EXT[self.fmt]),
                                           self.fps, (w, h))  # fmt: skip
                if not self._vw.isOpened():
                    raise RuntimeError(f"opencv cannot write {self.fmt} ({VIDEO_EXT[self.fmt]}) here")
            self._vw.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        self.count += 1

    def close(self) -> None:
        """Finish the file."""
        if self.fmt == ".gif":
            if not self.frames:
                raise RuntimeError("no frames to write")
            ms = max(20, round(1000.0 / self.fps / 10) * 10)  # GIF delays are in 10 ms steps
            self.frames[0].save(self.path, save_all=True, append_images=self.frames[1:], duration=ms, loop=0,
                                format="GIF")  # fmt: skip
        elif self._vw is not None:
            self._vw.release()
            self._vw = None


@torch.inference_mode()
def record_rollout(policy, step_env, env, out, *, steps: int | None = None, every: int = 1,
                   view: ViewCfg = ViewCfg(), progress: bool = True) -> dict:  # fmt: skip
    """Step ``step_env`` (the method's wrapper around the task env ``env``) with ``policy`` for ``steps``
    control steps (default: one episode) and write a frame every ``every`` steps, the first before any step.

    Returns dict(path, frames, successes per world (reached the goal at least once), fps).
    """
    from tqdm import tqdm

    from dexmani_warp.atomic import atomic_path

    steps = env.max_episode_length if steps is None else int(steps)
    if steps < 0 or every < 1:
        raise ValueError(f"record_rollout: steps {steps} must be >= 0 and every {every} >= 1")
    dt = 1.0 / env.cfg.sim.control_hz
    cam = viewer_camera(env, view)
    names = [env.scene.object_names[int(k)] for k in env.scene.world_object]
    goal = float(env.cfg.success_angle)
    done_ok = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    fmt = Path(out).suffix.lower()

    def frame(t: int) -> None:
        img = cam.render().permute(0, 2, 3, 1).cpu().numpy()
        theta = env.theta.cpu().tolist()
        ok = done_ok.cpu().tolist()
        writer.write(
            grid([overlay(img[i], names[i], theta[i], goal, ok[i], t * dt) for i in range(len(img))])
        )

    with atomic_path(out) as tmp:  # a complete file or none (the old one kept)
        writer = FrameWriter(tmp, 1.0 / (dt * every), fmt)
        try:
            obs = step_env.get_observations()
            frame(0)
            for t in tqdm(range(1, steps + 1), desc="record", disable=not progress, leave=False):
                obs, _, dones, _ = step_env.step(policy(obs))
                done_ok |= dones.bool() & env.last_success
                if t % every == 0:
                    frame(t)
        finally:
            writer.close()
    return {"path": str(out), "frames": writer.count, "successes": done_ok.cpu().tolist(), "fps": writer.fps}


def record_built(policy, built, out, *, split: str = "seen", worlds: int = 4, seed: int = 1000,
                 steps: int | None = None, every: int = 1, view: ViewCfg = ViewCfg()) -> dict:  # fmt: skip
    """A rollout of ``policy`` on a new env of ``split`` (``worlds`` worlds, env seed ``seed``) of the run
    ``built`` (``dexmani_warp.rl.build.Built``), stepped through its method wrapper as run.py's evaluation."""
    from dexmani_warp.rl.build import make_task_env, wrap_eval_env

    env = make_task_env(built.cfg, worlds, split=split, seed=seed)
    step_env = wrap_eval_env(built.train_env, env)
    return record_rollout(policy, step_env, env, out, steps=steps, every=every, view=view)


def checkpoint_path(target: str) -> Path:
    """``target`` itself (a .pt file) or ``<target>/checkpoint.pt``; SystemExit naming it when missing."""
    p = Path(target)
    ck = p / "checkpoint.pt" if p.is_dir() else p
    if not ck.is_file():
        raise SystemExit(f"{target}: no checkpoint (expected a run folder with checkpoint.pt or a .pt file)")
    return ck


def check_out(out: Path, overwrite: bool) -> None:
    """Before any env is built: ``out`` is not an earlier video (unless ``overwrite``) and can be written."""
    from dexmani_warp.runs import OutputError, check_writable

    if out.is_dir():
        raise SystemExit(f"--out {out}: is a folder, not a video file")
    if out.exists() and not overwrite:
        raise SystemExit(f"--out {out}: exists; pass --overwrite to replace it or choose another --out")
    try:
        check_writable(out.parent)
    except OutputError as err:
        raise SystemExit(f"--out: {err}") from None


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "target", metavar="RUN_DIR|CHECKPOINT", help="run folder (its checkpoint.pt) or a .pt file"
    )
    p.add_argument(
        "--split", choices=("seen", "unseen", "all"), default="seen", help="objects (default seen)"
    )
    add_num_envs(p, 4, "side by side", aliases=("--worlds",))
    add_out(p, f"video file {'|'.join(FORMATS)} (default: <run dir>/rollout.mp4)")
    add_device(p)
    p.add_argument("--steps", type=int, default=None, help="control steps (default: one episode)")
    p.add_argument("--every", type=int, default=1, help="control steps per frame (default 1: real time)")
    p.add_argument("--size", type=int, default=ViewCfg.size, help="tile size per world, px (default 320)")
    p.add_argument("--policy", choices=("mean", "sample"), default="mean", help="mean action or sampled")
    add_seed(p, 1000, "of the env, as run.py's evaluation")
    p.add_argument("--objects-root", default=None, help="objects folder (default: the run's)")
    p.add_argument("--prior", default=None, help="frozen prior .pt (default: the one the checkpoint names)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing video (default: refuse it)")
    add_verbose_flag(p)
    add_debug_flag(p)
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    quiet_startup(args.verbose)
    torch.set_num_threads(1)
    if args.num_envs < 1 or args.size < 16 or args.every < 1:
        raise SystemExit(
            f"--num-envs {args.num_envs} >= 1, --size {args.size} >= 16, --every {args.every} >= 1"
        )
    ck = checkpoint_path(args.target)
    out = Path(args.out) if args.out else ck.parent / "rollout.mp4"
    if out.suffix.lower() not in FORMATS:
        raise SystemExit(f"--out {out}: expected one of {', '.join(FORMATS)}")
    check_out(out, args.overwrite)
    from dexmani_warp.rl.build import build_from_checkpoint

    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    changes = {k: v for k, v in (("objects_root", args.objects_root), ("prior", args.prior)) if v}
    built, _ = build_from_checkpoint(ck, num_envs=1, device=device, **changes)
    policy = built.runner.get_inference_policy(device=device)
    act = policy if args.policy == "mean" else (lambda o: policy(o, stochastic_output=True))
    view = ViewCfg(size=args.size)
    res = record_built(act, built, out, split=args.split, worlds=args.num_envs, seed=args.seed,
                       steps=args.steps, every=args.every, view=view)  # fmt: skip
    print(
        f"[record] {built.cfg.task}/{args.split} on {built.cfg.hand}: {res['frames']} frames at "
        f"{res['fps']:g} fps, {sum(res['successes'])}/{len(res['successes'])} worlds reached the goal "
        f"-> {res['path']}"
    )
    return 0

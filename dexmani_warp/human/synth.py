"""Synthetic human rotation demonstrations in the recording format: ``python -m dexmani_warp.human.synth``.

The paper's glove data is not public; this generator writes the same raw streams (21 Manus-order keypoints,
wrist pose, 256 Juqiao taxels, RGB) from a kinematic finger-gaiting model (see gait.py and
docs/human_data.md): a right hand with Buchholz segment ratios and a random size turns one of 27 objects about
the wrist z axis in either sense (recording i turns about +z when i is even, -z when odd: the axis d is in
the file), one digit releasing at a time, each digit re-grasping 0.4-0.7 times per second. Recording i depends
only on (seed, i), so results do not depend on --workers.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .format import Recording, write_recording
from .gait import hand_object_clearance, plan_gait, rollout, smooth_noise
from .glove import BEND_TAXELS, FINGER_GRID, PALM_TAXELS
from .kinematics import HandModel
from .shapes import OBJECTS, ObjectSpec, get_object

_PLAN_ATTEMPTS = 30
_HAND_DRAWS = 5  # hands tried per recording before the object is reported as unplannable


@dataclass(frozen=True)
class SynthConfig:
    """Generator settings (lengths m, angles rad, time s)."""

    recordings: int = 200
    seed: int = 0
    frames_min: int = 500
    frames_max: int = 600
    fps: float = 30.0
    image_size: int = 64  # 0 = no RGB
    cameras: int = 1
    # re-grasps of each digit per second; the object turns at cycle * rate. 0.4-0.7 Hz: a 4-digit grip then
    # switches its contact set 3-6 times per second, and most 4-frame windows keep one contact set (the change
    # a robot candidate makes); a fingertip sliding 1.5-3 cm per stroke at 1-2 cm/s (gait.CYCLE_RANGE)
    regrasp_min: float = 0.4
    regrasp_max: float = 0.7
    # object rotation per gait cycle [rad] (one re-grasp of every digit per cycle): see gait.CYCLE_RANGE
    cycle_min: float = 0.8
    cycle_max: float = 1.6
    # turn senses about the wrist z axis: "both" (even recordings +z, odd -z), "+z" or "-z"
    senses: str = "both"
    hand_length: tuple[float, float] = (0.17, 0.21)
    taxel_noise: float = 1.5  # counts (uint8)
    keypoint_noise: float = 0.0  # m, Gaussian; Manus keypoints come from a fixed skeleton, so 0 by default
    objects: tuple[str, ...] = ()  # object names; empty = all 27, cycled

    def __post_init__(self):
        if self.recordings < 1:
            raise ValueError(f"recordings: must be >= 1, got {self.recordings}")
        if not 16 <= self.frames_min <= self.frames_max:
            raise ValueError(
                f"frames_min/frames_max: need 16 <= min <= max, got {self.frames_min}, {self.frames_max}"
            )
        if self.image_size < 0 or self.cameras not in (1, 2):
            raise ValueError(
                f"image_size >= 0 and cameras in (1, 2) required, got {self.image_size}, {self.cameras}"
            )
        if self.senses not in ("both", "+z", "-z"):
            raise ValueError(f"senses: expected both | +z | -z, got {self.senses!r}")
        if not 0 < self.cycle_min <= self.cycle_max or not 0 < self.regrasp_min <= self.regrasp_max:
            raise ValueError(
                f"cycle_min/max and regrasp_min/max: need 0 < min <= max, got {self.cycle_min}, "
                f"{self.cycle_max}, {self.regrasp_min}, {self.regrasp_max}"
            )
        for name in self.objects:
            get_object(name)

    def sense(self, index: int) -> float:
        """+1 when recording ``index`` turns about the wrist's +z axis, -1 about -z."""
        if self.senses == "both":
            return 1.0 if index % 2 == 0 else -1.0
        return 1.0 if self.senses == "+z" else -1.0


def _taxels(rng, gap: np.ndarray, q: np.ndarray, noise: float) -> np.ndarray:
    """Juqiao frames [T,256] uint8 from pad compression (-gap, m) per digit [T,5] and joint angles [T,20]."""
    T = gap.shape[0]
    depth_mm = np.maximum(-gap, 0.0) * 1e3  # [T,5]
    row_w = np.array([1.0, 0.75, 0.2, 0.05])
    w = row_w[None, :, None] * rng.uniform(0.7, 1.0, size=(5, 1, 3))  # [5,4,3]
    gain = rng.uniform(40.0, 70.0, size=5)  # counts per mm of compression at the tip row
    out = np.zeros((T, 256))
    vals = depth_mm[:, :, None, None] * gain[None, :, None, None] * w[None]  # [T,5,4,3]
    out[:, FINGER_GRID.reshape(-1)] = vals.reshape(T, -1)
    pip = np.maximum(q[:, 2::4], 0.0)
    out[:, BEND_TAXELS] = 255.0 * np.clip(pip / 1.75, 0.0, 1.0)
    active = np.concatenate([FINGER_GRID.reshape(-1), BEND_TAXELS, PALM_TAXELS])
    baseline = rng.uniform(0.0, 3.0, size=active.size)
    out[:, active] += baseline + noise * rng.standard_normal((T, active.size))
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def _wrist_poses(rng, T: int) -> tuple[np.ndarray, np.ndarray]:
    """World pose of the wrist: palm down above a table, a random yaw, slow drift. -> R [T,3,3], p [T,3]."""
    base = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)) * Rotation.from_euler("x", np.pi)
    drift = smooth_noise(rng, T, 6, knots=max(3, T // 90))
    rot = Rotation.from_rotvec(np.radians(4.0) * drift[:, :3]) * base
    p = np.array([0.0, 0.0, 0.3]) + 0.01 * drift[:, 3:]
    return rot.as_matrix(), p


def _draw_hand(cfg: SynthConfig, rng) -> HandModel:
    hl = rng.uniform(*cfg.hand_length)
    return HandModel.from_size(hl, hl * rng.uniform(0.42, 0.48))


def _hand_and_plan(cfg: SynthConfig, spec: ObjectSpec, rng, model: HandModel | None):
    """A hand (``model``, or a new draw when None) and a feasible gait plan for it. A hand for which the
    planner finds no gait on this object in 400 placements (seen: a 0.20 m hand on ellipsoid_35_25) is
    replaced by a new draw, up to ``_HAND_DRAWS`` hands: a subject who cannot turn an object does not appear
    in its recordings."""
    for draw in range(_HAND_DRAWS):
        model = model or _draw_hand(cfg, rng)
        try:
            return model, plan_gait(spec, model, rng, tries=400, cycle_range=(cfg.cycle_min, cfg.cycle_max))
        except RuntimeError:
            if draw == _HAND_DRAWS - 1:
                raise
            model = None
    raise AssertionError("unreachable")


def generate_recording(cfg: SynthConfig, index: int) -> Recording:
    """Recording ``index`` of the dataset defined by ``cfg`` (deterministic in (cfg.seed, index))."""
    rng = np.random.default_rng([cfg.seed, index])
    names = cfg.objects or tuple(o.name for o in OBJECTS)
    spec: ObjectSpec = get_object(names[index % len(names)])
    model = _draw_hand(cfg, rng)
    T0 = int(rng.integers(cfg.frames_min, cfg.frames_max + 1))
    regrasp = rng.uniform(cfg.regrasp_min, cfg.regrasp_max)
    sense = cfg.sense(index)
    for _ in range(_PLAN_ATTEMPTS):  # the planner checks one turn; accept only if the whole episode is clean
        model, plan = _hand_and_plan(cfg, spec, rng, model)
        # the pace: every digit re-grasps `regrasp` times per second, so the object turns at cycle * regrasp;
        # a slow (short-stroke) grip gets a longer recording, up to 2x, for its full turn
        omega_mean = plan.cycle * regrasp
        T = int(min(2 * T0, max(T0, np.ceil(1.05 * 2 * np.pi * cfg.fps / omega_mean))))
        omega = omega_mean * (1.0 + 0.25 * smooth_noise(rng, T, 1, knots=6)[:, 0])
        theta = np.concatenate([[0.0], np.cumsum(omega[:-1] / cfg.fps)])
        theta *= max(1.0, 1.05 * 2 * np.pi / theta[-1])  # at least one full turn per episode
        theta = sense * theta  # the mirrored gait for -z: the same contacts, traversed backwards in time
        out = rollout(plan, spec, model, theta, rng)
        if out["reachable"].all():
            d, mask = hand_object_clearance(spec, model, out["keypoints"], theta, plan)
            if d[:, mask].min() >= -1e-3:
                break
    else:
        raise RuntimeError(f"recording {index} ({spec.name}): no clean episode in {_PLAN_ATTEMPTS} plans")
    kp_w = out["keypoints"]
    R, p = _wrist_poses(rng, T)
    kp = np.einsum("tij,tkj->tki", R, kp_w) + p[:, None, :]
    if cfg.keypoint_noise > 0:
        kp = kp + cfg.keypoint_noise * rng.standard_normal(kp.shape)
    wrist = np.concatenate([p, Rotation.from_matrix(R).as_quat()], 1)
    c3 = np.array([plan.center[0], plan.center[1], plan.z_near])
    R_obj = R @ Rotation.from_euler("z", theta[:, None]).as_matrix()
    obj = np.concatenate([p + R @ c3, Rotation.from_matrix(R_obj).as_quat()], 1)
    taxels = _taxels(rng, out["gap"], out["q"], cfg.taxel_noise)
    subject = int(rng.integers(0, 8))
    rgb = {}
    if cfg.image_size > 0:
        from .render import render_recording

        rgb = render_recording(kp, model, spec, obj, wrist, cfg.image_size, cameras=cfg.cameras)
    return Recording(
        keypoints=kp.astype(np.float32),
        wrist_pose=wrist.astype(np.float32),
        taxels=taxels,
        fps=cfg.fps,
        task=spec.task,
        object_id=spec.object_id,
        subject_id=subject,
        axis=np.array([0.0, 0.0, sense]),
        object_name=spec.name,
        rgb=rgb,
        object_pose=obj.astype(np.float32),
        object_shape=spec.to_json(),
        generator={
            "config": asdict(cfg),
            "index": index,
            "hand_length": model.hand_length,
            "hand_breadth": model.hand_breadth,
            "active_digits": plan.active.astype(int).tolist(),
            "object_center_wrist": c3.tolist(),
            "gait_cycle_rad": plan.cycle,
            "turn_sense": sense,
            "regrasp_hz": regrasp,
            "contact_switches_per_s": contact_switch_rate(out["in_contact"], cfg.fps),
            "pad_compression_m": plan.press,
        },
    )


def contact_switch_rate(in_contact: np.ndarray, fps: float) -> float:
    """Contact-set switches per second of contact states [T,5] bool (a digit going off or on counts once)."""
    changes = (in_contact[1:] != in_contact[:-1]).any(-1).sum()
    return float(changes) * fps / max(1, in_contact.shape[0] - 1)


def fixed_contact_share(in_contact: np.ndarray, delta: int) -> float:
    """Share of windows (t, t + delta) of contact states [T,5] bool in which the contact set never changes."""
    T = in_contact.shape[0]
    if T <= delta:
        return float("nan")
    switch = np.concatenate([[0], np.cumsum((in_contact[1:] != in_contact[:-1]).any(-1))])
    return float(np.mean(switch[delta:] == switch[:-delta]))


def _work(args) -> tuple[str, int]:
    cfg, index, out = args
    path = Path(out) / f"rec_{index:05d}.h5"
    rec = generate_recording(cfg, index)
    write_recording(path, rec)
    return str(path), rec.num_frames


def generate_dataset(
    cfg: SynthConfig, out, *, workers: int = 1, progress: bool = True
) -> list[tuple[str, int]]:
    """Write ``cfg.recordings`` files ``rec_XXXXX.h5`` under ``out``; returns [(path, frames)]."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(cfg, i, str(out)) for i in range(cfg.recordings)]
    bar = tqdm(total=len(jobs), desc="recordings", unit="rec", disable=not progress)
    results = []
    if workers <= 1:
        for j in jobs:
            results.append(_work(j))
            bar.update()
    else:
        with ProcessPoolExecutor(workers) as ex:
            for r in ex.map(_work, jobs, chunksize=1):
                results.append(r)
                bar.update()
    bar.close()
    return results


def _config_record(cfg: SynthConfig) -> dict:
    return json.loads(json.dumps(asdict(cfg)))  # tuples as lists, as read back from synth.json


def _missing(cfg: SynthConfig, out: Path) -> list[int]:
    """Indices of the recordings of ``cfg`` not yet in ``out`` as readable files."""
    from .format import RecordingFile, RecordingFormatError

    todo = []
    for i in range(cfg.recordings):
        try:
            with RecordingFile(out / f"rec_{i:05d}.h5") as rf:
                rf.check()
        except (FileNotFoundError, RecordingFormatError):
            todo.append(i)
    return todo


def main(argv=None) -> int:
    from tqdm import tqdm

    from dexmani_warp.atomic import atomic_write_json
    from dexmani_warp.cli import add_debug_flag, add_out
    from dexmani_warp.runs import OutputError, claim_output

    d = SynthConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_out(ap, "folder of the recordings", "data/human")
    ap.add_argument(
        "--recordings", type=int, default=d.recordings, help=f"number of recordings ({d.recordings})"
    )
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--frames-min", type=int, default=d.frames_min)
    ap.add_argument("--frames-max", type=int, default=d.frames_max)
    ap.add_argument(
        "--image-size", type=int, default=d.image_size, help="RGB size in pixels, 0 = no RGB (64)"
    )
    ap.add_argument("--cameras", type=int, default=d.cameras, choices=(1, 2))
    ap.add_argument("--objects", nargs="*", default=[], help="object names (default: all 27)")
    ap.add_argument("--workers", type=int, default=max(1, min(8, os.cpu_count() or 1)))
    ap.add_argument(
        "--resume",
        action="store_true",
        help="complete an interrupted dataset in --out (same settings): write only the missing recordings",
    )
    ap.add_argument("--overwrite", action="store_true", help="replace the dataset in --out")
    add_debug_flag(ap)
    a = ap.parse_args(argv)
    try:
        cfg = SynthConfig(
            recordings=a.recordings, seed=a.seed, frames_min=a.frames_min, frames_max=a.frames_max,
            image_size=a.image_size, cameras=a.cameras, objects=tuple(a.objects),
        )  # fmt: skip
    except (ValueError, KeyError) as e:
        raise SystemExit(f"synth: {e}") from None
    out = Path(a.out)
    record = out / "synth.json"  # the settings of the dataset in --out (checked by --resume)
    if a.resume and record.is_file() and json.loads(record.read_text()) != _config_record(cfg):
        raise SystemExit(f"--resume: {out} was generated with other settings ({record}); pass the same ones")
    try:
        with claim_output(
            out, resume=a.resume, overwrite=a.overwrite, product="rec_*.h5", markers=("synth.json",),
            what="dataset",
        ):  # fmt: skip
            atomic_write_json(record, _config_record(cfg), indent=1)
            todo = _missing(cfg, out) if a.resume else list(range(cfg.recordings))
            jobs = [(cfg, i, str(out)) for i in todo]
            res = []
            with tqdm(total=len(jobs), desc="recordings", unit="rec") as bar:
                if a.workers <= 1:
                    for j in jobs:
                        res.append(_work(j))
                        bar.update()
                else:
                    with ProcessPoolExecutor(a.workers) as ex:
                        for r in ex.map(_work, jobs, chunksize=1):
                            res.append(r)
                            bar.update()
    except OutputError as e:
        raise SystemExit(f"--out: {e}") from None
    kept = cfg.recordings - len(todo)
    print(
        f"wrote {len(res)} recordings, {sum(n for _, n in res)} frames to {out}"
        + (f" ({kept} kept)" if kept else "")
    )
    return 0


if __name__ == "__main__":
    import sys

    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

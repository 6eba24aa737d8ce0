"""The evaluation protocol, ``evaluate_run``: exact episodes per object, over seeds, per split and policy.

The entry point of the package: it rebuilds the checkpoint's policy (``TrainingAssembly``), splits each
split's objects into groups that fit ``EvalConfig.num_envs`` worlds, runs one rollout per (policy, split,
seed, group) (``rollout``), keeps each finished one (``Partial``), aggregates them (``aggregate``) and writes
``eval_<tag>.json`` atomically.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import torch

from dexmani_warp.atomic import atomic_write_json
from dexmani_warp.registry import task_spec

from .aggregate import aggregate, jsonable
from .assembly import TrainingAssembly
from .config import FORMAT, EvalConfig
from .landscape import LandscapeProbe, has_landscape
from .partial import Partial, fingerprint
from .provenance import provenance
from .rollout import object_groups, rollout, world_count


def resolve_checkpoint(path: str | os.PathLike) -> tuple[Path, Path]:
    """(checkpoint file, run folder) for a run folder or a checkpoint path."""
    p = Path(path)
    ckpt = p / "checkpoint.pt" if p.is_dir() else p
    if not ckpt.is_file():
        raise SystemExit(f"{path}: no checkpoint (expected a run folder with checkpoint.pt, or a .pt file)")
    return ckpt, ckpt.parent


def _split_objects(task: str, split: str, root: str, only: tuple[str, ...]) -> list[str]:
    from dexmani_warp.objects.loader import load_manifest

    names = [e.name for e in load_manifest(task_spec(task).objects, split, root or None)]
    return [n for n in names if n in only] if only else names


def evaluate_run(
    run_dir_or_ckpt: str | os.PathLike, cfg: EvalConfig | None = None, command: list[str] | None = None
) -> dict:
    """Evaluate the checkpoint of a train/run.py run by the protocol of ``cfg``; writes and returns the JSON.

    Returns the dict written to ``eval_<tag>.json``: ``run`` (what was evaluated), ``settings``,
    ``provenance``, ``results[policy][split]`` (mean ± std over seeds of every metric, overall and
    ``per_object``, with the counts of episodes not counted) and ``landscape`` (or None).
    """
    from tqdm import tqdm

    from dexmani_warp.tasks import make_env, task_cfg

    cfg = cfg or EvalConfig()
    torch.set_num_threads(min(torch.get_num_threads(), 4))
    ckpt, run_dir = resolve_checkpoint(run_dir_or_ckpt)
    tag = cfg.resolved_tag
    out = Path(cfg.out) if cfg.out else run_dir / f"eval_{tag}.json"
    check_out(out, cfg.overwrite)  # before the checkpoint is read or an env built
    device = cfg.device or ("cuda" if torch.cuda.is_available() else "cpu")
    asm = TrainingAssembly(ckpt, device, cfg.prior)
    env_kw = asm.env_overrides()
    if cfg.episode_length:
        env_kw["episode_length"] = cfg.episode_length
    episode_length = task_cfg(asm.task, **{k: v for k, v in env_kw.items() if k != "sim"}).episode_length
    objects = {}
    for split in cfg.splits:
        objects[split] = _split_objects(asm.task, split, env_kw["objects_root"], cfg.objects)
        if not objects[split]:
            raise SystemExit(f"--objects {','.join(cfg.objects)}: none of them in {asm.task}/{split}")
    num_envs = cfg.num_envs or (4096 if device.startswith("cuda") else 4)
    E = cfg.episodes_per_object
    groups = {s: object_groups(objects[s], num_envs) for s in cfg.splits}
    modes = ["mean", "sample"] if cfg.policy == "both" else [cfg.policy]
    seeds = [cfg.seed_base + i for i in range(cfg.seeds)]
    worlds = {(s, gi): world_count(E, len(g), num_envs) for s in cfg.splits for gi, g in enumerate(groups[s])}
    total = (
        len(seeds)
        * len(modes)
        * episode_length
        * sum(-(-E // (worlds[(s, gi)] // len(g))) for s in cfg.splits for gi, g in enumerate(groups[s]))
    )  # control steps at most: the largest world quota x the episode length, per env
    pieces = [(worlds[(s, gi)], len(g)) for s in cfg.splits for gi, g in enumerate(groups[s])]
    # env-steps at most (every world of every env stepped to its largest quota)
    env_steps = len(seeds) * len(modes) * episode_length * sum(w * -(-E // (w // k)) for w, k in pieces)
    partial = Partial(out, fingerprint(cfg, ckpt, device, num_envs, episode_length), cfg.overwrite)
    if device == "cpu":
        hours = env_steps / CPU_ENV_STEPS_PER_S / 3600
        if hours > 0.25:
            print(
                f"[evaluate] NOTE: {E} episodes per object x {len(seeds)} seed(s) x {len(modes)} policy(ies) "
                f"on the CPU: up to {env_steps:,} env-steps, about {hours:.1f} h at ~{CPU_ENV_STEPS_PER_S} "
                f"env-steps/s; each finished rollout is kept in {partial.path} (the same command continues "
                "there); for a quick look: --episodes-per-object 2 --seeds 1"
            )
    bar = tqdm(total=total, desc=f"eval {run_dir.name}", unit="step", disable=not cfg.progress)
    results: dict = {}
    counts: dict = {}
    landscape = partial.landscape
    for mode in modes:
        results[mode] = {}
        for split in cfg.splits:
            per_seed: list[list[dict]] = []
            for seed in seeds:
                eps: list[dict] = []
                for gi, group in enumerate(groups[split]):
                    env_seed = seed + 7919 * gi
                    key = f"{mode}/{split}/{seed}/{gi}"
                    if key in partial.pieces:  # finished by an earlier, interrupted run of these settings
                        eps += partial.pieces[key]["episodes"]
                        counts[key] = partial.pieces[key]["counts"]
                        continue
                    bar.set_postfix_str(f"{mode} {split} seed {seed} objects {gi + 1}/{len(groups[split])}")
                    env = make_env(
                        asm.task, asm.hand, worlds[(split, gi)], device, split=split, objects=tuple(group),
                        seed=env_seed, **env_kw,
                    )  # fmt: skip
                    step_env = asm.wrap(env)
                    torch.manual_seed(env_seed)  # sampled actions
                    if asm.guidance is not None:  # the guidance's candidate noise
                        asm.guidance.generator = torch.Generator(device=device).manual_seed(env_seed)
                    # the landscape: in the first policy's rollouts, until a state with guidance turns up
                    if landscape is None and cfg.landscape and mode == modes[0] and has_landscape(asm):
                        meta = {"split": split, "seed": seed, "policy": mode}
                        meta.update(
                            objects=list(env.scene.object_names), world_object=env.world_object.tolist()
                        )
                        probe = LandscapeProbe(
                            asm.guidance,
                            asm.runner_cfg["actor"],
                            cfg.landscape_candidates,
                            cfg.landscape_grid,
                            env_seed,
                            meta,
                        )
                    else:
                        probe = None
                    ep, cnt = rollout(
                        env, step_env, asm.act(mode), E, quality=cfg.quality, probe=probe, bar=bar
                    )
                    if probe is not None:
                        landscape = probe.result
                    eps += ep
                    counts[key] = cnt
                    partial.add(key, ep, cnt, landscape)
                    del env, step_env
                per_seed.append(eps)
            results[mode][split] = aggregate(per_seed, objects[split])
            results[mode][split]["not_counted"] = {
                k: sum(c[k] for key, c in counts.items() if key.startswith(f"{mode}/{split}/"))
                for k in ("finished_past_quota", "in_progress_at_end")
            }
    bar.close()
    settings = dataclasses.asdict(cfg)
    settings.pop("overwrite")
    settings.update(
        tag=tag,
        device=device,
        num_envs=num_envs,
        episode_length=episode_length,
        control_hz=_control_hz(env_kw),
        seed_values=seeds,
        env_seed="seed + 7919 * object group",
        objects=objects,
        object_groups=groups,
        env_overrides={
            k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v) for k, v in env_kw.items()
        },
        rollouts=counts,
    )
    report = {
        "format": FORMAT,
        "run": asm.describe(),
        "settings": settings,
        "provenance": provenance(device, command),
        "results": results,
        "landscape": landscape,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out, jsonable(report), indent=1)
    partial.remove()
    report["path"] = str(out)
    return report


#: env-steps per second assumed for the CPU estimate: Rotate Object, 38 worlds, 0.35 s per control step on a
#: 2-core VM shared with training runs (2026-12-22); the estimate only says whether to expect minutes or days
CPU_ENV_STEPS_PER_S = 100


def check_out(out: Path, overwrite: bool) -> None:
    """The JSON path can be written and holds no earlier evaluation (unless ``overwrite``); SystemExit."""
    from dexmani_warp.runs import OutputError, check_writable

    if out.is_dir():
        raise SystemExit(f"[evaluate] --out {out}: is a folder, not a JSON file")
    if out.exists() and not overwrite:
        raise SystemExit(
            f"[evaluate] {out}: exists (an earlier evaluation); pass --overwrite to replace it, or --tag / "
            "--out for another file"
        )
    try:
        check_writable(out.parent)
    except OutputError as err:
        raise SystemExit(f"[evaluate] {err}") from None


def _control_hz(env_kw: dict) -> float:
    from dexmani_warp.tasks.cfg import SimCfg

    return float(env_kw.get("sim", SimCfg()).control_hz)

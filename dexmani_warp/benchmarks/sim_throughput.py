"""Simulation throughput of the task environments (``bench/sim_throughput.py``): one row per (hand, task, N,
SimCfg overrides) from ``measure``, timed over full ``env.step`` calls and over the physics graph alone."""

from __future__ import annotations

import time
from dataclasses import asdict

import torch


def measure(
    task: str, hand: str, n: int, device: str, steps: int, warmup: int, sim: tuple = (),
    protocol: str = "default", random_episode_length: bool = False,
) -> dict:  # fmt: skip
    """Build one env and time ``steps`` control steps after ``warmup`` (graph capture happens in warm-up).

    ``sim``: ``SimCfg`` overrides as ``field=value`` strings (``dt=1/120``). ``protocol``: the task protocol
    (``tasks.cfg.PROTOCOLS``: its reset noise and per-episode object dynamics). ``random_episode_length``:
    start the worlds at random points of their episodes, as ``train/run.py`` does (rsl_rl's
    ``init_at_random_ep_len``), so that about N / episode_length worlds reset in every timed step.
    """
    import warp as wp

    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import task_overrides

    kw = task_overrides([f"sim.{s}" for s in sim], protocol)  # the protocol's settings, then these
    t0 = time.perf_counter()
    env = make_env(task, hand, n, device, **kw)
    build = time.perf_counter() - t0
    if random_episode_length:
        env.episode_length_buf.copy_(
            torch.randint_like(env.episode_length_buf, high=int(env.max_episode_length))
        )
    gen = torch.Generator(device=device).manual_seed(0)
    acts = [torch.rand(n, env.num_actions, generator=gen, device=device) * 2 - 1 for _ in range(8)]
    for k in range(warmup):
        env.step(acts[k % 8])
    warm = env.pop_episode_stats()
    wp.synchronize()
    t = time.perf_counter()
    for k in range(steps):
        env.step(acts[k % 8])
    wp.synchronize()
    full = time.perf_counter() - t
    t = time.perf_counter()
    for k in range(steps):  # same moving targets as above: settled fingers would be cheaper to simulate
        env.simulate(acts[k % 8])
    wp.synchronize()
    phys = time.perf_counter() - t
    stats = env.pop_episode_stats()
    phys_overflow = int(env.take_row_overflow().sum())  # worlds, over the physics-only loop
    sub = env.cfg.sim.substeps
    return {
        "hand": hand,
        "task": task,
        "num_envs": n,
        "dt": env.cfg.sim.dt,
        "substeps": sub,
        "control_steps_per_s": n * steps / full,
        "physics_only_control_steps_per_s": n * steps / phys,
        "physics_env_steps_per_s": n * steps * sub / phys,
        "ms_per_control_step": 1e3 * full / steps,
        "build_s": build,
        "exploded": int(stats["exploded"]),
        # (world, control step) pairs of the warm-up and timed steps, + worlds of the physics-only loop
        "row_overflow": int(warm["row_overflow"] + stats["row_overflow"]) + phys_overflow,
        "rows_peak": int(max(warm["rows_peak"], stats["rows_peak"])),  # most rows of a world at a step's end
        # most contacts per world of one collision pass (pooled) and control steps past the contact buffer
        "contacts_peak": max(warm["contacts_peak"], stats["contacts_peak"]),
        "contact_overflow": int(warm["contact_overflow"] + stats["contact_overflow"]),
        "sim": list(sim),
        "sim_resolved": asdict(env.cfg.sim),  # the SimCfg the env ran with (the protocol's included)
        "protocol": protocol,
        "random_episode_length": random_episode_length,
    }


def settings_label(sim: tuple, protocol: str = "default", random_episode_length: bool = False) -> str:
    """The settings column: the SimCfg overrides, the protocol and the staggered start when not default."""
    parts = list(sim)
    if protocol != "default":
        parts.append(f"protocol={protocol}")
    if random_episode_length:
        parts.append("random episode length")
    return " ".join(parts) or "defaults"


def combos(hands: list[str], tasks: list[str]) -> list[tuple[str, str]]:
    """(hand, task) pairs: every hand on cap, then LEAP on every other task."""
    return [(h, "cap") for h in hands] + [("leap", t) for t in tasks if t != "cap" or "leap" not in hands]


def figure_row(row: dict) -> dict:
    """A ``measure`` row as a figure row of the record (the device is the record's, not the row's)."""
    return {k: v for k, v in row.items() if k != "device"}

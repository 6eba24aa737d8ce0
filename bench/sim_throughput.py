"""Simulation throughput of the task environments (tactile and m_t on, random actions, full VecEnv step).

    python bench/sim_throughput.py               # GPU: every hand on cap + every task on LEAP, N = 1k/4k/8k
    python bench/sim_throughput.py --quick              # CPU smoke: N = 2, LEAP, cap
    python bench/sim_throughput.py --hands leap --tasks cap rotate --sizes 8192 --out bench.json
    python bench/sim_throughput.py --hands allegro shadow --tasks --sizes 8192   # hands on cap only
    python bench/sim_throughput.py --hands leap --tasks --sizes 8192 --sim dt=1/120 njmax=64
    python bench/sim_throughput.py --hands leap --tasks --sizes 8192 --variants "" tolerance=1e-6 \
        iterations=5,collide_every=2        # one row per SimCfg override set, all in one process
    python bench/sim_throughput.py --hands leap --tasks --sizes 8192 --protocol paper --random-episode-length

Prints the device, the configuration and, per (hand, task, N): control env-steps/s of ``env.step`` (physics,
sensing, obs, reward, masked resets), control env-steps/s of the physics graph alone (new targets every step
too, as in ``env.step``), physics env-steps/s,
build seconds, ``row overflow`` (the (world, control step) pairs of the warm-up and timed steps whose
constraint rows overflowed ``njmax``, plus the worlds that overflowed in the physics-only loop), ``rows
peak`` (the most constraint rows of one world at the end of an env.step), ``contacts peak`` (the most
contacts per world, pooled, of one collision pass in an env.step: compare with ``nconmax``) and the
settings. ``--protocol`` builds the envs under a task protocol (``paper``: its reset noise and per-episode
object dynamics, written into the model at every reset); ``--random-episode-length`` starts the worlds at
random points of their episodes as training does, so that the timed steps hold about N / episode length
resets each. ``--out`` appends the rows to a JSON list (atomic write), with ``exploded`` and
``contact_overflow`` (control steps in which a pass found more contacts than the buffer holds).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from dataclasses import asdict

import torch

from dexmani_warp.atomic import atomic_write_json
from dexmani_warp.cli import add_device, run_main
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names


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

    kw = task_overrides((), protocol, sim=list(sim))  # the protocol's sim.* settings, then --sim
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


def settings_label(sim: tuple, a) -> str:
    """The settings column: the SimCfg overrides, the protocol and the staggered start when not default."""
    parts = list(sim)
    if a.protocol != "default":
        parts.append(f"protocol={a.protocol}")
    if a.random_episode_length:
        parts.append("random episode length")
    return " ".join(parts) or "defaults"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="tiny CPU run (N=2, LEAP, cap, few steps)")
    p.add_argument(
        "--hands",
        nargs="*",
        default=None,
        help="hands on Unscrew Cap (default: all four; empty: none)",
    )
    p.add_argument(
        "--tasks",
        nargs="*",
        default=None,
        help="tasks on LEAP (default: cap rotate faucet; empty: none)",
    )
    p.add_argument("--sizes", nargs="+", type=int, default=None, help="N (default 1024 4096 8192)")
    p.add_argument("--steps", type=int, default=None, help="timed control steps (default 50; quick 3)")
    add_device(p)
    p.add_argument(
        "--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides (dt=1/120 ...)"
    )
    p.add_argument(
        "--variants",
        nargs="*",
        default=[""],
        metavar="F=V[,F=V]",
        help="override sets, one row each on top of --sim ('' = --sim alone), built in turn by one process",
    )
    p.add_argument(
        "--protocol", default="default", help="task protocol (tasks/cfg.py PROTOCOLS: default | paper)"
    )
    p.add_argument(
        "--random-episode-length",
        action="store_true",
        help="start the worlds at random points of their episodes (as training does): resets in every step",
    )
    p.add_argument("--out", default=None, help="append the rows to this JSON file")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    import warp as wp

    wp.config.quiet = True
    device = a.device or ("cuda" if torch.cuda.is_available() else "cpu")
    if a.quick:
        hands, tasks, sizes, steps, warm = (
            a.hands or ["leap"],
            a.tasks or ["cap"],
            a.sizes or [2],
            a.steps or 3,
            2,
        )
    else:
        hands = a.hands if a.hands is not None else list(BUILTIN)
        tasks = a.tasks if a.tasks is not None else list(task_names())
        sizes, steps, warm = a.sizes or [1024, 4096, 8192], a.steps or 50, 5
    name = torch.cuda.get_device_name(device) if device.startswith("cuda") else "CPU (Warp cpu device)"
    print(f"device: {name} | steps={steps} warmup={warm} | tactile + m_t on | random actions | sim {a.sim}")
    combos = [(h, "cap") for h in hands] + [("leap", t) for t in tasks if t != "cap" or "leap" not in hands]
    print(
        "| hand | task | N | control env-steps/s | physics-only control/s | physics env-steps/s "
        "| ms/step | build s | row overflow | rows peak | contacts peak | settings |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for hand, task in combos:
        for n in sizes:
            for variant in a.variants:
                sim = tuple(a.sim) + tuple(v for v in variant.split(",") if v)
                r = measure(task, hand, n, device, steps, warm, sim, a.protocol, a.random_episode_length)
                gc.collect()  # the previous env's Warp arrays go back to the pool before the next build
                rows.append({**r, "device": name})
                print(
                    f"| {hand} | {task} | {n} | {r['control_steps_per_s']:,.0f} | "
                    f"{r['physics_only_control_steps_per_s']:,.0f} | {r['physics_env_steps_per_s']:,.0f} | "
                    f"{r['ms_per_control_step']:.2f} | {r['build_s']:.1f} | {r['row_overflow']} | "
                    f"{r['rows_peak']} | {r['contacts_peak']:.2f} | {settings_label(sim, a)} |",
                    flush=True,
                )
                if a.out:  # after every row: a run cut short keeps what it measured
                    old = json.load(open(a.out)) if os.path.exists(a.out) else []
                    atomic_write_json(a.out, old + [rows[-1]], indent=1)


if __name__ == "__main__":
    sys.exit(run_main(main))

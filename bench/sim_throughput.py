"""Simulation throughput of the task environments (tactile and m_t on, random actions, full VecEnv step).

    python bench/sim_throughput.py               # GPU: every hand on cap + every task on LEAP, N = 1k/4k/8k
    python bench/sim_throughput.py --quick              # CPU smoke: N = 2, LEAP, cap
    python bench/sim_throughput.py --hands leap --tasks cap rotate --sizes 8192 --out bench.json
    python bench/sim_throughput.py --hands allegro shadow --tasks --sizes 8192   # hands on cap only
    python bench/sim_throughput.py --hands leap --tasks --sizes 8192 --env sim.dt=1/120 sim.njmax=64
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

import torch

from dexmani_warp.atomic import atomic_write_json
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.benchmarks.sim_throughput import combos, figure_row, measure, settings_label
from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, add_out, run_main, sim_fields
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names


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
    add_env_overrides(p, SIM_PATHS, "sim.dt=1/120 sim.njmax=64")
    p.add_argument(
        "--variants",
        nargs="*",
        default=[""],
        metavar="F=V[,F=V]",
        help="SimCfg override sets, one row each on top of --env ('' = --env alone), built in turn by one "
        "process",
    )
    p.add_argument(
        "--protocol", default="default", help="task protocol (tasks/cfg.py PROTOCOLS: default | paper)"
    )
    p.add_argument(
        "--random-episode-length",
        action="store_true",
        help="start the worlds at random points of their episodes (as training does): resets in every step",
    )
    add_out(p, "append the rows to this JSON file")
    p.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    a = p.parse_args(argv)
    a.sim = sim_fields(a.env)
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
    print(
        "| hand | task | N | control env-steps/s | physics-only control/s | physics env-steps/s "
        "| ms/step | build s | row overflow | rows peak | contacts peak | settings |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []

    def label(sim: tuple) -> str:
        return settings_label(sim, a.protocol, a.random_episode_length)

    for hand, task in combos(hands, tasks):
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
                    f"{r['rows_peak']} | {r['contacts_peak']:.2f} | {label(sim)} |",
                    flush=True,
                )
                if a.out:  # after every row: a run cut short keeps what it measured
                    old = json.load(open(a.out)) if os.path.exists(a.out) else []
                    atomic_write_json(a.out, old + [rows[-1]], indent=1)
    if a.result:
        n = ", ".join(map(str, sizes))
        topic = f"simulation throughput at {n} worlds, {label(tuple(a.sim))}"
        cmd = [command_line("bench/sim_throughput.py", argv)]
        figures = [figure_row(r) for r in rows]
        write_result(a.result, "sim_throughput", topic, figures, device, cmd, {"sim": a.sim} if a.sim else {})


if __name__ == "__main__":
    sys.exit(run_main(main))

"""Peak contacts and constraint rows per world, for sizing ``SimCfg.nconmax`` / ``njmax`` from measured peaks
rather than guesses.

    python bench/contact_peaks.py --device cpu --num-envs 64 --steps 30          # every hand and task
    python bench/contact_peaks.py --hands leap --tasks cap --num-envs 8192 --steps 50   # one pair on the GPU

Each hand x task runs ``--num-envs`` worlds for ``--steps`` control steps under one of three action streams:
uniform random joint targets, new every step (``violent``: fingers slam into the object), low-pass filtered
random targets (``smooth``, bench/dt_accuracy.py's) or N(0, 0.8) clipped to [-1, 1], new every step (``ppo0``:
PPO's first policy, init std 0.8; the most rows this bench has seen). After every control
step it reads each world's Newton contacts (what the solver is handed) and MuJoCo-Warp's constraint rows
(``nefc``), and reports their mean, 99th percentile and maximum over worlds and steps against the buffers.
A world that fills a buffer loses contacts or rows (MuJoCo-Warp warns), so the maxima should sit well below
them; the last column counts the (world, step) pairs past ``njmax``. PPO itself found more rows than any
stream here (docs/tasks.md, "Why these settings"): a policy that grips is not random.
"""

from __future__ import annotations

import argparse
import sys

import torch

from dexmani_warp.benchmarks.contact_peaks import measure
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, add_num_envs, run_main, sim_fields
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", nargs="+", default=list(BUILTIN), choices=tuple(BUILTIN))
    p.add_argument("--tasks", nargs="+", default=list(task_names()), choices=task_names())
    add_num_envs(p, 64, aliases=("--envs",))
    p.add_argument("--steps", type=int, default=30, help="control steps per hand x task")
    p.add_argument("--actions", choices=("violent", "smooth", "ppo0"), default="violent")
    add_device(p, resolve=True)
    add_env_overrides(p, SIM_PATHS, "sim.njmax=150")
    p.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    a = p.parse_args(argv)
    a.sim = sim_fields(a.env)
    torch.set_num_threads(1)
    from dexmani_warp import results as R

    sim = R.sim_resolved(a.sim)
    name = torch.cuda.get_device_name(a.device) if a.device.startswith("cuda") else "CPU"
    n, steps = a.num_envs, a.steps
    print(f"device: {name} | {n} worlds x {steps} control steps, {a.actions} actions | SimCfg {a.sim}")
    print(
        f"| hand | task | contacts mean | p99 | max (nconmax {sim['nconmax']}) | rows mean | p99 | "
        f"max (njmax {sim['njmax']}) | over njmax |\n|---|---|---|---|---|---|---|---|---|"
    )
    rows = []
    for hand in a.hands:
        for task in a.tasks:
            r = measure(task, hand, a.num_envs, a.steps, a.actions, a.device, a.sim)
            rows.append(r)
            print(
                f"| {hand} | {task} | {r['contacts_mean']:.1f} | {r['contacts_p99']} | {r['contacts_max']} | "
                f"{r['rows_mean']:.1f} | {r['rows_p99']} | {r['rows_max']} | {r['over_njmax']} |",
                flush=True,
            )
    if a.result:
        topic = f"contacts and constraint rows per world, {a.actions} actions"
        cmd = [command_line("bench/contact_peaks.py", argv)]
        write_result(a.result, "contact_peaks", topic, rows, a.device, cmd, {"sim": a.sim} if a.sim else {})


if __name__ == "__main__":
    sys.exit(run_main(main))

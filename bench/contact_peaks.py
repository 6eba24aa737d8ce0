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

import numpy as np
import torch

from dexmani_warp.cli import add_device, add_num_envs, run_main
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names


def world_contacts(env) -> np.ndarray:
    """[N] Newton rigid contacts per world (last collision pass) (a table contact counts for its world)."""
    n = int(env._contacts.rigid_contact_count.numpy()[0])
    sw = env.model.shape_world.numpy()
    s0 = env._contacts.rigid_contact_shape0.numpy()[:n]
    s1 = env._contacts.rigid_contact_shape1.numpy()[:n]
    w = np.maximum(sw[s0], sw[s1])
    return np.bincount(w[w >= 0], minlength=env.num_envs)


def peaks(task: str, hand: str, n: int, steps: int, actions: str, device: str, sim) -> dict:
    """{"contacts": [steps * n], "rows": [steps * n]} per world and control step."""
    from dexmani_warp.tasks import make_env

    env = make_env(task, hand, n, device, sim=sim, seed=0)
    gen = torch.Generator(device=device).manual_seed(0)
    a = torch.zeros(n, env.num_actions, device=device)
    contacts, rows = [], []
    for _ in range(steps):
        noise = torch.rand(n, env.num_actions, generator=gen, device=device) * 2 - 1
        if actions == "ppo0":
            a = (0.8 * torch.randn(n, env.num_actions, generator=gen, device=device)).clamp(-1, 1)
        else:
            a = noise if actions == "violent" else (0.8 * a + 0.35 * noise).clamp(-1, 1)
        env.step(a)
        contacts.append(world_contacts(env))
        rows.append(env.solver.mjw_data.nefc.numpy().copy())
    return {"contacts": np.concatenate(contacts), "rows": np.concatenate(rows)}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", nargs="+", default=list(BUILTIN), choices=tuple(BUILTIN))
    p.add_argument("--tasks", nargs="+", default=list(task_names()), choices=task_names())
    add_num_envs(p, 64, aliases=("--envs",))
    p.add_argument("--steps", type=int, default=30, help="control steps per hand x task")
    p.add_argument("--actions", choices=("violent", "smooth", "ppo0"), default="violent")
    add_device(p, resolve=True)
    p.add_argument("--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    sim = sim_cfg_from_strings(a.sim)
    name = torch.cuda.get_device_name(a.device) if a.device.startswith("cuda") else "CPU"
    n, steps = a.num_envs, a.steps
    print(f"device: {name} | {n} worlds x {steps} control steps, {a.actions} actions | SimCfg {a.sim}")
    print(
        f"| hand | task | contacts mean | p99 | max (nconmax {sim.nconmax}) | rows mean | p99 | "
        f"max (njmax {sim.njmax}) | over njmax |\n|---|---|---|---|---|---|---|---|---|"
    )
    for hand in a.hands:
        for task in a.tasks:
            r = peaks(task, hand, a.num_envs, a.steps, a.actions, a.device, sim)
            c, j = r["contacts"], r["rows"]
            print(
                f"| {hand} | {task} | {c.mean():.1f} | {np.percentile(c, 99):.0f} | {c.max()} | "
                f"{j.mean():.1f} | {np.percentile(j, 99):.0f} | {j.max()} | {int((j > sim.njmax).sum())} |",
                flush=True,
            )


if __name__ == "__main__":
    sys.exit(run_main(main))

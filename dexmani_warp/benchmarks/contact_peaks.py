"""Peak contacts and constraint rows per world under random or PPO-like actions (``bench/contact_peaks.py``).

``measure`` runs one hand x task and returns its row: Newton contacts per world (what the solver is handed)
and MuJoCo-Warp's constraint rows (``nefc``) after every control step, their mean, 99th percentile and
maximum over worlds and steps, and the (world, step) pairs past ``njmax``.
"""

from __future__ import annotations

import numpy as np
import torch

from dexmani_warp import results as R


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


def measure(task: str, hand: str, n: int, steps: int, actions: str, device: str, sim: list[str]) -> dict:
    """One row of the contact-peaks figures (``sim``: SimCfg overrides as ``field=value`` strings)."""
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    cfg = sim_cfg_from_strings(sim)
    r = peaks(task, hand, n, steps, actions, device, cfg)
    c, j = r["contacts"], r["rows"]
    # the figures at the precision of the printed table
    return {
        "hand": hand,
        "task": task,
        "contacts_mean": float(f"{c.mean():.1f}"),
        "contacts_p99": int(f"{np.percentile(c, 99):.0f}"),
        "contacts_max": int(c.max()),
        "rows_mean": float(f"{j.mean():.1f}"),
        "rows_p99": int(f"{np.percentile(j, 99):.0f}"),
        "rows_max": int(j.max()),
        "over_njmax": int((j > cfg.njmax).sum()),
        "sim": list(sim),
        "sim_resolved": R.sim_resolved(sim),
    }

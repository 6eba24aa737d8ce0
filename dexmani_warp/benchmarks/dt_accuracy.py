"""Accuracy of the physics step dt (and of other SimCfg settings) against a finer reference
(``bench/dt_accuracy.py``): ``compare`` runs every setting from the same initial state under the same
actions and returns one row per setting, the reference last."""

from __future__ import annotations

import dataclasses
import time

import torch

from dexmani_warp import results as R

# figure key -> (table header, format): the figures keep the printed precision
FIELDS = {
    "angle_err_median_rad": ("median |Δθ| end [rad]", ".4f"),
    "angle_err_p90_rad": ("p90 |Δθ| end [rad]", ".4f"),
    "force_rms_err_n": ("force RMS err [N]", ".4f"),
    "ref_force_rms_n": ("ref force RMS [N]", ".4f"),
    "contact_agreement": ("contact agreement", ".3f"),
    "control_steps_per_s": ("control env-steps/s", ",.0f"),
    "exploded": ("exploded", "d"),
    "force_rms_n": ("force RMS [N]", ".2f"),
    "max_force_n": ("max force [N]", ".1f"),
}


def rollout(task: str, hand: str, n: int, device: str, sim, actions: torch.Tensor) -> dict:
    """Angles [T, N], normal forces [T, N, 5] and wall seconds for one ``SimCfg``."""
    import warp as wp

    from dexmani_warp.tasks import ObsCfg, make_env

    env = make_env(
        task,
        hand,
        n,
        device,
        sim=sim,
        obs=ObsCfg(enable_noise=False),
        episode_length=actions.shape[0] + 10,
        seed=0,
    )
    theta, force = [], []
    t0 = None
    for k, a in enumerate(actions):
        if k == 2:
            wp.synchronize()
            t0 = time.perf_counter()
        env.step(a)
        theta.append(env.theta.clone())
        force.append(env.forces.normal.clone())
    wp.synchronize()
    rate = n * (len(actions) - 2) / (time.perf_counter() - t0)
    return {
        "theta": torch.stack(theta),
        "force": torch.stack(force),
        "rate": rate,
        "exploded": env.pop_episode_stats()["exploded"],
    }


def smooth_actions(hand: str, steps: int, n: int, device: str) -> torch.Tensor:
    """[steps, n, D] low-pass filtered random targets (seed 0): fingers sweep into and around the object."""
    from dexmani_warp.hands import load_hand

    gen = torch.Generator().manual_seed(0)
    d = load_hand(hand).num_dofs
    raw = torch.randn(steps, n, d, generator=gen)
    actions = torch.zeros_like(raw)
    for k in range(steps):
        actions[k] = 0.8 * actions[k - 1] + 0.35 * raw[k] if k else 0.35 * raw[k]
    return actions.clamp(-1, 1).to(device)


def reference_cfg(ref_hz: float, base: list[str]):
    """The reference SimCfg: collides on every substep, keeps the 10-iteration solver cap of every earlier
    check and Newton's exact box-hull depth certificate (the default cap of 5 and box hulls are speed
    settings; ``base``, the --ref-sim overrides, overrides them)."""
    return at_rate(ref_hz, base, ("collide_every=1", "iterations=10", "box_hulls=false"))


def at_rate(hz: float, base: list[str], extra: tuple = ()):
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    return sim_cfg_from_strings([*extra, *base, f"dt={1.0 / hz!r}"])


def compare(task: str, hand: str, n: int, steps: int, dts: list[float], ref: float, variants: list[str],
            base: list[str], device: str, on_reference=None, on_row=None) -> dict:  # fmt: skip
    """{"reference": the reference's SimCfg (dict), "rows": one per --dts rate and --variants set, then the
    reference against itself}; ``on_reference(cfg)`` and ``on_row(row)`` are called as they are known."""
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    actions = smooth_actions(hand, steps, n, device)
    ref_cfg = reference_cfg(ref, base)
    if on_reference:
        on_reference(ref_cfg)
    r_ref = rollout(task, hand, n, device, ref_cfg, actions)
    f_ref = r_ref["force"]
    settings = [(f"1/{hz:g}", at_rate(hz, base), [*base, f"dt=1/{hz:g}"]) for hz in dts]
    settings += [(v, sim_cfg_from_strings(v.split(",")), v.split(",")) for v in variants]
    rows = []
    for label, sim, strings in [*settings, (f"1/{ref:g} (reference)", None, None)]:
        r = r_ref if sim is None else rollout(task, hand, n, device, sim, actions)
        err = (r["theta"][-1] - r_ref["theta"][-1]).abs()
        values = {
            "angle_err_median_rad": err.median(),
            "angle_err_p90_rad": err.quantile(0.9),
            "force_rms_err_n": ((r["force"] - f_ref) ** 2).mean().sqrt(),
            "ref_force_rms_n": (f_ref**2).mean().sqrt(),
            "contact_agreement": ((r["force"] > 0.01) == (f_ref > 0.01)).float().mean(),
            "control_steps_per_s": r["rate"],
            "exploded": int(r["exploded"]),
            "force_rms_n": (r["force"] ** 2).mean().sqrt(),
            "max_force_n": r["force"].max(),
        }
        row = {"hand": hand, "task": task, "num_envs": n, "steps": steps, "label": label, "sim": strings}
        row["reference"] = sim is None
        for key, (_, fmt) in FIELDS.items():
            text = format(float(values[key]) if fmt != "d" else values[key], fmt).replace(",", "")
            row[key] = int(text) if fmt in ("d", ",.0f") else float(text)
        rows.append(row)
        if on_row:
            on_row(row)
    return {"reference": dataclasses.asdict(ref_cfg), "rows": rows}


def figures(res: dict) -> list[dict]:
    """The figure rows of ``compare``'s result: the settings against the reference (not the reference)."""
    out = []
    for row in res["rows"]:
        if row["reference"]:
            continue
        row = {k: v for k, v in row.items() if k != "reference"}
        extra = {"sim_resolved": R.sim_resolved(row["sim"]), "reference_resolved": res["reference"]}
        out.append({**{k: row[k] for k in ("hand", "task", "num_envs", "steps", "label", "sim")}, **extra,
                    **{k: row[k] for k in FIELDS}})  # fmt: skip
    return out

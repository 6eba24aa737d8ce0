"""Accuracy of the physics step dt (and of other SimCfg settings) against a finer reference, on the task env.

    python bench/dt_accuracy.py --quick                 # CPU: N = 4, 30 control steps, LEAP cap
    python bench/dt_accuracy.py --num-envs 256 --steps 100 --dts 120 240 480 --ref 960
    python bench/dt_accuracy.py --dts 240 --variants contact_gap=0.01 contact_gap=0.01,iterations=20

Every dt runs the same worlds from the same initial state under the same smooth random action sequence
(20 Hz targets, low-pass filtered), with observation and tactile noise off. Against the reference dt it
reports the cap angle error (median and 90th percentile |θ - θ_ref| over worlds at the end), the fingertip
normal-force error (RMS over time, worlds and fingers, and the reference's RMS force for scale), the
agreement of the binary contacts (0.01 N), the control rate on this device, and the row's own force RMS and
largest fingertip force (spikes show there). Each ``--variants`` entry
(comma-separated ``SimCfg`` overrides, default dt unless it sets one) is one more row against the same
reference. The reference collides on every substep with a solver cap of 10 iterations and the hand's boxes
as Newton boxes (its exact box-hull depth certificate); ``--ref-sim`` sets
its (and the dt rows') other settings, for the dt check of another contact model against itself
(``--ref-sim cone=pyramidal,impratio=1,njmax=300``: the pyramidal friction cone, docs/tasks.md).
"""

from __future__ import annotations

import argparse
import sys
import time

import torch

from dexmani_warp.cli import add_device, add_num_envs, run_main
from dexmani_warp.registry import task_names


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


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="cap", choices=task_names())
    p.add_argument("--hand", default="leap")
    add_num_envs(p, 64)
    p.add_argument("--steps", type=int, default=100, help="control steps (20 Hz)")
    p.add_argument("--dts", type=float, nargs="+", default=[120, 240, 480], help="physics rates [Hz] to test")
    p.add_argument("--ref", type=float, default=960, help="reference physics rate [Hz]")
    p.add_argument("--variants", nargs="*", default=[], metavar="F=V[,F=V]", help="SimCfg override sets")
    p.add_argument(
        "--ref-sim",
        default="",
        metavar="F=V[,F=V]",
        help="SimCfg overrides of the reference and of the --dts rows (e.g. cone=pyramidal,impratio=1): "
        "the dt check of another contact model against itself",
    )
    p.add_argument("--quick", action="store_true", help="N=4, 30 steps, dts 120 240 vs 480 (CPU)")
    add_device(p)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    if a.quick:
        a.num_envs, a.steps, a.dts, a.ref = 4, 30, [120, 240], 480
    device = a.device or ("cuda" if torch.cuda.is_available() else "cpu")
    from dexmani_warp.hands import load_hand

    gen = torch.Generator().manual_seed(0)

    d = load_hand(a.hand).num_dofs
    raw = torch.randn(a.steps, a.num_envs, d, generator=gen)
    actions = torch.zeros_like(raw)
    for k in range(a.steps):  # low-pass filtered random targets: fingers sweep into and around the object
        actions[k] = 0.8 * actions[k - 1] + 0.35 * raw[k] if k else 0.35 * raw[k]
    actions = actions.clamp(-1, 1).to(device)
    name = torch.cuda.get_device_name(device) if device.startswith("cuda") else "CPU"
    print(
        f"device: {name} | {a.task} on {a.hand}, N={a.num_envs}, {a.steps} control steps, ref dt=1/{a.ref:g}"
    )
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    base = [v for v in a.ref_sim.split(",") if v]
    if base:
        print(f"reference and dt rows with {','.join(base)}")

    def at_rate(hz: float, extra: tuple = ()):
        return sim_cfg_from_strings([*extra, *base, f"dt={1.0 / hz!r}"])

    # the reference collides on every substep, keeps the 10-iteration solver cap of every earlier check and
    # Newton's exact box-hull depth certificate (the default cap of 5 and box hulls are speed settings;
    # --ref-sim overrides them); the dt rows keep the defaults
    ref_cfg = at_rate(a.ref, ("collide_every=1", "iterations=10", "box_hulls=false"))
    print(f"reference: {ref_cfg}")
    ref = rollout(a.task, a.hand, a.num_envs, device, ref_cfg, actions)
    f_ref = ref["force"]
    rows = [(f"1/{hz:g}", at_rate(hz)) for hz in a.dts]
    rows += [(v, sim_cfg_from_strings(v.split(","))) for v in a.variants]
    print(
        "| dt / settings | median |Δθ| end [rad] | p90 |Δθ| end [rad] | force RMS err [N] "
        "| ref force RMS [N] | "
        "contact agreement | control env-steps/s | exploded | force RMS [N] | max force [N] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, sim in [*rows, (f"1/{a.ref:g} (reference)", None)]:
        r = ref if sim is None else rollout(a.task, a.hand, a.num_envs, device, sim, actions)
        err = (r["theta"][-1] - ref["theta"][-1]).abs()
        f_err = ((r["force"] - f_ref) ** 2).mean().sqrt()
        agree = ((r["force"] > 0.01) == (f_ref > 0.01)).float().mean()
        print(
            f"| {label} | {err.median():.4f} | {err.quantile(0.9):.4f} | {f_err:.4f} | "
            f"{(f_ref**2).mean().sqrt():.4f} | {agree:.3f} | {r['rate']:,.0f} | {int(r['exploded'])} | "
            f"{(r['force'] ** 2).mean().sqrt():.2f} | {r['force'].max():.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    sys.exit(run_main(main))

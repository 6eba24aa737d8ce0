"""Where a control step of a task env goes: each part timed alone (CUDA-event medians, graph-replayed on GPU).

    python bench/sim_profile.py                          # LEAP + cap, 8192 envs, CUDA
    python bench/sim_profile.py --hand shadow --num-envs 4096
    python bench/sim_profile.py --device cpu --num-envs 2 --steps 2   # CPU smoke run
    python bench/sim_profile.py --sim contact_gap=0.01 iterations=20   # SimCfg overrides (field=value)

Parts: one collision pass (``CollisionPipeline.collide``), one MuJoCo-Warp substep (``solver.step``), the
contact sensor update, fingertip FK + Jacobians, the whole captured physics graph (all substeps + sensing),
then the torch side of ``env.step`` (tactile + m_t, rewards and resets, observations). On CUDA each Warp part
is captured into its own graph and replayed, so launch overhead is excluded as it is in the env's graph.
It also prints the contacts and constraint rows per world (mean / max over worlds, against ``nconmax`` /
``njmax``), the broad-phase pairs handed to the narrow phase, the solver iterations each world needed, the
host time to issue one ``env.step`` from an idle GPU queue (set against its GPU time, it says whether Python
is the bottleneck) and the host synchronisations inside one step (torch's sync debug mode). ``--trace T.json``
also lists the top GPU kernels and writes a Chrome trace; ``python bench/trace_summary.py T.json`` sums it
into parts (narrow phase, solver passes, rest).
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import statistics
import sys
import time

import numpy as np
import torch
from contact_peaks import world_contacts  # sibling modules (this folder is on sys.path when run as a script)
from timing import host_syncs, median_ms

from dexmani_warp.cli import add_device, add_num_envs, run_main


def _graph(fn, device):
    """``fn`` captured in a Warp graph on a side stream, returned as a replay (CUDA); ``fn`` itself on CPU."""
    import warp as wp

    if device.type != "cuda":
        return fn
    fn()  # load modules, allocate
    wdev = wp.get_device(f"cuda:{device.index or 0}")
    side = wp.Stream(wdev)
    with wp.ScopedStream(side, sync_enter=True), wp.ScopedCapture(device=wdev, stream=side) as cap:
        fn()
    return lambda: wp.capture_launch(cap.graph)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="cap")
    ap.add_argument("--hand", default="leap")
    add_num_envs(ap, 8192, aliases=("--envs",))
    ap.add_argument("--steps", type=int, default=10, help="timed repetitions per part (median reported)")
    add_device(ap, resolve=True)
    ap.add_argument(
        "--trace",
        default="",
        help="also profile 3 env.steps (torch.profiler + CUPTI): print the "
        "top GPU kernels and write a Chrome trace to this file",
    )
    ap.add_argument("--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    from dexmani_warp.interop import normalize_device

    device = normalize_device(a.device)
    env = make_env(a.task, a.hand, a.num_envs, str(device), sim=sim_cfg_from_strings(a.sim))
    gen = torch.Generator(device=device).manual_seed(0)
    acts = [torch.rand(a.num_envs, env.num_actions, generator=gen, device=device) * 2 - 1 for _ in range(8)]
    counter = itertools.count()

    def act():  # new random targets every step: with one fixed target the fingers settle and get cheap
        return acts[next(counter) % len(acts)]

    for _ in range(8):  # eager step, capture, replays: fingers moving
        env.step(act())
    if device.type == "cuda":
        torch.cuda.synchronize()  # the parts below are captured on other streams
    dt, sub = env.cfg.sim.dt, env.cfg.sim.substeps
    passes = -(-sub // env.cfg.sim.collide_every)  # collision passes per control step
    n_contacts = int(env._contacts.rigid_contact_count.numpy()[0])
    rows = contacts = None
    if hasattr(env.solver, "mjw_data"):
        rows = env.solver.mjw_data.nefc.numpy()
        contacts = world_contacts(env)

    def solver_step():
        env.solver.step(env._s0, env._s1, env.control, env._contacts, dt, observables=env.forces.observables)

    stream = env._stream if device.type == "cuda" else contextlib.nullcontext

    def run(fn):
        return median_ms(fn, device, a.steps)

    parts = [
        ("collide (1 pass)", _graph(lambda: env._pipe.collide(env._s0, env._contacts), device), passes),
        ("MuJoCo-Warp solver.step (1 substep)", _graph(solver_step, device), sub),
        ("SensorContact.update", _graph(lambda: env.forces.update_sensor(env._s0), device), 1),
        ("fingertip FK + Jacobians", _graph(lambda: env.kin.update(env._s0), device), 1),
        (f"physics graph ({sub} substeps + sensing)", lambda: env.simulate(act()), 0),
        ("tactile + m_t (torch + kernels)", env._sense, 0),
        ("observations (TensorDict)", env.get_observations, 0),
        ("full env.step", lambda: env.step(act()), 0),
    ]
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU"
    print(
        f"device: {name} | task={a.task} hand={a.hand} envs={a.num_envs} dt=1/{round(1 / dt)} substeps={sub}"
    )
    sim = env.cfg.sim
    print(f"SimCfg: {sim}")
    print(f"rigid contacts in the last step: {n_contacts} ({n_contacts / a.num_envs:.1f} per world)")
    if rows is not None:
        print(
            f"per world: contacts mean {contacts.mean():.1f} max {contacts.max()} (nconmax {sim.nconmax}); "
            f"constraint rows mean {rows.mean():.1f} max {rows.max()} (njmax {sim.njmax}); "
            f"contact buffer {env._contacts.rigid_contact_max} slots"
        )
    host = []
    for _ in range(a.steps):  # from an idle queue: in a loop the launch queue fills and issue time = GPU time
        if device.type == "cuda":
            torch.cuda.synchronize()
        t = time.perf_counter()
        env.step(act())
        host.append(1e3 * (time.perf_counter() - t))
    syncs = host_syncs(lambda: env.step(act()), device)
    if syncs is not None:
        print(f"host syncs in one env.step (torch): {len(syncs)} {syncs[:3]}")
    print(
        f"host time to issue one env.step: {statistics.median(host):.2f} ms (median, from an idle GPU queue)"
    )
    niter, pairs = [], []  # over 5 more steps: narrow-phase work and what each world's solver needed
    for _ in range(5):
        env.step(act())
        pairs.append(int(env._pipe.broad_phase_pair_count.numpy()[0]) / a.num_envs)
        if hasattr(env.solver, "mjw_data"):
            niter.append(env.solver.mjw_data.solver_niter.numpy().copy())
    print(f"broad-phase pairs to the narrow phase: {np.mean(pairs):.1f} per world (last substep of 5 steps)")
    if niter:
        it = np.concatenate(niter)
        capped = (it >= sim.iterations).mean()
        print(
            f"solver iterations per world (last substep of 5 steps): mean {it.mean():.2f}, p99 "
            f"{np.percentile(it, 99):.0f}, max {it.max()}, at the cap ({sim.iterations}) {capped:.2%}"
        )
    print(f"{'part':44s} {'ms':>9} {'x per step':>10} {'ms per control step':>20}")
    with stream():
        for label, fn, times in parts:
            ms = run(fn)
            per = f"{ms * times:20.2f}" if times else f"{ms:20.2f}"
            print(f"{label:44s} {ms:9.3f} {times or 1:>10} {per}", flush=True)
    if a.trace:
        trace(env, act, device, a.trace)


def trace(env, act, device, path: str, steps: int = 3) -> None:
    """GPU kernels of ``steps`` env.steps by total time (CUDA graph replays included), Chrome trace at
    ``path``; ``act()`` gives the next actions [N, D]. Also the kernel count and the summed kernel time per
    step against the step's wall time (a GPU that idles between many small kernels shows as a gap).

    Kernels inside a conditional graph node (MuJoCo-Warp's solver loop) may not all appear in the trace; the
    gap before the loop body is their time. ``--sim solver_loop=unrolled`` makes every solver pass a plain
    graph node, so all of them appear.
    """
    from torch.profiler import ProfilerActivity, profile

    acts = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if device.type == "cuda" else [])
    with profile(activities=acts) as prof:
        if device.type == "cuda":
            torch.cuda.synchronize()
        t = time.perf_counter()
        for _ in range(steps):
            env.step(act())
        if device.type == "cuda":
            torch.cuda.synchronize()
        wall = 1e3 * (time.perf_counter() - t) / steps
    key = "self_device_time_total" if device.type == "cuda" else "self_cpu_time_total"
    avg = prof.key_averages()
    if device.type == "cuda":
        kernels = [e for e in avg if e.self_device_time_total > 0]
        busy = sum(e.self_device_time_total for e in kernels) / 1e3 / steps
        count = sum(e.count for e in kernels) / steps
        print(
            f"per env.step: {count:.0f} GPU kernels / copies, {busy:.2f} ms of kernel time, "
            f"{wall:.2f} ms wall "
            f"(profiled), mean {1e3 * busy / max(count, 1):.1f} us per kernel"
        )
    print(f"top kernels / ops over {steps} env.steps (sorted by {key}):")
    print(avg.table(sort_by=key, row_limit=45, max_name_column_width=100))
    prof.export_chrome_trace(path)
    print(f"chrome trace: {path}")


if __name__ == "__main__":
    sys.exit(run_main(main))

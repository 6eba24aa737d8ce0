"""Where a control step of a task env goes (``bench/sim_profile.py``): ``profile`` times each part alone
(CUDA-event medians, graph-replayed on GPU) and returns them with the contacts, constraint rows, broad-phase
pairs, solver iterations, host issue time and host syncs of the step; ``trace`` profiles a few env.steps."""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import statistics
import time

import numpy as np
import torch

from dexmani_warp.benchmarks.contact_peaks import world_contacts
from dexmani_warp.benchmarks.timing import host_syncs, median_ms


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


def profile(task: str, hand: str, num_envs: int, steps: int, device: str, sim: list[str],
            trace_path: str = "", on_ready=None, on_part=None) -> dict:  # fmt: skip
    """The profile's figures (module docstring); ``on_ready(figures so far)`` before the parts are timed,
    ``on_part(label, ms, times)`` as each part is."""
    from dexmani_warp.interop import normalize_device
    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    device = normalize_device(device)
    env = make_env(task, hand, num_envs, str(device), sim=sim_cfg_from_strings(sim))
    gen = torch.Generator(device=device).manual_seed(0)
    acts = [torch.rand(num_envs, env.num_actions, generator=gen, device=device) * 2 - 1 for _ in range(8)]
    counter = itertools.count()

    def act():  # new random targets every step: with one fixed target the fingers settle and get cheap
        return acts[next(counter) % len(acts)]

    for _ in range(8):  # eager step, capture, replays: fingers moving
        env.step(act())
    if device.type == "cuda":
        torch.cuda.synchronize()  # the parts below are captured on other streams
    cfg = env.cfg.sim
    dt, sub = cfg.dt, cfg.substeps
    passes = -(-sub // cfg.collide_every)  # collision passes per control step
    out = {
        "device_name": torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU",
        "task": task, "hand": hand, "num_envs": num_envs, "dt": dt, "substeps": sub,
        "sim_cfg": cfg, "sim_resolved": dataclasses.asdict(cfg),
        "rigid_contacts": int(env._contacts.rigid_contact_count.numpy()[0]),
        "contact_buffer": env._contacts.rigid_contact_max,
    }  # fmt: skip
    if hasattr(env.solver, "mjw_data"):
        rows, contacts = env.solver.mjw_data.nefc.numpy(), world_contacts(env)
        out.update(contacts_mean=float(contacts.mean()), contacts_max=int(contacts.max()),
                   rows_mean=float(rows.mean()), rows_max=int(rows.max()))  # fmt: skip

    def solver_step():
        env.solver.step(env._s0, env._s1, env.control, env._contacts, dt, observables=env.forces.observables)

    stream = env._stream if device.type == "cuda" else contextlib.nullcontext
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
    host = []
    for _ in range(steps):  # from an idle queue: in a loop the launch queue fills and issue time = GPU time
        if device.type == "cuda":
            torch.cuda.synchronize()
        t = time.perf_counter()
        env.step(act())
        host.append(1e3 * (time.perf_counter() - t))
    out["host_syncs_list"] = host_syncs(lambda: env.step(act()), device)  # None off CUDA
    out["host_issue_ms"] = statistics.median(host)
    niter, pairs = [], []  # over 5 more steps: narrow-phase work and what each world's solver needed
    for _ in range(5):
        env.step(act())
        pairs.append(int(env._pipe.broad_phase_pair_count.numpy()[0]) / num_envs)
        if hasattr(env.solver, "mjw_data"):
            niter.append(env.solver.mjw_data.solver_niter.numpy().copy())
    out["broad_phase_pairs_per_world"] = float(np.mean(pairs))
    if niter:
        it = np.concatenate(niter)
        out.update(solver_iterations_mean=float(it.mean()), solver_iterations_max=int(it.max()),
                   solver_iterations_p99=float(np.percentile(it, 99)),
                   solver_iterations_at_cap=float((it >= cfg.iterations).mean()))  # fmt: skip
    out["parts"] = []
    if on_ready:
        on_ready(out)
    with stream():
        for label, fn, times in parts:
            ms = median_ms(fn, device, steps)
            out["parts"].append((label, ms, times or 1))
            if on_part:
                on_part(label, ms, times)
    if trace_path:
        out["trace"] = trace(env, act, device, trace_path)
    return out


def trace(env, act, device, path: str, steps: int = 3) -> dict:
    """GPU kernels of ``steps`` env.steps by total time (CUDA graph replays included), Chrome trace at
    ``path``; ``act()`` gives the next actions [N, D]. -> {"steps", "sort_key", "table" (torch's), and on
    CUDA "kernels" per step, "busy_ms" (summed kernel time per step), "wall_ms"} (a GPU that idles between
    many small kernels shows as a gap between busy and wall).

    Kernels inside a conditional graph node (MuJoCo-Warp's solver loop) may not all appear in the trace; the
    gap before the loop body is their time. ``--env sim.solver_loop=unrolled`` makes every solver pass a plain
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
    out = {"steps": steps, "sort_key": key, "path": path}
    if device.type == "cuda":
        kernels = [e for e in avg if e.self_device_time_total > 0]
        out["busy_ms"] = sum(e.self_device_time_total for e in kernels) / 1e3 / steps
        out["kernels"] = sum(e.count for e in kernels) / steps
        out["wall_ms"] = wall
    out["table"] = avg.table(sort_by=key, row_limit=45, max_name_column_width=100)
    prof.export_chrome_trace(path)
    return out


def figures(p: dict, sim: list[str]) -> dict:
    """The profile's figure row (the figures at the precision of the printed report)."""
    row = {"hand": p["hand"], "task": p["task"], "num_envs": p["num_envs"], "sim": list(sim),
           "sim_resolved": p["sim_resolved"]}  # fmt: skip
    if "contacts_mean" in p:
        row.update(contacts_mean=float(f"{p['contacts_mean']:.1f}"), contacts_max=p["contacts_max"],
                   rows_mean=float(f"{p['rows_mean']:.1f}"), rows_max=p["rows_max"])  # fmt: skip
    if p["host_syncs_list"] is not None:
        row["host_syncs"] = len(p["host_syncs_list"])
    row["host_issue_ms"] = float(f"{p['host_issue_ms']:.2f}")
    row["broad_phase_pairs_per_world"] = float(f"{p['broad_phase_pairs_per_world']:.1f}")
    if "solver_iterations_mean" in p:
        row["solver_iterations_mean"] = float(f"{p['solver_iterations_mean']:.2f}")
        row["solver_iterations_p99"] = int(f"{p['solver_iterations_p99']:.0f}")
        row["solver_iterations_at_cap"] = float(f"{p['solver_iterations_at_cap']:.2%}".rstrip("%")) / 100
    tr = p.get("trace") or {}
    if "busy_ms" in tr:
        row["trace_kernels_per_step"] = int(f"{tr['kernels']:.0f}")
        row["trace_gpu_ms"] = float(f"{tr['busy_ms']:.2f}")
        row["trace_wall_ms"] = float(f"{tr['wall_ms']:.2f}")
    row["parts_ms"] = {label: float(f"{ms:.3f}") for label, ms, _ in p["parts"]}
    row["parts_per_step"] = {label: times for label, _, times in p["parts"]}
    return row

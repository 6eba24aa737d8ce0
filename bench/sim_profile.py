"""Where a control step of a task env goes: each part timed alone (CUDA-event medians, graph-replayed on GPU).

    python bench/sim_profile.py                          # LEAP + cap, 8192 envs, CUDA
    python bench/sim_profile.py --hand shadow --envs 4096
    python bench/sim_profile.py --device cpu --envs 2 --steps 2   # CPU smoke run

Parts: one collision pass (``CollisionPipeline.collide``), one MuJoCo-Warp substep (``solver.step``), the
contact sensor update, fingertip FK + Jacobians, the whole captured physics graph (all substeps + sensing),
then the torch side of ``env.step`` (tactile + m_t, rewards and resets, observations). On CUDA each Warp part
is captured into its own graph and replayed, so launch overhead is excluded as it is in the env's graph.
"""

from __future__ import annotations

import argparse
import contextlib

import torch
from timing import median_ms  # bench/timing.py (this folder is on sys.path when run as a script)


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
    ap.add_argument("--envs", type=int, default=8192)
    ap.add_argument("--steps", type=int, default=10, help="timed repetitions per part (median reported)")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    from dexmani_warp.tasks import make_env

    from dexmani_warp.interop import normalize_device

    device = normalize_device(a.device)
    env = make_env(a.task, a.hand, a.envs, str(device))
    gen = torch.Generator(device=device).manual_seed(0)
    act = torch.rand(a.envs, env.num_actions, generator=gen, device=device) * 2 - 1
    for _ in range(3):  # eager step, capture, one replay
        env.step(act)
    if device.type == "cuda":
        torch.cuda.synchronize()  # the parts below are captured on other streams
    dt, sub = env.cfg.sim.dt, env.cfg.sim.substeps
    n_contacts = int(env._contacts.rigid_contact_count.numpy()[0])

    def solver_step():
        env.solver.step(env._s0, env._s1, env.control, env._contacts, dt, observables=env.forces.observables)

    stream = env._stream if device.type == "cuda" else contextlib.nullcontext

    def run(fn):
        return median_ms(fn, device, a.steps)

    parts = [
        ("collide (1 pass)", _graph(lambda: env._pipe.collide(env._s0, env._contacts), device), sub),
        ("MuJoCo-Warp solver.step (1 substep)", _graph(solver_step, device), sub),
        ("SensorContact.update", _graph(lambda: env.forces.update_sensor(env._s0), device), 1),
        ("fingertip FK + Jacobians", _graph(lambda: env.kin.update(env._s0), device), 1),
        (f"physics graph ({sub} substeps + sensing)", env.simulate, 0),
        ("tactile + m_t (torch + kernels)", env._sense, 0),
        ("observations (TensorDict)", env.get_observations, 0),
        ("full env.step", lambda: env.step(act), 0),
    ]
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU"
    print(f"device: {name} | task={a.task} hand={a.hand} envs={a.envs} dt=1/{round(1 / dt)} substeps={sub}")
    print(f"rigid contacts in the last step: {n_contacts} ({n_contacts / a.envs:.1f} per world)")
    print(f"{'part':44s} {'ms':>9} {'x per step':>10} {'ms per control step':>20}")
    with stream():
        for label, fn, times in parts:
            ms = run(fn)
            per = f"{ms * times:20.2f}" if times else f"{ms:20.2f}"
            print(f"{label:44s} {ms:9.3f} {times or 1:>10} {per}", flush=True)


if __name__ == "__main__":
    main()

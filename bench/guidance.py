"""Guidance cost per control step (Algorithm 1: 9 candidates x N envs: FK, J, G+, log, energy), and the
robot-vision cost (SensorCamera render + frozen encoder) per step.

    python bench/guidance.py                     # 8192 envs on CUDA, LEAP, shipped prior (else random)
    python bench/guidance.py --envs 64 --device cpu --steps 3 --vision-envs 2   # quick CPU check
    python bench/guidance.py --iterations 5 --iter-envs 8192                   # PPO vs DexMani iteration time

Prints the device, the configuration and per-part milliseconds (CUDA events; medians over --steps). The vision
part splits the render into raytrace and shading and times the raytrace in each ``--render-orders`` thread
order; the iteration part prints each run's rollout split (task env.step, render, encoder, frame history,
guidance, rest) from CUDA events around those calls, with no host syncs added.
Target (docs/architecture.md): whole guidance <= 1 ms per control step at 8192 envs on an H100.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch
from timing import PartTimer, host_syncs, median_ms  # bench/timing.py (on sys.path when run as a script)


def _timer(device: torch.device):
    return lambda fn, steps: median_ms(fn, device, steps)


def _prior(path: str | None, variant: str, device):
    from dexmani_warp.prior.config import make_config
    from dexmani_warp.prior.export import FrozenPrior, default_prior_path, load_frozen_prior

    p = path or default_prior_path(variant)
    try:
        return load_frozen_prior(p, expect_variant=variant, device=device), str(p)
    except FileNotFoundError:
        torch.manual_seed(0)
        return FrozenPrior(make_config(variant=variant)).requires_grad_(False).to(
            device
        ).eval(), "random weights"


def bench_guidance(args, device, run) -> None:
    import newton

    from dexmani_warp.hands import add_hand, load_hand
    from dexmani_warp.manipulability import candidate_manipulability_change, contact_manipulability
    from dexmani_warp.rl.candidate_kinematics import CandidateKinematics
    from dexmani_warp.rl.guidance import Guidance, GuidanceConfig, GuidanceContext

    spec = load_hand(args.hand)
    b = newton.ModelBuilder()
    inst = add_hand(b, spec)
    model = b.finalize(device=str(device))  # FK / J need only the (world-independent) joint tree
    kin = CandidateKinematics.from_instance(model, inst)
    prior, src = _prior(args.prior, "dexmani", device)
    N, D, K = args.envs, spec.num_dofs, args.candidates
    g = torch.Generator(device=device).manual_seed(0)
    lo = torch.tensor(spec.joint_lower, device=device)
    hi = torch.tensor(spec.joint_upper, device=device)
    q = lo + (hi - lo) * torch.rand(N, D, device=device, generator=g)
    p, J = (x.clone() for x in kin(q))
    active = torch.rand(N, 5, device=device, generator=g) < 0.7
    active[:, 4] &= torch.tensor(spec.active_slots[4], device=device)
    m = contact_manipulability(p, J, active, validate=False)[1]
    d = torch.tensor([0.0, 0.0, 1.0], device=device).expand(N, 3).contiguous()
    z = torch.randn(N, prior.z_dim, device=device, generator=g)
    ctx = GuidanceContext(q, p, J, active, m, d, z)
    a0 = torch.rand(N, D, device=device, generator=g) * 2 - 1

    def to_target(a):  # the task's affine action scaling, limits cached on the device
        return lo + 0.5 * (a.clamp(-1.0, 1.0) + 1.0) * (hi - lo)

    guid = Guidance(GuidanceConfig(num_candidates=K), prior, kin, to_target)
    cand = guid.sample_candidates(a0)
    q_tar = to_target(cand)
    u = q_tar - q[:, None]
    _, J_c = kin(q_tar)
    _, v, _ = candidate_manipulability_change(p, J, J_c, u, active, m_t=m, validate=False)

    parts = {
        "candidate FK + J (Warp, 1 launch)": lambda: kin(q_tar),
        "manipulability change (Warp, 1 launch)": lambda: candidate_manipulability_change(
            p, J, J_c, u, active, m_t=m, validate=False
        ),
        "energy E(v | z, m, d) (torch)": lambda: prior.energy(v, z, m, d),
        "whole guidance step (Algorithm 1)": lambda: guid(ctx, a0),
    }
    for fn in parts.values():  # warm-up (kernel compile, cuBLAS)
        for _ in range(3):
            fn()
    print(f"guidance  hand={spec.name} D={D} envs={N} candidates={K + 1} prior={src} "
          f"(z_dim {prior.z_dim}, energy_hidden {prior.config.energy_hidden})")  # fmt: skip
    for name, fn in parts.items():
        print(f"  {name:42s} {run(fn, args.steps):8.3f} ms / control step")
    if device.type == "cuda":  # prove the step never waits on the host: any synchronising op raises here
        torch.cuda.synchronize()
        torch.cuda.set_sync_debug_mode("error")
        try:
            guid(ctx, a0)
            verdict = "none (torch.cuda.set_sync_debug_mode('error') passed)"
        except RuntimeError as e:
            verdict = f"FOUND: {e}"
        finally:
            torch.cuda.set_sync_debug_mode("default")
        print(f"  host synchronisations in the guidance step: {verdict}")


def bench_vision(args, device, run) -> None:
    import warp as wp
    from dexmani_warp.tasks import make_env

    from dexmani_warp.interop import warp_stream
    from dexmani_warp.rl.vision import CameraConfig, RobotCamera

    prior, src = _prior(args.prior, "dexmani", device)
    S, H, N = prior.config.image_size, prior.config.history, args.vision_envs
    env = make_env(args.task, args.hand, num_envs=N, device=str(device))
    cam = RobotCamera(env, CameraConfig(), image_size=S)
    rgb_hist = torch.zeros(N, H, 3, S, S, dtype=torch.uint8, device=device)
    tac = torch.zeros(N, H, 5, device=device)
    for _ in range(2):
        cam.render()
        prior.encode(rgb_hist, tac)
    print(f"vision    task={args.task} hand={args.hand} envs={N} image={S}px history={H} prior={src}")
    print(f"  {'render (SensorCamera + DR)':42s} {run(cam.render, args.steps):8.3f} ms / control step")
    print(f"  {'  of which raytrace (refit + SensorCamera)':42s} {run(cam.raytrace, args.steps):8.3f} ms")

    def refit():  # on torch's stream, as in raytrace(), so the CUDA events time it
        with wp.ScopedStream(warp_stream(device)):
            env.model.bvh_refit_shapes(env.state)

    print(f"  {'    of which the BVH refit':42s} {run(refit, args.steps):8.3f} ms")
    print(f"  {'  of which shading + DR (Warp kernel)':42s} {run(cam.shade, args.steps):8.3f} ms")
    fused = cam.cfg
    cam.cfg = dataclasses.replace(fused, shading="torch")
    print(f"  {'  shading + DR as torch ops (before)':42s} {run(cam.shade, args.steps):8.3f} ms")
    cam.cfg = fused
    for order in args.render_orders:  # Newton's raytrace thread order: same image, maybe another speed
        if order != fused.render_order:
            other = RobotCamera(env, dataclasses.replace(fused, render_order=order), image_size=S)
            other.raytrace()  # compiles this order's kernel
            label = f"  raytrace, render_order={order}"
            print(f"  {label:42s} {run(other.raytrace, args.steps):8.3f} ms")
            del other
    t_enc = run(lambda: prior.encode(rgb_hist, tac), args.steps)
    print(f"  {'encoder z = F(rgb, tactile)':42s} {t_enc:8.3f} ms / control step")
    if args.compile_encoder:
        t = time.perf_counter()
        prior.compile_encoder().encode(rgb_hist, tac)  # first call compiles
        print(f"  {'torch.compile of the encoder (first call)':42s} {time.perf_counter() - t:8.1f} s")
        t_c = run(lambda: prior.encode(rgb_hist, tac), args.steps)
        print(f"  {'encoder, torch.compile':42s} {t_c:8.3f} ms / control step ({t_enc / t_c:.2f}x eager)")


def bench_iteration(args, device) -> None:
    """Wall time per rsl_rl iteration, PPO vs DexMani (one env, same PPO settings); guidance share."""
    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings
    from rsl_rl.runners import OnPolicyRunner

    from dexmani_warp.rl.methods import MethodConfig, build_method
    from dexmani_warp.rl.ppo import ppo_preset

    env = make_env(
        args.task, args.hand, num_envs=args.iter_envs, device=str(device), sim=sim_cfg_from_strings(args.sim)
    )
    runs = [("ppo", 1, False, False), ("dexmani", 1, False, False)]  # method, z every, compiled, NaN check
    if args.encode_every > 1:
        runs.append(("dexmani", args.encode_every, False, False))
    if args.compile_encoder:
        runs.append(("dexmani", args.encode_every, True, False))
    if args.nan_check:  # the last two again with rsl_rl's per-step NaN check (host syncs) on
        runs += [("ppo", 1, False, True), runs[-1][:3] + (True,)]
    print(
        f"iteration task={args.task} hand={args.hand} envs={args.iter_envs} PPO preset={args.preset} "
        f"steps/iter={ppo_preset(args.preset).num_steps_per_env} SimCfg overrides={args.sim or 'none'}"
    )
    tp = {}  # PPO's s / iteration, per NaN-check setting
    for method, every, compiled, nan_check in runs:
        mcfg = MethodConfig(ppo=ppo_preset(args.preset), encode_every=every)
        prior = None if method == "ppo" else _prior(args.prior, "dexmani", device)[0]
        if compiled:
            prior.compile_encoder()
        wenv, cfg = build_method(method, env, prior, mcfg)
        cfg["check_for_nan"] = nan_check
        runner = OnPolicyRunner(wenv, cfg, log_dir=None, device=str(device))
        parts = PartTimer(device)  # CUDA events on the stream: no host syncs added to the rollout
        parts.wrap(runner.alg, "update", "update")
        parts.wrap(wenv.env, "step", "task env.step")  # physics, sensing, rewards, resets
        if method == "dexmani":
            parts.wrap(wenv, "_update_history", "vision")  # render + frame history + encoder
            parts.wrap(wenv.camera, "render", "render")
            parts.wrap(wenv.prior, "encode", "encoder")
            parts.wrap(runner.alg.actor, "bias", "guidance")  # Algorithm 1 inside the actor
        runner.learn(1)  # warm-up: compile, allocate
        parts.reset()
        t = time.perf_counter()
        runner.learn(args.iterations)
        if device.type == "cuda":
            torch.cuda.synchronize()
        n = args.iterations
        td = (time.perf_counter() - t) / n
        totals = parts.totals()  # label -> (ms, calls) over the timed iterations
        tot = {k: ms / 1e3 / n for k, (ms, _) in totals.items()}  # s per iteration
        calls = {k: c / n for k, (_, c) in totals.items()}
        ud = tot["update"]
        parts.unwrap()  # the task env is shared by the next run

        def rollout_step(runner=runner, wenv=wenv):  # what learn() does per control step, bar the logger
            with torch.inference_mode():
                obs, rew, dones, extras = wenv.step(runner.alg.act(wenv.get_observations()))
                runner.alg.process_env_step(obs, rew, dones, extras)

        syncs = host_syncs(rollout_step, device)
        del runner, wenv
        nan = "; rsl_rl NaN check on" if nan_check else ""
        if method == "ppo":  # printed as each run ends (a time limit keeps what finished)
            tp[nan_check] = td
            print(
                f"  PPO      {td:8.3f} s / iteration  (rollout {td - ud:.3f} s, update {ud:.3f} s{nan})",
                flush=True,
            )
            _print_rollout_split(td - ud, tot, calls, syncs)
            continue
        enc = f"encoder every {every}{', torch.compile' if compiled else ''}{nan}"
        tg, ratio = tot.get("guidance", 0.0), td / tp[nan_check]
        print(
            f"  DexMani  {td:8.3f} s / iteration  ({ratio:.2f}x PPO; {enc}; rollout {td - ud:.3f} s, "
            f"update {ud:.3f} s; guidance {tg:.3f} s = {100 * tg / td:.1f} %)",
            flush=True,
        )
        _print_rollout_split(td - ud, tot, calls, syncs)


def _print_rollout_split(rollout: float, tot: dict, calls: dict, syncs: list[str] | None) -> None:
    """Rollout parts per iteration [s] (GPU time between CUDA events); 'rest' = rollout minus the parts."""
    vision = tot.get("vision", 0.0)
    rows = [("task env.step", tot["task env.step"])]
    if vision:
        rows += [
            ("vision", vision),
            ("  render", tot["render"]),
            ("  encoder", tot["encoder"]),
            ("  frame history + reset DR", vision - tot["render"] - tot["encoder"]),
            ("guidance", tot["guidance"]),
        ]
    known = tot["task env.step"] + vision + tot.get("guidance", 0.0)
    rows.append(("rest (policy, storage, obs)", rollout - known))
    for name, sec in rows:
        key = name.strip()
        c = f" ({calls[key]:.0f} calls)" if key in calls else ""
        print(f"      {name:28s} {sec:7.3f} s{c}", flush=True)
    if syncs is not None:  # CUDA only
        print(f"      host syncs in one rollout step (torch): {len(syncs)} {syncs[:3]}", flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    ap.add_argument("--envs", type=int, default=8192, help="envs for the guidance benchmark")
    ap.add_argument("--candidates", type=int, default=8, help="K perturbed candidates (+ a0)")
    ap.add_argument("--hand", default="leap")
    ap.add_argument("--task", default="cap", help="task for the vision benchmark")
    ap.add_argument("--prior", default=None, help="frozen prior .pt (default: shipped, else random weights)")
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--steps", type=int, default=50, help="timed repetitions (median reported)")
    ap.add_argument("--vision-envs", type=int, default=0, help="envs for the vision benchmark (0 = skip)")
    ap.add_argument(
        "--render-orders",
        nargs="*",
        default=["pixel", "view", "tiled"],
        help="also time the raytrace with these CameraConfig.render_order values (vision bench)",
    )
    ap.add_argument("--iterations", type=int, default=0, help="PPO vs DexMani rsl_rl iterations (0 = skip)")
    ap.add_argument("--iter-envs", type=int, default=8192, help="envs for the iteration benchmark")
    ap.add_argument(
        "--nan-check",
        action="store_true",
        help="also time PPO and the last DexMani run with rsl_rl's per-step NaN check on (host syncs)",
    )
    ap.add_argument(
        "--encode-every", type=int, default=4, help="also time DexMani with z every N steps (1 = skip)"
    )
    ap.add_argument(
        "--preset", default="throughput", help="PPO preset of the iteration benchmark (rl/ppo.py)"
    )
    ap.add_argument(
        "--compile-encoder",
        action="store_true",
        help="also time the torch.compile'd encoder (vision bench) and DexMani with it (iteration bench)",
    )
    ap.add_argument(
        "--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides of the iteration bench"
    )
    args = ap.parse_args(argv)
    torch.set_num_threads(1) if args.device == "cpu" else None
    device = torch.device(args.device)
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU"
    print(f"device: {name}  torch {torch.__version__}")
    run = _timer(device)
    with torch.inference_mode():
        bench_guidance(args, device, run)
        if args.vision_envs > 0:
            bench_vision(args, device, run)
    if args.iterations > 0:
        bench_iteration(args, device)


if __name__ == "__main__":
    main()

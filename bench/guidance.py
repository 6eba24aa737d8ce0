"""Guidance cost per control step (Algorithm 1: 9 candidates x N envs: FK, J, G+, log, energy), robot-vision
cost (camera render, frame history, frozen encoder), and seconds per rsl_rl iteration of PPO, DexMani and VT.

    python bench/guidance.py --vision-envs 8192 --iterations 2 --steps 10 --sensor --json runs/gpu/vision.json
    python bench/guidance.py --device cpu --num-envs 4 --steps 1 --vision-envs 2 --iterations 1 \\
        --iter-envs 2 --preset cpu                                                     # CPU smoke run

Prints the device, the configuration and per-part milliseconds (CUDA events, medians over --steps; CPU: wall
time). Parts:

- guidance (--num-envs): the three launches of Algorithm 1 and the whole step, with a host-sync check on CUDA.
- vision (--vision-envs): the camera's render per backend (raycast: fused trace + shade, replayed as one
  graph; its G-buffer trace and shading alone; SensorCamera with --sensor), the frame history push against
  the shift it replaced, and the frozen encoder per call as it ran before (float normalisation,
  nn.MultiheadAttention), eager, eager + CUDA graph, compiled, compiled + CUDA graph — with TFLOP/s
  (torch's FLOP counter) and GB/s of a modelled traffic (``encoder_traffic_bytes``).
- iterations (--iterations): PPO, DexMani (z every --encode-every steps and every step, the paper's
  setting) and VT, one env, the same PPO settings, each assembled by ``rl/build.py`` as ``train/run.py``
  assembles it (PPO steps the task env itself; the others their method wrapper) and run by its
  ``DexOnPolicyRunner`` with the training logger on (sync-free episode sums, TensorBoard into a temporary
  folder) and no checkpoint writes; each run's rollout split (task env.step, render, frame history, encoder,
  guidance, rest) from CUDA events around those calls, then the ratios to PPO and render / encoder
  milliseconds per control step.

``--json`` writes every figure with the device and library versions (atomic write).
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
    from dexmani_warp.prior.frozen import FrozenPrior, default_prior_path, load_frozen_prior

    p = path or default_prior_path(variant)
    try:
        return load_frozen_prior(p, expect_variant=variant, device=device), str(p)
    except FileNotFoundError:
        torch.manual_seed(0)
        return FrozenPrior(make_config(variant=variant)).requires_grad_(False).to(
            device
        ).eval(), "random weights"


def bench_guidance(args, device, run, out: dict) -> None:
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
    N, D, K = args.num_envs, spec.num_dofs, args.candidates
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
    res = out.setdefault("guidance_ms", {})
    for name, fn in parts.items():
        res[name] = run(fn, args.steps)
        print(f"  {name:42s} {res[name]:8.3f} ms / control step")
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
        out["guidance_host_syncs"] = verdict


def encoder_flops(cfg) -> float:
    """FLOPs of one env's unmasked encoder pass (torch's FLOP counter on CPU: matmuls and attention)."""
    from torch.utils.flop_counter import FlopCounterMode

    from dexmani_warp.prior.encoder import VisualTactileEncoder

    enc = VisualTactileEncoder(cfg).eval()
    rgb = torch.zeros(1, cfg.history, 3, cfg.image_size, cfg.image_size, dtype=torch.uint8)
    with torch.no_grad(), FlopCounterMode(display=False) as fc:
        enc.z(rgb, torch.zeros(1, cfg.history, 5))
    return float(fc.get_total_flops())


def encoder_traffic_bytes(cfg, batch: int) -> float:
    """Modelled HBM bytes of one encoder call: the uint8 frames once, and per layer and token four passes over
    the float32 residual stream (read and write around attention and around the MLP) plus one write and
    one read of the bf16 qkv, attention output and MLP hidden (3d + d + mlp_ratio d). What a fused pass
    must move at least when the residual stays float32 (as bf16 autocast keeps it)."""
    d, t = cfg.dim, cfg.num_tokens
    per_token_layer = 4 * 4 * d + 2 * 2 * (3 * d + d + int(cfg.mlp_ratio * d))
    frames = cfg.history * 3 * cfg.image_size**2
    return float(batch * (frames + cfg.depth * t * per_token_layer))


def _encode_before(prior, rgb, tactile):
    """The encoder as it ran before the fused path: float normalisation of the frames, Conv2d patch
    embedding, ``nn.TransformerEncoder``'s own forward (nn.MultiheadAttention); bf16 autocast on CUDA."""
    from torch import nn

    from dexmani_warp.prior.encoder import normalize_rgb

    enc = prior.encoder
    with prior._autocast(rgb.device):
        b, h = rgb.shape[:2]
        x = enc.patch_embed(normalize_rgb(rgb).flatten(0, 1))
        x = x.flatten(2).transpose(1, 2).reshape(b, h, -1, enc.cfg.dim)
        x = x + enc.spatial_embed + enc.time_embed[:, None] + enc.modality_embed[0]
        c = tactile.float()[..., None] * enc.tactile_weight + enc.finger_embed
        c = c + enc.time_embed[:, None] + enc.modality_embed[1]
        y = nn.TransformerEncoder.forward(enc.blocks, torch.cat([x.flatten(1, 2), c.flatten(1, 2)], 1))
        return enc.norm(y).mean(1).float()


def bench_vision(args, device, run, env, prior, src: str, out: dict) -> None:
    import warp as wp

    from dexmani_warp.interop import warp_stream
    from dexmani_warp.rl.frame_history import FrameHistory
    from dexmani_warp.rl.vision import CameraConfig, RobotCamera

    cfg = prior.config
    S, H, N = cfg.image_size, cfg.history, env.num_envs
    res = out.setdefault("vision_ms", {})
    print(f"vision    task={args.task} hand={args.hand} envs={N} image={S}px history={H} prior={src}")

    def row(key: str, label: str, fn, unit: str = "ms / control step") -> float:
        for _ in range(2):  # warm-up: kernel compile; graphs are recorded by the first or second call
            fn()
        res[key] = run(fn, args.steps)
        print(f"  {label:50s} {res[key]:8.3f} {unit}", flush=True)
        return res[key]

    cam = RobotCamera(env, CameraConfig(), image_size=S)
    row("render", "render, raycast (trace + shade, one graph)", cam.render)
    row("render_launches", "  the same as four launches (no graph)",
        RobotCamera(env, CameraConfig(graph=False), image_size=S).render)  # fmt: skip
    row("raytrace", "  G-buffer trace alone (poses, camera, trace)", cam.raytrace)
    row("shade", "  shading + DR from the G-buffer (Warp kernel)", cam.shade)
    cam.cfg = dataclasses.replace(cam.cfg, shading="torch")
    row("shade_torch", "  shading + DR as torch ops", cam.shade)
    del cam
    if args.sensor:
        sen = RobotCamera(env, CameraConfig(backend="sensor"), image_size=S)
        row("render_sensor", "render, SensorCamera + shading kernel (before)", sen.render)
        row("raytrace_sensor", "  of which raytrace (refit + SensorCamera)", sen.raytrace)

        def refit():  # on torch's stream, as in raytrace(), so the CUDA events time it
            with wp.ScopedStream(warp_stream(device)):
                env.model.bvh_refit_shapes(env.state)

        row("refit_sensor", "    of which the BVH refit", refit)
        for order in args.render_orders:  # Newton's thread order: same image, maybe another speed
            if order != "pixel":
                other = RobotCamera(env, CameraConfig(backend="sensor", render_order=order), image_size=S)
                row(f"raytrace_sensor_{order}", f"  raytrace, render_order={order}", other.raytrace)
                del other
        del sen

    hist = FrameHistory(N, H, S, device)
    frame = torch.randint(0, 256, (N, 3, S, S), dtype=torch.uint8, device=device)
    tac = torch.rand(N, 5, device=device) > 0.5
    reset = torch.rand(N, device=device) < 1.0 / 200  # about one reset per episode length
    row("history_push", "frame history push (ring buffer, 1 launch)", lambda: hist.push(frame, tac, reset))
    old = {"rgb": hist.rgb.clone(), "tac": hist.tactile.clone()}

    def shift():  # the history update this replaced (rl/wrappers.py before the ring buffer)
        rh = torch.cat([old["rgb"][:, 1:], frame[:, None]], 1)
        th = torch.cat([old["tac"][:, 1:], tac.float()[:, None]], 1)
        old["rgb"] = torch.where(reset[:, None, None, None, None], frame[:, None].expand_as(rh), rh)
        old["tac"] = torch.where(reset[:, None, None], tac.float()[:, None].expand_as(th), th)

    row("history_shift", "frame history shift (cat + where, before)", shift)
    old.clear()

    flops, traffic = N * encoder_flops(cfg), encoder_traffic_bytes(cfg, N)
    out["encoder_tflop_per_call"], out["encoder_modelled_gb_per_call"] = flops / 1e12, traffic / 1e9
    print(f"  encoder: {flops / 1e12:.3g} TFLOP and {traffic / 1e9:.3g} GB modelled traffic per call "
          f"(bench/guidance.py: encoder_traffic_bytes)")  # fmt: skip
    rgb, tti = hist.rgb, hist.time_index
    tac_h = hist.tactile

    def enc_row(key: str, label: str, fn) -> None:
        ms = row(key, label, fn, unit="ms / call")
        res[key + "_tflops"], res[key + "_gbps"] = flops / ms / 1e9, traffic / ms / 1e6
        print(f"  {'':50s} {flops / ms / 1e9:8.3g} TFLOP/s, {traffic / ms / 1e6:.4g} GB/s", flush=True)

    def encode():
        return prior.encode(rgb, tac_h, time_index=tti)

    ordered = hist.ordered()  # the history oldest first, as the encoder read it before the ring buffer
    enc_row("encoder_before", "encoder as before (float input, MHA)",
            lambda: _encode_before(prior, *ordered))  # fmt: skip
    cuda = device.type == "cuda"
    prior.capture_encoder(False)
    enc_row("encoder_eager", "encoder, eager (fused input, SDPA)", encode)
    if cuda:
        prior.capture_encoder(True)
        enc_row("encoder_eager_graph", "encoder, eager + CUDA graph", encode)
    if "compile" in args.encoder:
        prior.capture_encoder(False)
        t = time.perf_counter()
        prior.compile_encoder()
        encode()  # first call compiles
        res["compile_s"] = time.perf_counter() - t
        print(f"  {'torch.compile of the encoder (first call)':50s} {res['compile_s']:8.1f} s")
        enc_row("encoder_compiled", "encoder, torch.compile", encode)
        if cuda:
            prior.capture_encoder(True)
            enc_row("encoder_compiled_graph", "encoder, torch.compile + CUDA graph", encode)
    if cuda:
        z_new = prior.encode(rgb, tac_h, time_index=tti)
        z_old = _encode_before(prior, *ordered)
        res["encoder_max_abs_diff_vs_before"] = float((z_new - z_old).abs().max())
        diff = res["encoder_max_abs_diff_vs_before"]
        print(f"  {'|z - z before| max (bf16 autocast both)':50s} {diff:8.4f}")
    _set_encoder(prior, args.encoder, device)  # as the iteration runs use it


def _same_encoder(a, b) -> bool:
    """Do two priors' encoders have the same architecture (every config field the encoder reads)?"""
    keys = ("image_size", "patch", "history", "dim", "depth", "heads", "mlp_ratio", "dropout", "amp")
    return all(getattr(a.config, k) == getattr(b.config, k) for k in keys)


def _set_encoder(prior, mode: str, device) -> None:
    """Put the prior in the iteration runs' encoder mode (eager | graph | compile | compile+graph)."""
    if "compile" in mode and getattr(prior, "_compiled", None) is None:
        prior.compile_encoder()
    if "compile" not in mode:
        object.__setattr__(prior, "_compiled", None)
    prior.capture_encoder("graph" in mode)


def _runner_class():
    """The training runner as ``train/run.py`` runs it between checkpoints: ``DexOnPolicyRunner`` (sync-free
    logger) with rsl_rl's save at the end of every ``learn`` call skipped."""
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    class BenchRunner(DexOnPolicyRunner):
        def save(self, path: str, infos: dict | None = None) -> None:
            pass

    return BenchRunner


def bench_iteration(args, device, env, priors: dict, out: dict) -> None:
    """Wall time per rsl_rl iteration, PPO vs DexMani vs VT (one env, same PPO settings); their parts.

    Each run is assembled by ``rl/build.py``'s ``build`` around the shared task env and stepped by the
    training runner (``DexOnPolicyRunner``, logger on, into a temporary folder)."""
    import tempfile

    from dexmani_warp.rl.build import BuildCfg, build
    from dexmani_warp.rl.ppo import ppo_preset

    every = args.encode_every
    runs = [("ppo", 1)]
    for m in args.methods:
        if m == "dexmani":
            runs += [("dexmani", every)] + ([("dexmani", 1)] if every != 1 else [])
        elif m != "ppo":
            runs.append((m, every))
    nan_runs = [(m, e, True) for m, e in (runs[0], runs[-1])] if args.nan_check else []
    print(
        f"iteration task={args.task} hand={args.hand} envs={env.num_envs} PPO preset={args.preset} "
        f"steps/iter={ppo_preset(args.preset).num_steps_per_env} SimCfg overrides={args.sim or 'none'} "
        f"encoder={args.encoder} runner=DexOnPolicyRunner (rl/build.py)"
    )
    rows = out.setdefault("iterations", [])
    runner_cls = _runner_class()
    tp = {}  # PPO's s / iteration, per NaN-check setting
    for method, every_m, nan_check in [(m, e, False) for m, e in runs] + nan_runs:
        prior = None
        if method != "ppo":
            prior = priors.get(method)
            if prior is None:
                path = args.prior if method == "dexmani" else None
                prior, src = _prior(path, method, device)
                dex = priors.get("dexmani")
                if src == "random weights" and dex is not None and _same_encoder(prior, dex):
                    prior.encoder = dex.encoder  # timing only: the compiled encoder is reused, no recompile
                    print(f"  ({method}: random weights; its encoder is the DexMani prior's, same shapes)")
                priors[method] = prior
            _set_encoder(prior, args.encoder, device)  # also drops graphs of the previous run's buffers
        bcfg = BuildCfg(
            task=args.task, hand=args.hand, method=method, prior=None if prior is None else "frozen prior",
            preset=args.preset, device=str(device), encode_every=every_m, sim=list(args.sim),
        )  # fmt: skip
        log_dir = tempfile.TemporaryDirectory(prefix="bench_guidance_")
        built = build(bcfg, log_dir=log_dir.name, runner_cls=runner_cls, prior=prior, env=env)
        runner, wenv = built.runner, built.train_env
        runner.cfg["check_for_nan"] = nan_check
        parts = PartTimer(device)  # CUDA events on the stream: no host syncs added to the rollout
        parts.wrap(runner.alg, "update", "update")
        parts.wrap(built.env, "step", "task env.step")  # physics, sensing, rewards, resets
        if method != "ppo":
            parts.wrap(wenv, "_update_history", "vision")  # camera reset DR + render + history + encoder
            parts.wrap(wenv.camera, "render", "render")
            parts.wrap(wenv._hist, "push", "frame history")
            parts.wrap(wenv.prior, "encode", "encoder")
            if hasattr(runner.alg.actor, "bias"):
                parts.wrap(runner.alg.actor, "bias", "guidance")  # Algorithm 1 inside the actor
        t = time.perf_counter()
        runner.learn(1)  # warm-up: compile, capture, allocate
        warm = time.perf_counter() - t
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
        parts.unwrap()  # the task env (and the prior) are shared by the next run

        def rollout_step(runner=runner, wenv=wenv):  # what learn() does per control step
            with torch.inference_mode():
                obs, rew, dones, extras = wenv.step(runner.alg.act(wenv.get_observations()))
                runner.alg.process_env_step(obs, rew, dones, extras)
                runner.logger.process_env_step(rew, dones, extras)

        syncs = host_syncs(rollout_step, device)
        del runner, wenv, built
        log_dir.cleanup()
        if device.type == "cuda":
            torch.cuda.empty_cache()
        steps = calls["task env.step"]
        r = {"method": method, "encode_every": every_m, "nan_check": nan_check, "s_per_iter": td,
             "rollout_s": td - ud, "update_s": ud, "warmup_s": warm, "steps_per_iter": steps,
             "parts_s": tot, "calls_per_iter": calls,
             "host_syncs_per_step": None if syncs is None else len(syncs)}  # fmt: skip
        if method == "ppo":
            tp[nan_check] = td
        r["x_ppo"] = td / tp[nan_check]
        for k in ("render", "frame history"):
            if k in tot:
                r[f"{k.replace(' ', '_')}_ms_per_step"] = 1e3 * tot[k] / steps
        if "encoder" in tot:
            r["encoder_ms_per_call"] = 1e3 * tot["encoder"] / max(calls["encoder"], 1)
            r["encoder_ms_per_step"] = 1e3 * tot["encoder"] / steps
        rows.append(r)
        name = {"ppo": "PPO", "dexmani": "DexMani", "vt": "VT"}.get(method, method)
        nan = "; rsl_rl NaN check on" if nan_check else ""
        compiled = ", torch.compile" if "compile" in args.encoder else ""
        paper = " (the paper)" if every_m == 1 else ""
        enc = "" if method == "ppo" else f"encoder every {every_m}{compiled}{paper}; "
        tg = tot.get("guidance", 0.0)
        print(
            f"  {name:8s} {td:8.3f} s / iteration  ({r['x_ppo']:.2f}x PPO; {enc}rollout {td - ud:.3f} s, "
            f"update {ud:.3f} s; guidance {tg:.3f} s{nan})",
            flush=True,
        )
        _print_rollout_split(td - ud, tot, calls, syncs)
    _print_summary(rows)


def _print_rollout_split(rollout: float, tot: dict, calls: dict, syncs: list[str] | None) -> None:
    """Rollout parts per iteration [s] (GPU time between CUDA events); 'rest' = rollout minus the parts."""
    vision = tot.get("vision", 0.0)
    rows = [("task env.step", tot["task env.step"])]
    if vision:
        known = tot["render"] + tot["frame history"] + tot["encoder"]
        rows += [
            ("vision", vision),
            ("  render", tot["render"]),
            ("  frame history", tot["frame history"]),
            ("  encoder", tot["encoder"]),
            ("  camera reset DR", vision - known),
        ]
    if "guidance" in tot:
        rows.append(("guidance", tot["guidance"]))
    known = tot["task env.step"] + vision + tot.get("guidance", 0.0)
    rows.append(("rest (policy, storage, obs)", rollout - known))
    for name, sec in rows:
        key = name.strip()
        c = f" ({calls[key]:.0f} calls)" if key in calls else ""
        print(f"      {name:28s} {sec:7.3f} s{c}", flush=True)
    if syncs is not None:  # CUDA only
        print(f"      host syncs in one rollout step (torch): {len(syncs)} {syncs[:3]}", flush=True)


def _print_summary(rows: list[dict]) -> None:
    """The issue's figures: s / iteration and x PPO per run, render and encoder ms per control step."""
    print("summary (without rsl_rl's NaN check)")
    for r in rows:
        if r["nan_check"]:
            continue
        label = r["method"] + ("" if r["method"] == "ppo" else f", z every {r['encode_every']}")
        extra = ""
        if "render_ms_per_step" in r:
            extra = (
                f"; render {r['render_ms_per_step']:.2f} ms / step, frame history "
                f"{r['frame_history_ms_per_step']:.2f} ms / step, encoder {r['encoder_ms_per_call']:.2f} "
                f"ms / call = {r['encoder_ms_per_step']:.2f} ms / step"
            )
        x = f"{r['s_per_iter']:7.3f} s / iteration = {r['x_ppo']:.2f}x PPO"
        print(f"  {label:18s} {x}{extra}", flush=True)


def _versions(device) -> dict:
    from importlib.metadata import version

    import newton
    import warp as wp

    return {
        "device": torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU",
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "warp": wp.__version__,
        "newton": newton.__version__,
        "rsl_rl": version("rsl-rl-lib"),
    }


def main(argv=None) -> None:
    from dexmani_warp.cli import add_device, add_num_envs

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    cuda = torch.cuda.is_available()
    add_num_envs(ap, 8192, "of the guidance benchmark (0 = skip)", aliases=("--envs",))
    ap.add_argument("--candidates", type=int, default=8, help="K perturbed candidates (+ a0)")
    ap.add_argument("--hand", default="leap")
    ap.add_argument("--task", default="cap", help="task of the vision and iteration benchmarks")
    ap.add_argument("--prior", default=None, help="frozen DexMani prior .pt (default: shipped, else random)")
    add_device(ap, resolve=True)
    ap.add_argument("--steps", type=int, default=20, help="timed repetitions (median reported)")
    ap.add_argument("--vision-envs", type=int, default=0, help="envs for the vision benchmark (0 = skip)")
    ap.add_argument("--sensor", action="store_true", help="also time the SensorCamera backend (before)")
    ap.add_argument(
        "--render-orders",
        nargs="*",
        default=[],
        help="with --sensor: also time SensorCamera's raytrace in these CameraConfig.render_order values\n"
        "(view, tiled; each compiles another render kernel)",
    )
    ap.add_argument("--iterations", type=int, default=0, help="timed rsl_rl iterations per run (0 = skip)")
    ap.add_argument(
        "--iter-envs",
        type=int,
        default=8192,
        help="envs of the iteration benchmark (one env if = --vision-envs)",
    )
    ap.add_argument(
        "--methods", nargs="*", default=["dexmani", "vt"], help="methods timed against PPO (dexmani, vt, ...)"
    )
    ap.add_argument(
        "--encode-every",
        type=int,
        default=4,
        help="z every N steps in the iteration runs (DexMani also runs at 1, the paper's setting)",
    )
    ap.add_argument(
        "--encoder",
        choices=["eager", "graph", "compile", "compile+graph"],
        default="compile+graph" if cuda else "eager",
        help="encoder path of the iteration runs (default: training's: compile+graph on CUDA, eager on CPU)",
    )
    ap.add_argument(
        "--nan-check",
        action="store_true",
        help="also time PPO and the last run with rsl_rl's per-step NaN check on (host syncs)",
    )
    ap.add_argument(
        "--preset", default="throughput", help="PPO preset of the iteration benchmark (rl/ppo.py)"
    )
    ap.add_argument(
        "--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides of the task env"
    )
    ap.add_argument("--json", default=None, help="write every figure, device and versions to this file")
    args = ap.parse_args(argv)
    torch.set_num_threads(1) if args.device == "cpu" else None
    device = torch.device(args.device)
    out = {"versions": _versions(device), "args": vars(args)}
    libs = "  ".join(f"{k} {v}" for k, v in out["versions"].items() if k != "device")
    print(f"device: {out['versions']['device']}  {libs}")
    run = _timer(device)
    env, priors = None, {}
    if args.vision_envs > 0 or args.iterations > 0:
        from dexmani_warp.tasks import make_env
        from dexmani_warp.tasks.cfg import sim_cfg_from_strings

        n = args.vision_envs if args.vision_envs > 0 else args.iter_envs
        sim = sim_cfg_from_strings(args.sim)
        env = make_env(args.task, args.hand, num_envs=n, device=str(device), sim=sim)
    if args.vision_envs > 0:  # made outside inference mode: the iteration runs use it too
        priors["dexmani"], src = _prior(args.prior, "dexmani", device)
    with torch.inference_mode():
        if args.num_envs > 0:
            bench_guidance(args, device, run, out)
        if args.vision_envs > 0:
            bench_vision(args, device, run, env, priors["dexmani"], src, out)
    if args.iterations > 0:
        if env.num_envs != args.iter_envs:
            from dexmani_warp.tasks import make_env
            from dexmani_warp.tasks.cfg import sim_cfg_from_strings

            del env
            env = make_env(
                args.task, args.hand, num_envs=args.iter_envs, device=str(device),
                sim=sim_cfg_from_strings(args.sim),
            )  # fmt: skip
        bench_iteration(args, device, env, priors, out)
    if args.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(args.json, out, indent=1)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    import sys

    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

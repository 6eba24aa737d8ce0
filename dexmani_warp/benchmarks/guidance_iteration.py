"""Seconds per rsl_rl iteration of PPO, DexMani and VT (``bench/guidance.py --iterations``): one env, the
same PPO settings, each assembled by ``dexmani_warp.rl.build`` as ``train/run.py`` assembles it and run by
the training runner ``DexOnPolicyRunner`` (logger on, no checkpoint writes), with each run's rollout split
from CUDA events around the task env.step, render, frame history, encoder and guidance calls."""

from __future__ import annotations

import time

import torch

from dexmani_warp.benchmarks.timing import PartTimer, host_syncs


class Progress:
    """What the guidance benchmark reports as it measures (every figure is also in its result); these
    methods do nothing, ``bench/guidance.py`` prints them."""

    def device(self, versions: dict) -> None: ...
    def guidance_header(self, hand: str, dofs: int, envs: int, candidates: int, prior: str, z_dim: int,
                        energy_hidden: int) -> None: ...  # fmt: skip
    def guidance_part(self, name: str, ms: float) -> None: ...
    def guidance_syncs(self, verdict: str) -> None: ...
    def vision_header(self, task: str, hand: str, envs: int, image: int, history: int,
                      prior: str) -> None: ...  # fmt: skip
    def vision_row(self, label: str, value: float, unit: str) -> None: ...
    def encoder_cost(self, flops: float, traffic: float) -> None: ...
    def encoder_rate(self, tflops: float, gbps: float) -> None: ...
    def compile_time(self, seconds: float) -> None: ...
    def encoder_diff(self, diff: float) -> None: ...
    def iteration_header(self, args, envs: int, steps_per_iter: int) -> None: ...
    def shared_encoder(self, method: str) -> None: ...
    def iteration_run(self, row: dict, args, syncs: list[str] | None) -> None: ...
    def summary(self, rows: list[dict]) -> None: ...


def load_prior(path: str | None, variant: str, device):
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


def same_encoder(a, b) -> bool:
    """Do two priors' encoders have the same architecture (every config field the encoder reads)?"""
    keys = ("image_size", "patch", "history", "dim", "depth", "heads", "mlp_ratio", "dropout", "amp")
    return all(getattr(a.config, k) == getattr(b.config, k) for k in keys)


def set_encoder(prior, mode: str, device) -> None:
    """Put the prior in the iteration runs' encoder mode (eager | graph | compile | compile+graph)."""
    if "compile" in mode and getattr(prior, "_compiled", None) is None:
        prior.compile_encoder()
    if "compile" not in mode:
        object.__setattr__(prior, "_compiled", None)
    prior.capture_encoder("graph" in mode)


def runner_class():
    """The training runner as ``train/run.py`` runs it between checkpoints: ``DexOnPolicyRunner`` (sync-free
    logger) with rsl_rl's save at the end of every ``learn`` call skipped."""
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    class BenchRunner(DexOnPolicyRunner):
        def save(self, path: str, infos: dict | None = None) -> None:
            pass

    return BenchRunner


def bench_iteration(args, device, env, priors: dict, out: dict, show: Progress | None = None) -> None:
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
    show = show or Progress()
    show.iteration_header(args, env.num_envs, ppo_preset(args.preset).num_steps_per_env)
    rows = out.setdefault("iterations", [])
    runner_cls = runner_class()
    tp = {}  # PPO's s / iteration, per NaN-check setting
    for method, every_m, nan_check in [(m, e, False) for m, e in runs] + nan_runs:
        prior = None
        if method != "ppo":
            prior = priors.get(method)
            if prior is None:
                path = args.prior if method == "dexmani" else None
                prior, src = load_prior(path, method, device)
                dex = priors.get("dexmani")
                if src == "random weights" and dex is not None and same_encoder(prior, dex):
                    prior.encoder = dex.encoder  # timing only: the compiled encoder is reused, no recompile
                    show.shared_encoder(method)
                priors[method] = prior
            set_encoder(prior, args.encoder, device)  # also drops graphs of the previous run's buffers
        bcfg = BuildCfg(
            task=args.task, hand=args.hand, method=method, prior=None if prior is None else "frozen prior",
            preset=args.preset, device=str(device), encode_every=every_m,
            env=[f"sim.{s}" for s in args.sim],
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
        r["rollout_split"] = rollout_split(td - ud, tot)
        rows.append(r)
        show.iteration_run(r, args, syncs)
    show.summary(rows)


def rollout_split(rollout: float, tot: dict) -> list[tuple[str, float]]:
    """Rollout parts per iteration [s] (GPU time between CUDA events); 'rest' = rollout minus the parts.
    Sub-parts of vision are indented by two spaces."""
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
    return rows

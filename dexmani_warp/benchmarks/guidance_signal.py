"""The guidance's signal on exactly replicated states (``bench/guidance_signal.py``; the protocol is in its
docstring): ``probe`` returns the figures (mean, sem, n per score) and the used states' arrays,
``signal_row`` the one row of the measurement record."""

from __future__ import annotations

import os
import time

import numpy as np
import torch

from dexmani_warp.benchmarks.stats import mean_sem
from dexmani_warp.prior.frozen import file_sha256
from dexmani_warp.registry import task_spec

SCORES = ("energy_target", "energy_local", "energy_local_flipped_d", "energy_local_other_z")
SCORES += ("energy_local_other_m", "greedy_m_target", "greedy_m_local", "random", "kinematic")
SCORES += ("realized_contacts",)
FIGURES = tuple(f"{k}_{f}" for k in SCORES for f in ("spearman", "gain_vs_mean", "gain_vs_random"))
FIGURES += ("spread", "best_gain_vs_mean")
MAX_REPLICA_SPREAD = 1e-4  # [rad] the probe's own check: replicas given one action turn the object alike


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


#: methods whose checkpoints make the probe's states: PPO's actor, or DexMani's base + residual, whose
#: observations carry its own guidance bias (on the probe's env, with the checkpoint's guidance settings)
POLICY_METHODS = ("ppo", "dexmani")


def checkpoint_cfg(checkpoint: str, device: str):
    """-> (BuildCfg, checkpoint dict) of a PPO or DexMani checkpoint (``train/run.py``'s checkpoint.pt)."""
    from dexmani_warp.rl.build import checkpoint_build_cfg
    from dexmani_warp.rl.runner import read_checkpoint

    ckpt = read_checkpoint(checkpoint)
    cfg = checkpoint_build_cfg(checkpoint, ckpt.get("infos") or {}, device=device, compile_encoder=False)
    if cfg.method not in POLICY_METHODS:
        raise ValueError(
            f"--checkpoint {checkpoint}: a {cfg.method} checkpoint "
            f"(the probe takes {', '.join(POLICY_METHODS)})"
        )
    return cfg, ckpt


def load_policy(cfg, ckpt: dict, env, device: str):
    """-> (mean action of the checkpoint, the env it acts on). PPO: its actor on ``env``'s observations
    (actor only: the probe's env may give the critic other inputs than training did). DexMani: the
    checkpoint's method wrapper around ``env`` (``rl.build.build``: frame history, z, m_t, its guidance
    bias) and its base + residual actor; the probe then steps the wrapper when the policy acts."""
    from dexmani_warp.rl.build import build

    built = build(cfg, env=env)  # DexMani: the checkpoint's own prior and guidance settings
    runner, acting = built.runner, built.train_env  # PPO: the task env itself
    runner.alg.load(ckpt, {"actor": True}, True)
    return runner.get_inference_policy(device=device), acting


def resolve_source(args) -> tuple:
    """The probe's task, hand and env settings: a checkpoint's own (its recorded protocol, env and sim
    overrides), or ``--task`` / ``--hand`` / ``--protocol`` (cap, leap, default) for random actions.
    -> (cfg, ckpt)."""
    if not args.checkpoint:
        args.task, args.hand = args.task or "cap", args.hand or "leap"
        args.protocol = args.protocol or "default"
        return None, None
    cfg, ckpt = checkpoint_cfg(args.checkpoint, args.device)
    for name in ("task", "hand", "protocol"):
        given, trained = getattr(args, name), getattr(cfg, name)
        if given is not None and given != trained:
            raise ValueError(f"--{name} {given}: the checkpoint {args.checkpoint} was trained with {trained}")
        setattr(args, name, trained)
    return cfg, ckpt


def object_groups(world_object: np.ndarray, size: int, groups: int) -> np.ndarray:
    """[G, size] world indices: up to ``groups`` groups of ``size`` worlds holding one object each, taken
    round-robin over the objects (so every object is probed). ValueError when there are fewer."""
    per_obj = [np.flatnonzero(world_object == o) for o in np.unique(world_object)]
    chunks = [[w[i * size : (i + 1) * size] for i in range(len(w) // size)] for w in per_obj]
    out = []
    for i in range(max(len(c) for c in chunks)):
        out += [c[i] for c in chunks if i < len(c)]
    if len(out) < groups:
        raise ValueError(f"--groups {groups}: the worlds hold only {len(out)} groups of {size} of one object")
    return np.stack(out[:groups])


def contact_turn(p: torch.Tensor, dp: torch.Tensor, active: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
    """Least-squares turn rate about d of the touching points p [..., 5, 3] moved by dp [..., 5, 3], about
    their centroid: sum_i (d x r_i) . dp_i / sum_i |d x r_i|^2 over the fingers in ``active`` [..., 5]
    (rad per unit of dp; 0 with fewer than two)."""
    w = active.to(p.dtype)[..., None]
    c = (p * w).sum(-2, keepdim=True) / w.sum(-2, keepdim=True).clamp_min(1.0)
    t = torch.cross(d[..., None, :].expand_as(p), p - c, dim=-1) * w
    return (t * dp).sum((-1, -2)) / (t * t).sum((-1, -2)).clamp_min(1e-12)


@torch.inference_mode()
def probe(args) -> tuple[dict, dict]:
    """-> (figures, per-state arrays) of the probe (module docstring)."""
    from dataclasses import replace

    from dexmani_warp.prior.frozen import load_frozen_prior
    from dexmani_warp.rl.build import BuildCfg, wrap_for_method
    from dexmani_warp.rl.guidance import Guidance, GuidanceContext
    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import ObsCfg, task_overrides

    device = args.device
    cfg, ckpt = resolve_source(args)
    # the scoring wrapper (camera, frame history, encoder: the z of every probed state) and the guidance
    # settings the scores use: DexMani with the energy guidance on the probe's env, as train/run.py builds it
    # (BuildCfg's defaults; the guidance of the checkpoint's own policy, if any, is load_policy's)
    scoring = BuildCfg(task=args.task, hand=args.hand, method="dexmani", prior=args.prior, device=device,
                       seed=args.seed, compile_encoder=False)  # fmt: skip
    base = scoring.guidance_cfg()
    C, G = base.num_candidates + 1, args.groups + 1  # + the check group
    kw = cfg.env_overrides() if cfg is not None else task_overrides([], args.protocol)
    kw["obs"] = ObsCfg(**{**vars(kw.get("obs", ObsCfg())), "tactile_model": args.tactile_model})
    from dexmani_warp.objects.loader import load_manifest

    entries = load_manifest(task_spec(args.task).objects, "seen", kw.get("objects_root") or None)
    n_obj = len([e for e in entries if not kw.get("objects") or e.name in kw["objects"]])
    N = -(-G // n_obj) * C * n_obj  # whole groups of C worlds per object
    env = make_env(args.task, args.hand, N, device, seed=args.seed, **kw)
    prior = load_frozen_prior(args.prior, expect_variant="dexmani", device=device)
    wenv, runner_cfg = wrap_for_method(scoring, env, prior)
    kin, to_target = runner_cfg["actor"]["guidance"].kinematics, env.action_to_target

    def guidance(mode: str, displacement: str) -> Guidance:
        gcfg = replace(base, mode=mode, displacement=displacement, local_travel=args.local_travel)
        return Guidance(gcfg, prior if mode == "energy" else None, kin, to_target)

    g_target, g_local = guidance("energy", "target"), guidance("energy", "local")
    m_target, m_local = guidance("greedy-m", "target"), guidance("greedy-m", "local")
    groups = torch.as_tensor(object_groups(env.world_object.cpu().numpy(), C, G), device=device)
    check, probed = groups[0], groups[1:]
    A, S = env.num_actions, args.groups
    policy, acting = load_policy(cfg, ckpt, env, device) if cfg is not None else (None, env)
    gen = torch.Generator(device=device).manual_seed(args.seed)
    noise = env.cfg.action_noise

    # a DexMani policy's output is rsl_rl's action (a0, Δa, ...) that its wrapper executes as a0 + λ Δa
    executed = getattr(acting, "executed_action", lambda u: u.clamp(-1, 1))

    def policy_output() -> torch.Tensor:
        if policy is None:
            return (args.action_std * torch.randn(N, A, device=device, generator=gen)).clamp(-1, 1)
        return policy(acting.get_observations())

    def act() -> torch.Tensor:
        """[N, A] the action the policy executes now, in [-1, 1]."""
        return executed(policy_output())

    t_start = time.time()
    for _ in range(args.warmup):
        acting.step(policy_output())
    rows = {f: [] for f in FIGURES}
    keep: dict[str, list] = {}
    spread, rounds, active_all, contacts_all = 0.0, 0, [], []
    for r in range(args.rounds):
        enough = env.tactile.sum(-1) >= base.min_contacts  # [N]
        active_all.append(enough.float().mean().item())
        contacts_all.append(env.tactile.float().sum(-1).mean().item())
        first = torch.where(enough[groups].any(-1), enough[groups].float().argmax(-1), 0)
        src = groups.gather(1, first[:, None])  # [G, 1]
        wenv._update_history(torch.ones(N, dtype=torch.bool, device=device))  # z of the current frame
        env.replicate_worlds(src.expand(-1, C).reshape(-1), groups.reshape(-1))
        wenv._z[groups.reshape(-1)] = wenv._z[src.expand(-1, C).reshape(-1)]
        a_all = act()
        s = src[1:, 0]
        ctx = GuidanceContext(env.joint_q[s], env.fingertip_pos[s], env.fingertip_jac[s], env.tactile[s],
                              env.m_t[s], env.task_axis[s], wenv._z[s])  # fmt: skip
        a0 = a_all[s]
        cand = g_target.sample_candidates(a0)  # [S, C, A], index 0 = a0
        roll = torch.roll(torch.arange(S, device=device), 1)
        sc = {}
        sc["energy_target"], valid_t, v_t = g_target.score(ctx, cand)
        sc["energy_local"], valid, v_l = g_local.score(ctx, cand)
        for name, c2 in (("flipped_d", replace(ctx, d=-ctx.d)), ("other_z", replace(ctx, z=ctx.z[roll])),
                         ("other_m", replace(ctx, m=ctx.m[roll]))):  # fmt: skip
            sc[f"energy_local_{name}"] = torch.where(valid, g_local.score(c2, cand)[0], torch.inf)
        sc["greedy_m_target"] = torch.where(valid_t, m_target.score(ctx, cand)[0], torch.inf)
        sc["greedy_m_local"] = torch.where(valid, m_local.score(ctx, cand)[0], torch.inf)
        sc["random"] = torch.where(valid, torch.rand(S, C, device=device, generator=gen), torch.inf)
        u = to_target(cand) - ctx.q[:, None]
        Ju = (ctx.J[:, None] @ u[:, :, None, :, None])[..., 0]  # [S, C, 5, 3] m
        touch, axis = ctx.active[:, None].expand(-1, C, -1), ctx.d[:, None].expand(-1, C, -1)
        sc["kinematic"] = -contact_turn(ctx.p[:, None].expand_as(Ju), Ju, touch, axis)
        actions = a_all.clone()
        actions[probed.reshape(-1)] = cand.reshape(-1, A)
        actions[check] = a_all[src[0, 0]]
        theta0, p0 = env.theta.clone(), env.fingertip_pos.clone()
        alive = torch.ones(N, dtype=torch.bool, device=device)
        env.cfg.action_noise = 0.0
        for _ in range(args.k_steps):
            _, _, dones, _ = env.step(actions)
            alive &= ~dones.bool()
        env.cfg.action_noise = noise
        dtheta = env.theta - theta0
        if bool(alive[check].all()):
            spread = max(spread, float(dtheta[check].max() - dtheta[check].min()))
        dp_real = (env.fingertip_pos - p0)[probed]  # [S, C, 5, 3]
        sc["realized_contacts"] = -contact_turn(ctx.p[:, None].expand_as(dp_real), dp_real, touch, axis)
        dt = dtheta[probed].cpu().numpy()
        ok = (valid.any(-1) & alive[probed].all(-1)).cpu().numpy()
        ok &= ctx.active.sum(-1).cpu().numpy() >= base.min_contacts
        V = valid.cpu().numpy()
        scn = {k: v.cpu().numpy() for k, v in sc.items()}
        for i in np.flatnonzero(ok):
            idx = np.flatnonzero(V[i])
            if idx.size < 3:
                ok[i] = False
                continue
            rand_pick = idx[np.argmin(scn["random"][i, idx])]
            for k, v in scn.items():
                pick = idx[np.argmin(v[i, idx])]
                rows[f"{k}_spearman"].append(_spearman(-v[i, idx], dt[i, idx]))
                rows[f"{k}_gain_vs_mean"].append(dt[i, pick] - dt[i, idx].mean())
                rows[f"{k}_gain_vs_random"].append(dt[i, pick] - dt[i, rand_pick])
            rows["spread"].append(dt[i, idx].std())
            rows["best_gain_vs_mean"].append(dt[i, idx].max() - dt[i, idx].mean())
        kept = torch.as_tensor(ok, device=device)
        if bool(kept.any()):
            arrays = {
                "object": env.world_object[s], "group": torch.arange(1, G, device=device), "round":
                torch.full((S,), r, device=device), "dtheta": dtheta[probed], "valid": valid, "valid_target":
                valid_t, "xi": cand - a0[:, None], "a0": a0, "q": ctx.q, "m": ctx.m, "d": ctx.d, "active":
                ctx.active, "p": ctx.p, "Ju": Ju, "v_target": v_t, "v_local": v_l, "dp_real": dp_real,
                **{f"score_{k}": v for k, v in sc.items()},
            }  # fmt: skip
            for k, v in arrays.items():
                keep.setdefault(k, []).append(v[kept].cpu().numpy())
        rounds = r + 1
        if len(rows["spread"]) >= args.min_states or time.time() - t_start > 60.0 * args.max_minutes:
            break
        for _ in range(args.gap):
            acting.step(policy_output())
    states = {k: np.concatenate(v) for k, v in keep.items()}
    result = {k: mean_sem(v) for k, v in rows.items()}
    result.update(
        groups=S, rounds=rounds, states_used=len(rows["spread"]), replica_spread=spread,
        active_share=float(np.mean(active_all)), contacts_mean=float(np.mean(contacts_all)),
        worlds=N, phantom_rate=env.pop_episode_stats()["phantom_rate"],
        policy=cfg.method if cfg is not None else "random",
    )  # fmt: skip
    return result, states


def _shown(path: str) -> str:
    """``path`` relative to the working directory where it lies inside it (no machine's paths in a record)."""
    rel = os.path.relpath(os.path.abspath(path))
    return path if rel.startswith("..") else rel


def with_meta(args, res: dict, seconds: float) -> dict:
    """The probe's figures with the device, versions and settings (what ``--json`` writes)."""
    import newton
    import warp as wp

    dev = torch.cuda.get_device_name() if str(args.device).startswith("cuda") else "cpu"
    settings = {**vars(args), "prior": _shown(args.prior)}
    if args.checkpoint:
        settings["checkpoint"] = _shown(args.checkpoint)
    meta = {"device": dev, "torch": torch.__version__, "warp": wp.__version__, "newton": newton.__version__,
            "settings": settings, "seconds": round(seconds, 1),
            "prior_sha256": file_sha256(args.prior)}  # fmt: skip
    return {**meta, **res}


def _states_from(j: dict) -> str:
    """What made the probe's states: "checkpoint" (PPO), "dexmani checkpoint" or "random (std s)"."""
    s = j["settings"]
    if not s.get("checkpoint"):
        return f"random (std {s['action_std']})"
    return "checkpoint" if j.get("policy", "ppo") == "ppo" else f"{j['policy']} checkpoint"


def signal_row(j: dict) -> dict:
    """One figure row of a probe's figures (``with_meta``): its settings and, per score, Spearman(-S, Δθ) and
    the gains of its pick [rad] (mean and sem)."""
    s = j["settings"]
    row = {
        "task": s["task"],
        "hand": s["hand"],
        "protocol": s["protocol"],
        "states_from": _states_from(j),
        "prior": s["prior"],
        "prior_sha256": j.get("prior_sha256"),
        "tactile_model": s["tactile_model"],
        "local_travel": s["local_travel"],
        "groups": j["groups"],
        "rounds": j["rounds"],
        "states_used": j["states_used"],
        "active_share": j["active_share"],
        "contacts_mean": j["contacts_mean"],
        "replica_spread": j["replica_spread"],
        "phantom_rate": j["phantom_rate"],
        "spread": j["spread"]["mean"],
        "best_gain_vs_mean": j["best_gain_vs_mean"]["mean"],
        "best_gain_vs_mean_sem": j["best_gain_vs_mean"]["sem"],
    }
    for k in SCORES:
        for f in ("spearman", "gain_vs_mean", "gain_vs_random"):
            row[f"{k}_{f}"] = j[f"{k}_{f}"]["mean"]
            row[f"{k}_{f}_sem"] = j[f"{k}_{f}"]["sem"]
    return row

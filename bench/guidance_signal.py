"""Does the guidance point where the object turns? A probe of the prior's signal on the robot.

    python bench/guidance_signal.py --checkpoint runs/cap_leap_ppo/checkpoint.pt --task cap --hand leap
    python bench/guidance_signal.py --random --device cpu --states 4 --warmup 5       # tiny CPU check

States: ``--states`` S worlds run a policy (a PPO checkpoint's mean action, or random actions N(0, s^2),
s = --action-std) for ``--warmup`` control steps. Then each state is replicated into its K+1 = 9 candidate
worlds (S x 9 worlds in all; each group of 9 worlds copies its first world's simulator, task and camera
state), the guidance
scores the candidates a_k = a0 + xi_k of the state (a0 = the policy's action), world k executes candidate k
for ``--k-steps`` control steps, and the object's turn Δθ of each candidate is measured.

Per state with a bias (>= 2 sensed contacts and >= 3 valid candidates), reported as mean ± standard error,
for each score S (lower = preferred): ``energy`` (the prior, as in training), the energy with one link of
its context replaced (``energy_flipped_d``: -d; ``energy_other_z`` / ``energy_other_m``: another state's z
or m_t), ``greedy_m`` (max d^T M^-1 d), ``random``, and ``energy_realized``: the energy of the change of m
each candidate actually made (its realized joints after the k steps, the state's contact set held), which is
known only afterwards and separates the candidate's predicted Δm from the energy as the link that breaks;
``energy_reach``: the energy of the change predicted for the displacement u = q_tar - q scaled by ``reach``,
the share of u the joints covered in the k steps (the median over candidates; the guidance's prediction
takes the whole of u, as the paper's Eq. 9):

- ``<S>_spearman``: rank correlation of -S with Δθ over the valid candidates
- ``<S>_gain_vs_mean`` / ``<S>_gain_vs_a0``: Δθ of the candidate S picks minus the mean Δθ of the valid
  candidates / minus Δθ of a0 itself [rad]
- ``spread``: std of Δθ over a state's candidates; ``best_gain_vs_mean``: what an oracle would gain [rad]
- ``dm_cosine``: cosine between each candidate's predicted and realized change of m (mean over candidates);
  ``dm_cosine_reach`` the same for the reach-scaled prediction; ``reach``: the share itself
- ``tip_cosine_contact`` / ``tip_cosine_free``: cosine between a fingertip's predicted move J u and its
  realized move, over the fingers in contact / the free fingers; ``tip_ratio_*``: realized over predicted
  length (median), i.e. how far the object lets a finger go
- ``active_share``: states with a bias at all; ``bias_at_clip_share``: of those, |b| at its b_max clip

The prior (``--prior``) and the tactile sensor model (``--tactile-model``) are options, so the same states
can be probed with an older prior or sensor. Writes ``--json`` with device, versions and settings.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import torch
from stats import mean_sem  # bench/stats.py (on sys.path when run as a script)

from dexmani_warp.prior.frozen import file_sha256

SCORES = ("energy", "energy_flipped_d", "energy_other_z", "energy_other_m", "greedy_m", "random")
SCORES += ("energy_realized", "energy_reach")  # realized: known only after the candidates ran
FIGURES = tuple(f"{k}_{f}" for k in SCORES for f in ("spearman", "gain_vs_mean", "gain_vs_a0"))
TIP_FIGURES = ("tip_cosine_contact", "tip_cosine_free", "tip_ratio_contact", "tip_ratio_free")
FIGURES += ("spread", "best_gain_vs_mean", "dm_cosine", "dm_cosine_reach", *TIP_FIGURES)


def _copy_rows(obj, src: torch.Tensor, dst: torch.Tensor, n: int) -> None:
    """Copy rows src -> dst of every [n, ...] tensor attribute of ``obj`` (simulator views included)."""
    for name, v in vars(obj).items():
        if isinstance(v, torch.Tensor) and v.dim() >= 1 and v.shape[0] == n and name != "task_axis":
            v[dst] = v[src]


def replicate_states(env, wenv, src: torch.Tensor, dst: torch.Tensor) -> None:
    """Worlds ``dst`` take the full state of worlds ``src`` (joints, targets, task and sensing buffers,
    warm start, frame history and z) and the kinematics are recomputed."""
    import newton

    n = env.num_envs
    _copy_rows(env, src, dst, n)
    env.forces.normal[dst] = env.forces.normal[src]
    newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
    env.kin.update(env.state)
    for name in ("_rgb_hist", "_tac_hist", "_z"):
        v = getattr(wenv, name, None)
        if v is not None:
            v[dst] = v[src]


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


def checkpoint_cfg(checkpoint: str, device: str):
    """-> (BuildCfg, checkpoint dict) of a PPO checkpoint (``train/run.py``'s checkpoint.pt)."""
    from dexmani_warp.rl.build import checkpoint_build_cfg
    from dexmani_warp.rl.runner import read_checkpoint

    ckpt = read_checkpoint(checkpoint)
    cfg = checkpoint_build_cfg(checkpoint, ckpt.get("infos") or {}, device=device)
    if cfg.method != "ppo":
        raise ValueError(f"--checkpoint {checkpoint}: a {cfg.method} checkpoint (the probe takes PPO states)")
    return cfg, ckpt


def load_policy(cfg, ckpt: dict, env, device: str):
    """Mean action of a PPO checkpoint on ``env``'s observations (its actor only: the probe's env may give
    the critic other inputs than training did)."""
    from rsl_rl.runners import OnPolicyRunner

    runner = OnPolicyRunner(env, cfg.ppo().to_runner_cfg(run_name="probe"), log_dir=None, device=device)
    runner.alg.load(ckpt, {"actor": True}, True)
    return runner.get_inference_policy(device=device)


def resolve_source(args) -> tuple:
    """The probe's task, hand and env settings: a checkpoint's own (its protocol, env and sim overrides),
    or ``--task`` / ``--hand`` / ``--protocol`` (cap, leap, default) for random actions. -> (cfg, ckpt)."""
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


@torch.inference_mode()
def probe(args) -> dict:
    from dexmani_warp.tasks import make_env
    from dexmani_warp.tasks.cfg import ObsCfg

    from dexmani_warp.prior.frozen import load_frozen_prior
    from dexmani_warp.rl.guidance import Guidance, GuidanceConfig, unpack_context
    from dexmani_warp.rl.methods import MethodConfig, build_method

    device = args.device
    gcfg = GuidanceConfig(seed=args.seed)
    C = gcfg.num_candidates + 1
    S, N = args.states, args.states * C
    from dexmani_warp.tasks.cfg import task_overrides

    cfg, ckpt = resolve_source(args)
    kw = cfg.env_overrides() if cfg is not None else task_overrides([], args.protocol)
    kw["obs"] = ObsCfg(**{**vars(kw.get("obs", ObsCfg())), "tactile_model": args.tactile_model})
    env = make_env(args.task, args.hand, N, device, seed=args.seed, **kw)
    prior = load_frozen_prior(args.prior, expect_variant="dexmani", device=device)
    wenv, runner_cfg = build_method("dexmani", env, prior, MethodConfig(guidance=gcfg))
    guid: Guidance = runner_cfg["actor"]["guidance"]
    greedy = Guidance(GuidanceConfig(mode="greedy-m", seed=args.seed), None, guid.kinematics,
                      guid.action_to_target)  # fmt: skip
    A = env.num_actions
    policy = load_policy(cfg, ckpt, env, device) if cfg is not None else None
    gen = torch.Generator(device=device).manual_seed(args.seed)

    def act(obs) -> torch.Tensor:
        if policy is None:
            return (args.action_std * torch.randn(N, A, device=device, generator=gen)).clamp(-1, 1)
        return policy(obs).clamp(-1, 1)

    def step(a: torch.Tensor):
        u = torch.cat([a, torch.zeros(N, 2 * A, device=device)], -1)  # residual [a0, Δa = 0, b]
        return wenv.step(u)

    obs = wenv.get_observations()
    for _ in range(args.warmup):
        obs, _, _, _ = step(act(obs))
    a0 = act(obs)
    src_of = torch.arange(N, device=device) // C * C  # each world's group source
    replicate_states(env, wenv, src_of, torch.arange(N, device=device))
    src = torch.arange(S, device=device) * C
    D = wenv.num_dofs
    ctx = unpack_context(obs["guidance"][src], D, obs["manip"][src], obs["z"][src])
    out = guid(ctx, a0[src])
    cand = out.candidates  # [S, C, A], index 0 = a0
    scores = {"energy": out.score}  # lower = preferred, +inf where invalid
    q_tar = guid.action_to_target(cand)
    _, v_hat, _ = guid._descriptor_change(ctx, q_tar)
    roll = torch.roll(torch.arange(S, device=device), 1)  # another state's context (S > 1)

    def energy_with(z=None, m=None, d=None):
        z, m, d = (ctx.z if z is None else z), (ctx.m if m is None else m), (ctx.d if d is None else d)
        e = prior.energy(v_hat, z, m, d)
        return torch.where(out.valid, e.float(), torch.inf)

    # one link of the context at a time: the energy's choice should change when its context is wrong
    scores["energy_flipped_d"] = energy_with(d=-ctx.d)
    scores["energy_other_z"] = energy_with(z=ctx.z[roll])
    scores["energy_other_m"] = energy_with(m=ctx.m[roll])
    scores["greedy_m"] = torch.where(out.valid, greedy.score(ctx, cand)[0], torch.inf)
    scores["random"] = torch.where(out.valid, torch.rand(S, C, device=device, generator=gen), torch.inf)
    theta0 = env.theta.clone()
    alive = torch.ones(N, dtype=torch.bool, device=device)
    for _ in range(args.k_steps):
        obs, _, dones, _ = step(cand.reshape(N, A))
        alive &= ~dones.bool()
    # the change each candidate made: its realized joints, under the state's contact set (as the guidance's)
    after = unpack_context(obs["guidance"], D, obs["manip"], None)
    q_real = after.q.reshape(S, C, D)
    _, v_real, real_ok = guid._descriptor_change(ctx, q_real)
    e_real = prior.energy(v_real, ctx.z, ctx.m, ctx.d).float()
    scores["energy_realized"] = torch.where(out.valid & real_ok, e_real, torch.inf)  # no change made: last
    # the commanded displacement u = q_tar - q scaled to the share of it the joints covered in the k steps
    # (one scalar per probe: the median projection over the valid candidates of the states with a bias)
    du_cmd, du_real = q_tar - ctx.q[:, None], q_real - ctx.q[:, None]
    share = (du_real * du_cmd).sum(-1) / (du_cmd * du_cmd).sum(-1).clamp_min(1e-12)
    with_bias = out.valid & out.has_guidance[:, None]
    reach = float(share[with_bias].median().clamp(1e-3, 1.0)) if bool(with_bias.any()) else 1.0
    _, v_reach, reach_ok = guid._descriptor_change(ctx, ctx.q[:, None] + reach * du_cmd)
    e_reach = prior.energy(v_reach, ctx.z, ctx.m, ctx.d).float()
    scores["energy_reach"] = torch.where(out.valid & reach_ok, e_reach, torch.inf)
    cos = (v_hat * v_real).sum(-1).cpu().numpy()
    cos_reach = (v_reach * v_real).sum(-1).cpu().numpy()
    # where the prediction goes wrong: each fingertip's predicted move J u against its realized move, for the
    # fingers in contact and the free ones (a finger the object stops moves less, or elsewhere)
    dp_pred = (ctx.J[:, None] @ du_cmd[:, :, None, :, None])[..., 0]  # [S,C,5,3] m
    dp_real = after.p.reshape(S, C, 5, 3) - ctx.p[:, None]
    n_pred, n_real = dp_pred.norm(dim=-1), dp_real.norm(dim=-1)  # [S,C,5]
    tip_cos = ((dp_pred * dp_real).sum(-1) / (n_pred * n_real).clamp_min(1e-12)).cpu().numpy()
    tip_ratio = (n_real / n_pred.clamp_min(1e-12)).cpu().numpy()
    moved = (n_pred > 1e-6).cpu().numpy()  # a finger slot the hand has, commanded to move
    touching = ctx.active.cpu().numpy()
    dtheta = (env.theta - theta0).reshape(S, C).cpu().numpy()
    alive = alive.reshape(S, C).all(-1).cpu().numpy()
    valid = out.valid.cpu().numpy()
    sc = {k: v.cpu().numpy() for k, v in scores.items()}
    has = out.has_guidance.cpu().numpy()
    same_obj = (env.world_object.reshape(S, C) == env.world_object.reshape(S, C)[:, :1]).all(-1).cpu().numpy()
    rows = {f"{k}_{f}": [] for k in sc for f in ("spearman", "gain_vs_mean", "gain_vs_a0")}
    rows["spread"], rows["best_gain_vs_mean"], rows["dm_cosine"], rows["dm_cosine_reach"] = [], [], [], []
    for k in TIP_FIGURES:
        rows[k] = []
    used = 0
    for s in range(S):
        idx = np.flatnonzero(valid[s])
        if not (has[s] and alive[s] and same_obj[s] and idx.size >= 3):
            continue
        used += 1
        dt = dtheta[s]
        for k, v in sc.items():
            pick = idx[np.argmin(v[s, idx])]
            rows[f"{k}_spearman"].append(_spearman(-v[s, idx], dt[idx]))
            rows[f"{k}_gain_vs_mean"].append(dt[pick] - dt[idx].mean())
            rows[f"{k}_gain_vs_a0"].append(dt[pick] - dt[0])
        rows["spread"].append(dt[idx].std())
        rows["best_gain_vs_mean"].append(dt[idx].max() - dt[idx].mean())  # an oracle's gain
        rows["dm_cosine"].append(float(cos[s, idx].mean()))
        rows["dm_cosine_reach"].append(float(cos_reach[s, idx].mean()))
        for side, fingers in (("contact", touching[s]), ("free", ~touching[s])):
            tips = moved[s][idx] & fingers[None]  # [valid candidates, 5]
            if tips.any():
                rows[f"tip_cosine_{side}"].append(float(tip_cos[s][idx][tips].mean()))
                rows[f"tip_ratio_{side}"].append(float(np.median(tip_ratio[s][idx][tips])))
    b = out.b.abs().amax(-1).cpu().numpy()
    result = {k: mean_sem(v) for k, v in rows.items()}
    result.update(
        states=S, states_used=used, reach=reach, active_share=float(has.mean()), bias_at_clip_share=float(
            (b[has] >= gcfg.b_max - 1e-6).mean()) if has.any() else float("nan"),
        contacts_mean=float(ctx.active.float().sum(-1).mean()),
        phantom_rate=env.pop_episode_stats()["phantom_rate"],
    )  # fmt: skip
    return result


def _shown(path: str) -> str:
    """``path`` relative to the working directory where it lies inside it (no machine's paths in a record)."""
    rel = os.path.relpath(os.path.abspath(path))
    return path if rel.startswith("..") else rel


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="PPO checkpoint.pt whose mean action makes the states")
    src.add_argument("--random", action="store_true", help="states from random actions N(0, --action-std)")
    ap.add_argument("--action-std", type=float, default=0.8, help="std of --random actions (0.8)")
    ap.add_argument("--task", default=None, choices=("cap", "rotate", "faucet"),
                    help="task (default: the checkpoint's, else cap)")  # fmt: skip
    ap.add_argument("--hand", default=None, help="hand (default: the checkpoint's, else leap)")
    ap.add_argument("--prior", default=None, help="frozen dexmani prior (default: the shipped one)")
    ap.add_argument("--tactile-model", default="proportional", choices=("proportional", "literal"))
    ap.add_argument("--protocol", default=None,
                    help="task protocol (tasks.cfg; default: the checkpoint's, else default)")  # fmt: skip
    ap.add_argument("--states", type=int, default=512, help="states probed (x 9 worlds)")
    ap.add_argument("--warmup", type=int, default=60, help="control steps before the probe")
    ap.add_argument("--k-steps", type=int, default=2, help="control steps each candidate is held")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    ap.add_argument("--json", default=None, help="write the result here")
    args = ap.parse_args(argv)
    from dexmani_warp.prior.frozen import default_prior_path

    args.prior = args.prior or str(default_prior_path("dexmani"))
    for path, what in ((args.prior, "--prior"), (args.checkpoint, "--checkpoint")):
        if path and not os.path.isfile(path):
            raise SystemExit(f"{what} {path}: no such file")
    t0 = time.time()
    res = probe(args)
    import newton
    import warp as wp

    dev = torch.cuda.get_device_name() if str(args.device).startswith("cuda") else "cpu"
    meta = {"device": dev, "torch": torch.__version__, "warp": wp.__version__, "newton": newton.__version__,
            "settings": {**vars(args), "prior": _shown(args.prior)}, "seconds": round(time.time() - t0, 1),
            "prior_sha256": file_sha256(args.prior)}  # fmt: skip
    res = {**meta, **res}
    for k in FIGURES:
        r = res[k]
        print(f"{k:30s} {r['mean']:+.4f} ± {r['sem']:.4f}  (n={r['n']})")
    print(f"reach {res['reach']:.3f} of the commanded joint displacement in {args.k_steps} control steps")
    print(f"states used {res['states_used']}/{res['states']}, active share {res['active_share']:.3f}, "
          f"bias at clip {res['bias_at_clip_share']:.3f}, contacts {res['contacts_mean']:.2f}, "
          f"phantom rate {res['phantom_rate']:.4f}; device {dev}")  # fmt: skip
    if args.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(args.json, res, indent=1)
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

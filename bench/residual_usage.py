"""Does a trained residual policy use the guidance bias b? A probe of a DexMani (or VTA-E) checkpoint.

    python bench/residual_usage.py runs/cap_leap_dexmani/checkpoint.pt --num-envs 64 --steps 40 \\
        --json use.json

Runs the checkpoint's mean action for ``--steps`` control steps on ``--num-envs`` worlds (its recorded task
settings), and at every step with a bias (b != 0) measures, per state:

- ``db_gain``: ||∂μ_r/∂b|| (Frobenius norm of the residual mean's Jacobian with respect to its b input,
  [A, A]), against ``da0_gain`` = ||∂μ_r/∂a0||: how strongly the residual responds to b compared with a0
- ``cos_correction_b``: cosine between the executed correction λ_R μ_r and b (1 = the residual follows b)
- ``cos_correction_b_zeroed``: the same with b replaced by 0 in the residual's input (what the residual
  does without the hint: if it is close to the first, the correction does not come from b)
- ``bias_norm``, ``correction_norm``: |b| and |λ_R μ_r| per state (action units)
- ``score_gap``: quantiles of the guidance's gap S(a0) - S(a*) (its score units: the prior's energy) over
  the states with a bias, and the share where a0 itself was invalid: what a ``guidance.min_gap`` gate keeps

plus the two Gaussian blocks' standard deviations (base a0 and residual Δa). Writes ``--json`` with the
device and settings. CPU is enough (a checkpoint trained on a GPU loads on the CPU).
"""

from __future__ import annotations

import argparse
import os
import sys

import torch

from dexmani_warp.benchmarks.stats import mean_sem
from dexmani_warp.cli import add_device, add_num_envs

FIGURES = (
    "db_gain", "da0_gain", "cos_correction_b", "cos_correction_b_zeroed", "bias_norm", "correction_norm"
)  # fmt: skip


def gap_quantiles(gaps: list[float]) -> dict:
    """Quantiles of the finite gaps S(a0) - S(a*) (score units) and the share where a0 was invalid (+inf):
    where a ``--env guidance.min_gap=G`` gate would stand on these states."""
    g = torch.tensor(gaps, dtype=torch.float64)
    fin = g[torch.isfinite(g)]
    q = (0.1, 0.25, 0.5, 0.75, 0.9)
    out = {"n": len(gaps), "a0_invalid_share": (1 - len(fin) / len(gaps)) if gaps else None}
    out.update({f"q{int(100 * x)}": float(torch.quantile(fin, x)) if len(fin) else None for x in q})
    return out


def probe(checkpoint: str, envs: int, steps: int, device: str) -> dict:
    from dexmani_warp.rl.build import build_from_checkpoint
    from dexmani_warp.rl.residual_actor import ResidualActor

    built, infos = build_from_checkpoint(checkpoint, num_envs=envs, device=device)
    actor = built.runner.alg.actor
    if not isinstance(actor, ResidualActor):
        raise ValueError(f"{checkpoint}: a {built.cfg.method} checkpoint has no residual policy to probe")
    env = built.train_env
    obs = env.get_observations()
    A, lam = actor.A, actor.lam
    rows = {k: [] for k in FIGURES}
    active, gaps = 0, []
    for _ in range(steps):
        with torch.no_grad():
            x = actor.obs_normalizer(actor._raw(obs))
            mu0 = actor.base(x[:, : actor.base_dim])
            g = actor.guide(obs, mu0)
            b = torch.zeros_like(mu0) if g is None else g.b
        has = b.abs().amax(-1) > 0
        if g is not None:  # the energy gap S(a0) - S(a*) where the bias speaks; +inf where a0 is invalid
            gap = g.score[:, 0] - g.score.gather(1, g.index[:, None])[:, 0]
            gaps += gap[has].tolist()
        active += int(has.sum())
        if has.any():
            xs, a0s, bs = x[has], mu0[has], b[has]
            with torch.enable_grad():
                scale = actor.bias_scale  # b enters the residual as bias_scale * b
                inp = torch.cat([xs, a0s, scale * bs], -1).detach().requires_grad_(True)
                mur = actor.res(inp)
                jac = torch.stack(
                    [torch.autograd.grad(mur[:, i].sum(), inp, retain_graph=True)[0] for i in range(A)], 1
                )  # [n, A, in]: rows of the residual's Jacobian
            d_b, d_a0 = scale * jac[..., -A:], jac[..., -2 * A : -A]  # d mu_r / d b in action units
            with torch.no_grad():
                corr = lam * mur
                zero = lam * actor.res(torch.cat([xs, a0s, torch.zeros_like(bs)], -1))
                cos = torch.nn.functional.cosine_similarity(corr, bs, dim=-1)
                cos0 = torch.nn.functional.cosine_similarity(zero, bs, dim=-1)
            rows["db_gain"] += d_b.flatten(1).norm(dim=-1).tolist()
            rows["da0_gain"] += d_a0.flatten(1).norm(dim=-1).tolist()
            rows["cos_correction_b"] += cos.tolist()
            rows["cos_correction_b_zeroed"] += cos0.tolist()
            rows["bias_norm"] += bs.norm(dim=-1).tolist()
            rows["correction_norm"] += corr.detach().norm(dim=-1).tolist()
        with torch.no_grad():
            act = built.runner.get_inference_policy(device=device)(obs)
            obs, _, _, _ = env.step(act)
    out = {k: mean_sem(v) for k, v in rows.items()}
    out["score_gap"] = gap_quantiles(gaps)
    out.update(
        method=built.cfg.method, guidance=built.cfg.guidance, iterations=int(infos.get("next_iter", 0)),
        states=envs * steps, states_with_bias=active, bias_share=active / (envs * steps),
        std_base=float(actor.log_std0.detach().exp().mean()),
        std_residual=float(actor.log_stdr.detach().exp().mean()),
    )  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", help="a DexMani / VTA-E checkpoint.pt of train/run.py (or its run folder)")
    add_num_envs(ap, 64, aliases=("--envs",))
    ap.add_argument("--steps", type=int, default=40, help="control steps probed (40)")
    add_device(ap, "cpu")
    ap.add_argument("--json", default=None, help="write the figures here")
    a = ap.parse_args(argv)
    path = os.path.join(a.checkpoint, "checkpoint.pt") if os.path.isdir(a.checkpoint) else a.checkpoint
    torch.set_num_threads(max(1, min(4, torch.get_num_threads())))
    res = probe(path, a.num_envs, a.steps, a.device)
    res = {"checkpoint": path, "device": a.device, "settings": vars(a), **res}
    for k in FIGURES:
        r = res[k]
        print(f"{k:24s} {r['mean']:+.4f} ± {r['sem']:.4f} (n={r['n']})")
    print(f"states with a bias {res['states_with_bias']}/{res['states']}; std base {res['std_base']:.3f}, "
          f"residual {res['std_residual']:.3f} ({res['method']}-{res['guidance']}, "
          f"{res['iterations']} iterations)")  # fmt: skip
    gq = res["score_gap"]
    if gq["n"]:
        print("score gap S(a0) - S(a*): " + ", ".join(f"{k} {v:.4g}" for k, v in gq.items() if k[0] == "q")
              + f"; a0 invalid on {100 * gq['a0_invalid_share']:.1f} %")  # fmt: skip
    if a.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(a.json, res, indent=1)
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

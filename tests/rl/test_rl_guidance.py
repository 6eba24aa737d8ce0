"""Algorithm 1: argmin of a planted energy, clipping, validity masking, candidate noise, ablation scores."""

import pytest
import torch
from rl_fake_env import FakeRotationEnv
from rl_priors import PlantedPrior

from dexmani_warp.manipulability import candidate_manipulability_change
from dexmani_warp.rl.guidance import Guidance, GuidanceConfig, GuidanceContext, unvech


@pytest.fixture(scope="module")
def env(allegro_model):
    return FakeRotationEnv(allegro_model)


def _ctx(env, z=None, active=None):
    act = torch.tensor([[True] * 4 + [False]] * env.num_envs) if active is None else active
    from dexmani_warp.manipulability import contact_manipulability

    m = contact_manipulability(env.fingertip_pos, env.fingertip_jac, act)[1]
    z = torch.arange(env.num_envs, dtype=torch.float32)[:, None].repeat(1, 4) if z is None else z
    return GuidanceContext(env.joint_q, env.fingertip_pos, env.fingertip_jac, act, m, env.task_axis, z)


def _guidance(env, **kw):
    return Guidance(GuidanceConfig(**kw), PlantedPrior(), env.kin, env.action_to_target)


def test_picks_argmin_of_planted_energy_and_clips(env):
    g = _guidance(env, b_max=0.05, sigma_a=0.3)
    ctx = _ctx(env)
    a0 = torch.rand(env.num_envs, 16) * 1.6 - 0.8
    out = g(ctx, a0)
    planted = PlantedPrior().energy(out.v_hat, ctx.z, ctx.m, ctx.d)
    expect = torch.where(out.valid, planted, torch.inf).argmin(-1)
    assert out.valid.any(-1).all()
    assert torch.equal(out.index, expect)
    torch.testing.assert_close(out.score[out.valid], planted[out.valid])
    a_star = out.candidates[torch.arange(env.num_envs), expect]
    torch.testing.assert_close(out.b, (a_star - a0).clamp(-0.05, 0.05))
    assert out.b.abs().max() <= 0.05 + 1e-7 and out.b.abs().max() > 0
    # the planted minimum is the best of the nine: no candidate scores lower
    assert (out.score.min(-1).values == planted.gather(1, expect[:, None])[:, 0]).all()


def test_bias_is_zero_with_fewer_than_two_contacts(env):
    act = torch.tensor(
        [[True] * 4 + [False], [True, False, False, False, False], [True, True, False, False, False]]
    )
    out = _guidance(env, sigma_a=0.3)(_ctx(env, active=act), torch.zeros(env.num_envs, 16))
    assert not out.has_guidance[1] and out.b[1].abs().max() == 0 and not out.valid[1].any()
    assert out.has_guidance[0] and out.has_guidance[2]


def test_candidates_are_a0_plus_clipped_gaussian(env):
    g = _guidance(env, sigma_a=0.2, num_candidates=8)
    a0 = torch.zeros(4000, 16)
    a0[:, 0] = 0.95  # near the limit: clipping must hold
    c = g.sample_candidates(a0)
    assert c.shape == (4000, 9, 16) and torch.equal(c[:, 0], a0)
    assert c.abs().max() <= 1.0 and (c[:, 1:, 0] == 1.0).any()
    assert abs(float(c[:, 1:, 1:].std()) - 0.2) < 0.01


def test_ablation_scores(env):
    ctx = _ctx(env)
    a0 = torch.rand(env.num_envs, 16) - 0.5
    zero = _guidance(env, mode="zero")(ctx, a0)
    assert zero.b.abs().max() == 0
    # shuffled: the energy sees another env's context (z[:,0] = env index identifies it)
    sh = _guidance(env, mode="shuffled")(ctx, a0)
    own = -(sh.v_hat @ PlantedPrior().w)
    ratio = (sh.score / own)[sh.valid].view(-1)
    used = torch.where(sh.valid, sh.score / own, torch.nan).nanmean(-1) - 1.0  # = z[perm, 0]
    assert torch.isfinite(ratio).all()
    torch.testing.assert_close(used.sort().values, ctx.z[:, 0].sort().values)  # a permutation of the envs
    assert ((used - ctx.z[:, 0]).abs() > 0.5).all()  # ... in which no env keeps its own context
    # greedy-m: argmax over valid of the transmission ratio about d, i.e. argmin d^T M^-1 d
    g = _guidance(env, mode="greedy-m")
    gm = g(ctx, a0)
    q_tar = g.evaluation_point(ctx, env.action_to_target(gm.candidates))  # the default local displacement
    _, J_c = env.kin(q_tar)
    m_a, _, valid = candidate_manipulability_change(
        ctx.p, ctx.J, J_c.clone(), q_tar - ctx.q[:, None], ctx.active, m_t=ctx.m
    )
    lam, V = torch.linalg.eigh(unvech(m_a))
    minv = V @ torch.diag_embed(torch.exp(-lam)) @ V.transpose(-1, -2)
    s = torch.einsum("ni,nkij,nj->nk", ctx.d, minv, ctx.d)
    assert torch.equal(gm.index, torch.where(valid, s, torch.inf).argmin(-1))


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="mode"):
        GuidanceConfig(mode="random")
    with pytest.raises(ValueError, match="sigma_a"):
        GuidanceConfig(sigma_a=0.0)


def test_local_displacement_moves_the_largest_touching_tip_by_local_travel(env):
    """``displacement="local"`` evaluates Eq. 9 at q + s u: the same direction as q_tar - q, the largest
    fingertip move over the touching fingers equal to ``local_travel`` (never beyond the target)."""
    ctx = _ctx(env)
    g = _guidance(env, sigma_a=0.3, displacement="local", local_travel=0.002)
    cand = g.sample_candidates(torch.rand(env.num_envs, 16) * 1.6 - 0.8)
    q_tar = env.action_to_target(cand)
    q_eval = g.evaluation_point(ctx, q_tar)
    u, u_loc = q_tar - ctx.q[:, None], q_eval - ctx.q[:, None]
    cos = (u * u_loc).sum(-1) / (u.norm(dim=-1) * u_loc.norm(dim=-1))
    torch.testing.assert_close(cos, torch.ones_like(cos))
    tips = (ctx.J[:, None] @ u_loc[:, :, None, :, None])[..., 0].norm(dim=-1)  # [N,K,5]
    travel = torch.where(ctx.active[:, None], tips, 0.0).amax(-1)
    torch.testing.assert_close(travel, torch.full_like(travel, 0.002))
    target = _guidance(env, displacement="target")
    assert torch.equal(target.evaluation_point(ctx, q_tar), q_tar)  # "target": Eq. 9 as written
    near = ctx.q[:, None] + 1e-4 * u  # a target closer than local_travel is taken as it is
    torch.testing.assert_close(g.evaluation_point(ctx, near), near)
    # the scores differ: the two models evaluate the prior at different points
    s_t, v_t = _guidance(env, sigma_a=0.3, displacement="target").score(ctx, cand)[::2]
    s_l, v_l = g.score(ctx, cand)[::2]
    assert not torch.allclose(v_t, v_l)
    with pytest.raises(ValueError, match="GuidanceConfig.displacement"):
        GuidanceConfig(displacement="far")


def test_min_gap_silences_the_bias_where_the_ranking_is_not_decisive(env):
    ctx, a0 = _ctx(env), torch.rand(env.num_envs, 16) * 1.6 - 0.8
    free = _guidance(env, sigma_a=0.3)(ctx, a0)  # the same generator seed: the same candidates below
    best = free.score.gather(1, free.index[:, None])[:, 0]
    gap = free.score[:, 0] - best  # how far a* scores below a0, per env
    assert free.has_guidance.all() and (gap > 0).all()
    cut = float(gap.median())
    gated = _guidance(env, sigma_a=0.3, min_gap=cut)(ctx, a0)
    torch.testing.assert_close(gated.candidates, free.candidates)
    keep = gap >= cut
    assert torch.equal(gated.has_guidance, keep) and 0 < int(keep.sum()) < env.num_envs
    assert gated.b[~keep].abs().max() == 0
    torch.testing.assert_close(gated.b[keep], free.b[keep])


def test_guidance_settings_from_env_entries():
    from dexmani_warp.rl.build import BuildCfg
    from dexmani_warp.rl.guidance import guidance_overrides

    items = ["guidance.min_gap=0.05", "guidance.displacement=target", "reset.joint_noise=0"]
    assert guidance_overrides(items) == {"min_gap": 0.05, "displacement": "target"}
    cfg = BuildCfg(
        task="cap", hand="leap", method="dexmani", prior="p.pt", env=["guidance.num_candidates=4"], seed=3
    )
    g = cfg.guidance_cfg()
    assert (g.num_candidates, g.seed, g.mode, g.min_gap) == (4, 3, "energy", 0.0)
    with pytest.raises(ValueError, match=r"guidance.mode=zero: unknown guidance setting"):
        guidance_overrides(["guidance.mode=zero"])  # --guidance sets the mode
    with pytest.raises(ValueError, match="GuidanceConfig.min_gap: must be >= 0"):
        guidance_overrides(["guidance.min_gap=-1"])
    with pytest.raises(ValueError, match="not a valid int for GuidanceConfig.num_candidates"):
        guidance_overrides(["guidance.num_candidates=many"])

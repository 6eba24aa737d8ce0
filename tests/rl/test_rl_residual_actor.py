"""Residual PPO: exact log-prob ratio in rsl_rl's update, zero-init residual, ablations change only b."""

import pytest
import torch
from rl_fake_env import FakeRotationEnv
from rl_priors import PlantedPrior
from rsl_rl.runners import OnPolicyRunner

from dexmani_warp.rl.guidance import GuidanceConfig
from dexmani_warp.rl.methods import MethodConfig, build_method
from dexmani_warp.rl.ppo import ppo_preset

A = 16


def _runner(model, mode="energy", seed=0):
    torch.manual_seed(seed)
    env = FakeRotationEnv(model)
    cfg = MethodConfig(
        ppo=ppo_preset(
            "cpu", num_steps_per_env=6, actor_hidden=[32, 32], critic_hidden=[32, 32], num_learning_epochs=1
        ),
        guidance=GuidanceConfig(mode=mode, sigma_a=0.3),
    )
    wenv, rcfg = build_method("dexmani", env, PlantedPrior(context=1.0), cfg)
    return wenv, OnPolicyRunner(wenv, rcfg, log_dir=None, device="cpu")


def _rollout(wenv, alg, steps):
    obs = wenv.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            obs, r, d, ex = wenv.step(alg.act(obs))
            alg.process_env_step(obs, r, d, ex)
        alg.compute_returns(obs)


def test_log_prob_ratio_is_exactly_one_in_ppo_update(allegro_model):
    wenv, runner = _runner(allegro_model)
    alg = runner.alg
    _rollout(wenv, alg, 6)
    b = alg.storage.actions[..., 2 * A :]
    assert b.abs().max() > 0, "the guidance never produced a bias: test would be vacuous"
    with (
        torch.inference_mode()
    ):  # b is random given (s, a0): recomputing it would not reproduce the stored one
        obs = alg.storage.observations[0]
        a0 = alg.storage.actions[0, :, :A]
        assert not torch.equal(alg.actor.bias(obs, a0), alg.actor.bias(obs, a0))
    seen = {}
    gen, lp = alg.storage.mini_batch_generator, alg.actor.get_output_log_prob

    def spy_gen(*a, **k):
        for batch in gen(*a, **k):
            seen.setdefault("batch", batch)
            yield batch

    def spy_lp(x):
        out = lp(x)
        seen.setdefault("lp", out.detach().clone())
        return out

    alg.storage.mini_batch_generator, alg.actor.get_output_log_prob = spy_gen, spy_lp
    alg.update()  # the real PPO.update: first mini-batch runs at the rollout's parameters
    ratio = torch.exp(seen["lp"] - seen["batch"].old_actions_log_prob.squeeze(-1))
    # equal up to float rounding: the update evaluates the log-prob on mini-batch shapes, the rollout on [N]
    assert ratio.numel() > 0
    torch.testing.assert_close(ratio, torch.ones_like(ratio), atol=1e-4, rtol=0)  # a re-drawn b: far more


def test_residual_output_starts_at_zero(allegro_model):
    wenv, runner = _runner(allegro_model)
    actor = runner.alg.actor
    with torch.inference_mode():
        u = actor(wenv.get_observations())
    assert u.shape == (wenv.num_envs, 3 * A)
    assert u[:, A : 2 * A].abs().max() == 0  # mu_r = 0 at init
    executed = wenv.executed_action(u)
    torch.testing.assert_close(executed, u[:, :A].clamp(-1, 1))


@pytest.mark.parametrize("mode", ["zero", "shuffled", "greedy-m"])
def test_each_ablation_changes_only_the_bias(allegro_model, mode):
    runs = {}
    for m in ("energy", mode):
        wenv, runner = _runner(allegro_model, mode=m, seed=3)
        obs = wenv.get_observations()
        torch.manual_seed(7)
        with torch.inference_mode():
            runs[m] = (obs.clone(), runner.alg.actor(obs, stochastic_output=True), runner.alg.critic(obs))
    (o1, u1, v1), (o2, u2, v2) = runs["energy"], runs[mode]
    for k in o1.keys():
        assert torch.equal(o1[k], o2[k]), f"observation group {k} differs between energy and {mode}"
    torch.testing.assert_close(v1, v2, rtol=0, atol=0)
    assert torch.equal(u1[:, : 2 * A], u2[:, : 2 * A])  # a0 and Δa identical (same parameters, same noise)
    assert not torch.equal(u1[:, 2 * A :], u2[:, 2 * A :])  # only the bias differs
    if mode == "zero":
        assert u2[:, 2 * A :].abs().max() == 0


def test_rollout_log_prob_reuses_the_sampled_residual(allegro_model):
    """rsl_rl's act(): the sample's log-prob needs no second residual pass, and equals the recomputed one."""
    wenv, runner = _runner(allegro_model)
    actor, obs = runner.alg.actor, wenv.get_observations()
    calls = []
    res_forward = actor.res.forward
    actor.res.forward = lambda x: calls.append(x.shape) or res_forward(x)
    with torch.inference_mode():
        u = actor(obs, stochastic_output=True).detach()  # what PPO.act stores
        lp = actor.get_output_log_prob(u)
        assert len(calls) == 1
        lp_again = actor.get_output_log_prob(u.clone())  # another tensor: re-conditioned on its a0, b
        assert len(calls) == 2
    torch.testing.assert_close(lp, lp_again, rtol=0, atol=1e-6)


def test_bias_enters_the_residual_in_units_of_its_clip(allegro_model):
    """b (|b| <= b_max = 0.1) reaches the residual as b / b_max, the scale of a0 and the normalised inputs."""
    wenv, runner = _runner(allegro_model)
    actor = runner.alg.actor
    assert actor.bias_scale == pytest.approx(1.0 / actor.guidance.cfg.b_max)
    seen = []
    hook = actor.res.register_forward_hook(lambda m, inp, out: seen.append(inp[0][:, -A:].clone()))
    with torch.inference_mode():
        u = actor(wenv.get_observations())
    hook.remove()
    b = u[:, 2 * A :]
    assert b.abs().max() > 0
    torch.testing.assert_close(seen[0], b / actor.guidance.cfg.b_max)

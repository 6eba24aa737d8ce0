"""Smoke training: two rsl_rl iterations for every method and every guidance ablation, on the fake env."""

import pytest
import torch
from rl_fake_env import FakeRotationEnv
from rl_priors import tiny_frozen_prior
from rsl_rl.runners import OnPolicyRunner

from dexmani_warp.registry import method_names, method_spec
from dexmani_warp.rl.guidance import GuidanceConfig
from dexmani_warp.rl.methods import MethodConfig, build_method
from dexmani_warp.rl.ppo import ppo_preset

SMALL = ppo_preset("cpu", num_steps_per_env=4, actor_hidden=[32, 32], critic_hidden=[32, 32])


def _train(model, method, mode="energy", tmp_path=None):
    torch.manual_seed(0)
    env = FakeRotationEnv(model)
    variant = method_spec(method).prior
    prior = tiny_frozen_prior(variant) if variant is not None else None
    wenv, cfg = build_method(method, env, prior, MethodConfig(ppo=SMALL, guidance=GuidanceConfig(mode=mode)))
    runner = OnPolicyRunner(wenv, cfg, log_dir=str(tmp_path) if tmp_path else None, device="cpu")
    before = [p.detach().clone() for p in runner.alg.actor.parameters()]
    runner.learn(num_learning_iterations=2)
    after = list(runner.alg.actor.parameters())
    assert runner.current_learning_iteration == 1  # rsl_rl counts from 0: iterations 0 and 1 ran
    assert any(not torch.equal(a, b) for a, b in zip(before, after)), f"{method}: actor did not change"
    return wenv, runner


@pytest.mark.parametrize("method", method_names())
def test_two_iterations_every_method(allegro_model, method, tmp_path):
    wenv, runner = _train(allegro_model, method, tmp_path=tmp_path)
    obs = wenv.get_observations()
    assert ("z" in obs.keys()) == (method != "ppo")
    assert ("guidance" in obs.keys()) == (method in ("dexmani", "vta-e"))
    assert wenv.num_actions == (48 if method in ("dexmani", "vta-e") else 16)
    if method == "vta-e":
        assert obs["manip"].shape == (wenv.num_envs, 20)


def test_trained_policy_runs_on_a_rewrapped_evaluation_env(allegro_model):
    wenv, runner = _train(allegro_model, "dexmani")
    policy = runner.get_inference_policy()
    eval_env = wenv.rewrap(FakeRotationEnv(allegro_model))
    obs = eval_env.get_observations()
    for _ in range(3):
        with torch.inference_mode():
            u = policy(obs)
        obs, rew, dones, _ = eval_env.step(u)
    assert u.shape == (3, 48) and torch.isfinite(rew).all()
    assert set(obs.keys()) == set(wenv.get_observations().keys())


@pytest.mark.parametrize("mode", ["zero", "shuffled", "greedy-m"])
def test_two_iterations_every_ablation(allegro_model, mode):
    _train(allegro_model, "dexmani", mode=mode)


def test_wrong_prior_variant_is_a_clear_error(allegro_model):
    env = FakeRotationEnv(allegro_model)
    with pytest.raises(ValueError, match="variant 'dexmani'.*'vtm'"):
        build_method("dexmani", env, tiny_frozen_prior("vtm"))
    with pytest.raises(ValueError, match="must be one of"):
        build_method("sac", env, None)


def test_encode_every_refreshes_z_on_schedule(allegro_model):
    env = FakeRotationEnv(allegro_model)
    prior = tiny_frozen_prior("dexmani")
    calls = []
    encode = prior.encode
    prior.encode = lambda rgb, tac: calls.append(rgb.shape) or encode(rgb, tac)
    wenv, _ = build_method("dexmani", env, prior, MethodConfig(ppo=SMALL, encode_every=3))
    z0 = wenv.get_observations()["z"].clone()
    zs = []
    for _ in range(6):
        obs, *_ = wenv.step(torch.zeros(env.num_envs, wenv.num_actions))
        zs.append(obs["z"].clone())
    assert len(calls) == 3  # observations 0, 3 and 6 of 7
    assert torch.equal(zs[0], z0) and torch.equal(zs[1], z0)  # held between passes
    with pytest.raises(ValueError, match="encode_every"):
        build_method("dexmani", env, prior, MethodConfig(ppo=SMALL, encode_every=0))


def test_wrapper_groups_are_finite_without_rsl_rl_nan_check(allegro_model):
    """rsl_rl's per-step NaN check (a host sync per group) is off; the wrapper's groups stay finite."""
    env = FakeRotationEnv(allegro_model)
    wenv, cfg = build_method("dexmani", env, tiny_frozen_prior("dexmani"), MethodConfig(ppo=SMALL))
    assert cfg["check_for_nan"] is False
    env.m_t = torch.full_like(env.m_t, float("nan"))  # as if a world's kinematics had blown up
    obs = wenv._observe(torch.zeros(env.num_envs, dtype=torch.bool))
    assert torch.isfinite(obs["manip"]).all() and torch.isfinite(obs["guidance"]).all()
    assert torch.isfinite(obs["z"]).all()

"""On the real task env (LEAP + Unscrew Cap, 2 envs): kinematics agree with the env's, DexMani trains.

The export command on a trained checkpoint is tested in tests/commands/test_export.py."""

import pytest
import torch
from rl_priors import tiny_frozen_prior
from rsl_rl.runners import OnPolicyRunner

from dexmani_warp.rl.candidate_kinematics import CandidateKinematics
from dexmani_warp.rl.methods import MethodConfig, build_method
from dexmani_warp.rl.ppo import ppo_preset

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def env():
    from dexmani_warp.tasks import make_env

    return make_env("cap", "leap", num_envs=2, device="cpu")


def test_candidate_kinematics_agree_with_the_env(env):
    env.step(0.3 * torch.ones(env.num_envs, env.num_actions))
    kin = CandidateKinematics.from_spec(env.model, env.hand)
    for w in range(env.num_envs):  # the chains of every world give the same result (world-independent data)
        p, J = CandidateKinematics.from_spec(env.model, env.hand, world=w)(env.joint_q)
        torch.testing.assert_close(p, env.fingertip_pos, atol=1e-5, rtol=0)
        torch.testing.assert_close(J, env.fingertip_jac, atol=1e-4, rtol=0)
    assert kin.active_slots.tolist() == list(env.hand.active_slots)


def test_dexmani_trains_two_iterations_on_the_real_env(env):
    cfg = MethodConfig(
        ppo=ppo_preset("cpu", num_steps_per_env=4, actor_hidden=[32, 32], critic_hidden=[32, 32])
    )
    wenv, rcfg = build_method("dexmani", env, tiny_frozen_prior("dexmani"), cfg)
    runner = OnPolicyRunner(wenv, rcfg, log_dir=None, device="cpu")
    runner.learn(num_learning_iterations=2)
    obs = wenv.get_observations()
    assert obs["z"].shape == (2, 24) and torch.isfinite(obs["z"]).all()
    assert obs["guidance"].shape[-1] == 16 + 15 + 15 * 16 + 5 + 3


@pytest.mark.parametrize("method", ["ppo", "vt", "vtm", "vta", "vta-e", "dexmani"])
def test_each_method_sees_the_papers_inputs(env, method):
    """PPO: proprioception + tactile (+ last action); VT/VTM add z; VTA adds h(q); the residual methods add
    their descriptor (m_t for DexMani, h(q) for VTA-E), a0 and b in the residual. m_t reaches DexMani only."""
    from dexmani_warp.registry import method_names

    assert method in method_names()
    D = env.num_actions
    prior = None if method == "ppo" else tiny_frozen_prior({"vta-e": "vta-e"}.get(method, method))
    wenv, rcfg = build_method(method, env, prior, MethodConfig())
    obs = wenv.get_observations()
    assert obs["policy"].shape[-1] == 2 * D + 5 + D  # q, qd, tactile, last action: no m_t, no fingertips
    actor = rcfg["obs_groups"]["actor"]
    want = {"ppo": ["policy"], "vt": ["z", "policy"], "vtm": ["z", "policy"], "vta": ["z", "policy", "manip"],
            "vta-e": ["z", "policy", "manip", "guidance"], "dexmani": ["z", "policy", "manip", "guidance"]}
    assert actor == want[method]
    if "manip" in actor:
        assert obs["manip"].shape[-1] == (6 if method == "dexmani" else 20)
    if method in ("dexmani", "vta-e"):  # the MLPs: base(z, policy), residual(base input, manip, a0, b)
        assert rcfg["actor"]["base_groups"] == ["z", "policy"]
        assert rcfg["actor"]["residual_groups"] == ["manip"]
    assert rcfg["obs_groups"]["critic"][0] == "critic"  # one critic input for every method

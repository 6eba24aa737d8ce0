"""CUDA paths of the policy stack (skipped without a GPU): camera, guidance and a DexMani iteration."""

import pytest
import torch
from rl_priors import tiny_frozen_prior
from rsl_rl.runners import OnPolicyRunner

from dexmani_warp.rl.methods import MethodConfig, build_method
from dexmani_warp.rl.ppo import ppo_preset

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")


@pytest.fixture(scope="module")
def env():
    from dexmani_warp.tasks import make_env

    return make_env("cap", "leap", num_envs=4, device="cuda")


@pytest.mark.parametrize("method", ["ppo", "dexmani", "vta-e"])
def test_methods_train_one_iteration_on_cuda(env, method):
    cfg = MethodConfig(
        ppo=ppo_preset("cpu", num_steps_per_env=4, actor_hidden=[32, 32], critic_hidden=[32, 32])
    )
    prior = None if method == "ppo" else tiny_frozen_prior(method).to("cuda")
    wenv, rcfg = build_method(method, env, prior, cfg)
    runner = OnPolicyRunner(wenv, rcfg, log_dir=None, device="cuda")
    runner.learn(num_learning_iterations=1)
    obs = wenv.get_observations()
    for k in obs.keys():
        assert obs[k].device.type == "cuda" and torch.isfinite(obs[k].float()).all(), k
    if method != "ppo":
        rgb = wenv.camera.render()
        assert rgb.device.type == "cuda" and rgb.dtype == torch.uint8
        assert rgb.float().std() > 1.0  # the hand and object are in view (not a blank frame)

"""Deployment export: the torch graph equals the Warp kernels; TorchScript / ONNX equal eager."""

import numpy as np
import pytest
import torch
from rl_fake_env import FakeRotationEnv
from rl_priors import tiny_frozen_prior
from rsl_rl.runners import OnPolicyRunner

from dexmani_warp.manipulability import contact_manipulability
from dexmani_warp.rl.deploy import (
    TorchFingertipKinematics,
    deployment_module,
    export_policy,
    rotational_manipulability,
    vech_log,
)
from dexmani_warp.rl.guidance import GuidanceConfig
from dexmani_warp.rl.methods import MethodConfig, build_method
from dexmani_warp.rl.ppo import ppo_preset


@pytest.fixture(scope="module")
def env(allegro_model):
    return FakeRotationEnv(allegro_model)


def test_torch_kinematics_and_manipulability_match_the_kernels(env):
    g = torch.Generator().manual_seed(1)
    lo, hi = torch.tensor(env.hand.joint_lower), torch.tensor(env.hand.joint_upper)
    q = lo + (hi - lo) * torch.rand(3, 5, 16, generator=g)
    p, J = env.kin(q)
    tp, tJ = TorchFingertipKinematics(env.kin)(q)
    torch.testing.assert_close(tp, p, atol=2e-6, rtol=0)
    torch.testing.assert_close(tJ, J, atol=2e-5, rtol=0)
    act = torch.rand(3, 5, 5, generator=g) > 0.3
    M_ref, m_ref = contact_manipulability(p.reshape(15, 5, 3), J.reshape(15, 5, 3, 16), act.reshape(15, 5))
    pp, JJ, aa = p.reshape(15, 5, 3).double(), J.reshape(15, 5, 3, 16).double(), act.reshape(15, 5).double()
    M = rotational_manipulability(pp, JJ, aa, 1e-3, 1e-4)
    torch.testing.assert_close(M.float(), M_ref, rtol=1e-3, atol=1e-6)
    torch.testing.assert_close(
        vech_log(M).float(), m_ref, rtol=1e-3, atol=2e-4
    )  # incl. 1- and 2-contact rows


def _trained_actor(env, mode="energy", method="dexmani", displacement="target"):
    torch.manual_seed(0)
    cfg = MethodConfig(
        ppo=ppo_preset("cpu", num_steps_per_env=4, actor_hidden=[32, 32], critic_hidden=[32, 32]),
        guidance=GuidanceConfig(mode=mode, displacement=displacement),
    )
    wenv, rcfg = build_method(method, env, tiny_frozen_prior(method), cfg)
    runner = OnPolicyRunner(wenv, rcfg, log_dir=None, device="cpu")
    actor = runner.alg.actor
    with torch.no_grad():  # a non-zero residual so that b changes the output
        torch.nn.init.normal_(actor.res[-1].weight, std=0.5)
    return wenv, actor


@pytest.mark.parametrize(
    "method,mode,displacement",
    [("dexmani", "energy", "target"), ("dexmani", "energy", "local"), ("dexmani", "greedy-m", "local"),
     ("vta-e", "energy", "target")],
)  # fmt: skip
def test_deployed_policy_equals_training_actor(env, method, mode, displacement):
    wenv, actor = _trained_actor(env, mode, method, displacement)
    obs = wenv.get_observations()
    N, K, A = wenv.num_envs, actor.guidance.cfg.num_candidates, actor.A
    seed = 11
    actor.guidance.generator = torch.Generator().manual_seed(seed)  # training path: Warp kernels
    with torch.inference_mode():
        u = actor(obs)
    want = wenv.executed_action(u)
    xi = torch.randn(N, K, A, generator=torch.Generator().manual_seed(seed))  # same candidate noise
    x = torch.cat([obs[n] for n in actor.export_groups], -1)
    with torch.no_grad():
        got = deployment_module(actor)(x, xi)
    assert u[:, 2 * A :].abs().max() > 0
    torch.testing.assert_close(got, want, atol=1e-4, rtol=0)


@pytest.mark.parametrize("method", ["dexmani", "vta-e"])
def test_torchscript_and_onnx_files_match_eager(env, tmp_path, method):
    ort = pytest.importorskip("onnxruntime")
    wenv, actor = _trained_actor(env, method=method)
    paths = export_policy(actor, str(tmp_path))
    obs = wenv.get_observations()
    x = torch.cat([obs[n] for n in actor.export_groups], -1)
    xi = torch.randn(x.shape[0], 8, actor.A, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        eager = deployment_module(actor)(x, xi)
        jit = torch.jit.load(paths["torchscript"])(x, xi)
    torch.testing.assert_close(jit, eager, atol=1e-5, rtol=0)
    sess = ort.InferenceSession(paths["onnx"])
    (onnx_out,) = sess.run(None, {"obs": x.numpy(), "xi": xi.numpy()})
    np.testing.assert_allclose(onnx_out, eager.numpy(), atol=1e-4)
    single = sess.run(None, {"obs": x[:1].numpy(), "xi": xi[:1].numpy()})[0]  # a 1-env controller
    np.testing.assert_allclose(single, eager[:1].numpy(), atol=1e-4)

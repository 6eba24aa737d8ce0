"""CUDA paths of the task envs (skipped without a GPU): the captured substep loop replays eager physics."""

import pytest
import torch
from dexmani_warp.tasks import SimCfg, make_env

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")


def _rollout(env, steps: int) -> torch.Tensor:
    """Joint positions [steps, N, D] rad under a fixed pseudo-random action sequence."""
    g = torch.Generator(device="cuda").manual_seed(0)
    qs = []
    for _ in range(steps):
        env.step(torch.rand(env.num_envs, env.num_actions, generator=g, device="cuda") * 2.0 - 1.0)
        qs.append(env.joint_q.clone())
    return torch.stack(qs)


@pytest.mark.parametrize("task", ["cap", "rotate", "faucet"])
def test_cuda_graph_replays_the_eager_physics(task):
    graph = make_env(task, "leap", 4, "cuda")
    eager = make_env(task, "leap", 4, "cuda", sim=SimCfg(use_graph=False))
    q_graph, q_eager = _rollout(graph, 4), _rollout(eager, 4)
    assert graph.graph_captured and not eager.graph_captured
    assert torch.isfinite(q_graph).all()
    # same kernels on the same inputs; GPU contact atomics may reorder sums, so allow a small difference
    err = (q_graph - q_eager).abs().max().item()
    assert err < 1e-2, f"graph replay drifted from eager physics by {err:.2e} rad"
    obs = graph.get_observations()
    assert obs["policy"].device.type == "cuda" and torch.isfinite(obs["policy"]).all()


def test_masked_reset_on_cuda_touches_only_the_ended_worlds():
    env = make_env("cap", "leap", 4, "cuda")
    _rollout(env, 2)
    before = env.joint_q.clone()
    mask = torch.tensor([True, False, True, False], device="cuda")
    with env._stream():
        env._reset_worlds(mask)
    assert torch.equal(env.joint_q[~mask], before[~mask])
    assert (env.episode_length_buf[mask] == 0).all()
    _rollout(env, 2)  # the graph keeps replaying correctly after a reset
    assert torch.isfinite(env.joint_q).all()

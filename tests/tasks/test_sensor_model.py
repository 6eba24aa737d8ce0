"""The fingertip sensor model (ObsCfg) and the desired turn axis d of each task (CPU)."""

import math

import pytest
import torch
from dexmani_warp.tasks.cfg import ObsCfg

from dexmani_warp.quat import quat_rotate
from dexmani_warp.tactile import robot_tactile_binary


def _rate(force: float, cfg: ObsCfg, n: int = 20000) -> float:
    sigma_0, sigma_rel = cfg.tactile_noise()
    f = torch.full((n // 5, 5), force)
    hits = [
        robot_tactile_binary(
            f, threshold=cfg.tactile_threshold, noise_std=sigma_0, noise_rel=sigma_rel, seed=3, step=s
        )
        for s in range(5)
    ]
    return torch.stack(hits).float().mean().item()


def test_default_sensor_has_no_phantom_and_no_missed_contacts():
    cfg = ObsCfg()
    assert _rate(0.0, cfg) <= 0.01  # phantom contacts at zero force
    for f in (0.05, 0.2, 2.0, 20.0):
        assert 1.0 - _rate(f, cfg) <= 0.01, f  # misses at >= 0.05 N


def test_literal_reading_is_kept_as_an_option_and_is_noisy():
    cfg = ObsCfg(tactile_model="literal")
    assert cfg.tactile_noise() == (0.1, 0.0)
    assert abs(_rate(0.0, cfg) - 0.46) < 0.02  # P(N(0, 0.1) > 0.01)
    assert ObsCfg(enable_noise=False).tactile_noise() == (0.0, 0.0)
    with pytest.raises(ValueError, match="ObsCfg.tactile_model"):
        ObsCfg(tactile_model="gaussian")


def test_env_reports_the_phantom_rate(env_factory):
    """An open hand above the cap touches nothing for the first steps: the default sensor reads no contact,
    the literal one about half the time, and the env's stats say so."""
    for model, lo, hi in (("proportional", 0.0, 0.01), ("literal", 0.3, 0.6)):
        env = env_factory("cap", "leap", obs=ObsCfg(tactile_model=model))
        env.pop_episode_stats()
        for _ in range(3):
            env.step(torch.full((env.num_envs, env.num_actions), -1.0))
        stats = env.pop_episode_stats()
        assert stats["tactile_free"] > 0
        assert lo <= stats["phantom_rate"] <= hi, (model, stats["phantom_rate"])


@pytest.mark.parametrize("task", ["cap", "faucet"])
def test_theta_grows_when_the_object_turns_about_d(env_factory, task):
    """d (env.task_axis, wrist frame) with its sense: turning the object's joint by +0.3 rad raises theta by
    0.3 and turns the object about d by the right-hand rule."""
    import newton

    env = env_factory(task, "leap")
    oc = env._oc
    pose0 = env.object_pose.clone()
    theta0 = env.theta.clone()
    env._q[:, oc] += 0.3
    newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
    env._update_task_state(None)
    pose1 = env.object_pose.clone()
    env._q[:, oc] -= 0.3
    newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
    env._update_task_state(None)
    assert torch.allclose(env.theta - theta0, torch.zeros_like(theta0), atol=1e-6)
    # the object's body x axis before and after, in the world frame
    ex = torch.tensor([1.0, 0.0, 0.0]).expand(env.num_envs, 3)
    x0, x1 = quat_rotate(pose0[:, 3:], ex), quat_rotate(pose1[:, 3:], ex)
    d_world = quat_rotate(env.wrist_quat, env.task_axis)
    turn = torch.atan2((torch.cross(x0, x1, dim=-1) * d_world).sum(-1), (x0 * x1).sum(-1))
    assert torch.allclose(turn, torch.full_like(turn, 0.3), atol=1e-4), turn
    assert math.isclose(float(env.task_axis[0].norm()), 1.0, rel_tol=1e-6)


def test_wrist_pose_is_randomised_per_episode(env_factory):
    """With wrist noise each world's hand sits at its own wrist pose; the simulator, the wrist frame of the
    sensing and d agree: fingertips in the wrist frame do not depend on where the wrist is."""
    from dexmani_warp.tasks.cfg import ResetCfg

    reset = ResetCfg(joint_noise=0.0, wrist_pos_noise=0.01, wrist_rot_noise=0.1)
    env = env_factory("cap", "leap", reset=reset)
    a = torch.zeros(env.num_envs, env.num_actions)
    env.step(a)
    root_body = env.scene.hands[0].root_body
    bodies = env.model.body_count // env.num_envs
    roots = env._body_q[:, root_body % bodies]
    torch.testing.assert_close(roots, env._joint_X_p[env._root_joint], atol=2e-4, rtol=0)
    assert (env.wrist_pos[0] - env.wrist_pos[1]).norm() > 1e-3  # two different wrists
    assert (env.wrist_pos - env._wrist0[:, :3]).abs().max() <= 0.01 + 1e-6
    torch.testing.assert_close(env.fingertip_pos[0], env.fingertip_pos[1], atol=2e-3, rtol=0)
    d_world = quat_rotate(env.wrist_quat, env.task_axis)
    torch.testing.assert_close(d_world, torch.tensor([[0.0, 0.0, 1.0]]).expand(2, 3), atol=1e-5, rtol=0)
    env._reset_worlds(torch.tensor([True, False]))  # a new episode in world 0 only moves world 0's wrist
    w1 = env.wrist_pos[1].clone()
    env._reset_worlds(torch.tensor([True, False]))
    assert torch.equal(env.wrist_pos[1], w1)


def test_object_dynamics_are_drawn_per_episode(env_factory):
    from dexmani_warp.tasks.cfg import ResetCfg

    env = env_factory("cap", "leap", reset=ResetCfg(object_dynamics_scale=2.0))
    damp = env._joint_damping[env._obj_dof]
    ratio = damp / env._damping0
    assert (ratio >= 0.5 - 1e-6).all() and (ratio <= 2.0 + 1e-6).all()
    assert not torch.allclose(ratio, ratio[:1])
    mj = env.solver.mjw_model.dof_damping.numpy()  # [worlds, nv]: what MuJoCo integrates
    per_world = sorted(float(v) for v in damp)
    assert all(any(abs(x - v) < 1e-6 for x in mj[w]) for w, v in enumerate(damp.tolist())), (mj, per_world)

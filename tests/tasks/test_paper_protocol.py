"""The `paper` protocol's VTDexManip settings (tasks.cfg.PROTOCOLS["paper"]), one test per setting, and the
rebuild of a run recorded under the protocol's earlier settings."""

import math

import pytest
import torch
from dexmani_warp.tasks import make_env
from dexmani_warp.tasks.cfg import PROTOCOLS, task_overrides

from dexmani_warp.rl.ppo import ppo_overrides

# PROTOCOLS["paper"] as runs recorded it before it took VTDexManip's placement, drive, rate and PPO input
OLD_PAPER = {
    "privileged_critic": False,
    "action_noise": 0.05,
    "reset.joint_noise": 0.3,
    "reset.wrist_pos_noise": 0.01,
    "reset.wrist_rot_noise": 0.1,
    "reset.object_dynamics_scale": 2.0,
}

_ENVS: dict = {}


def paper_env(task: str = "cap", n: int = 4, **extra):
    """A cached ``n``-world LEAP env of ``task`` under the paper protocol (``extra``: --env strings)."""
    key = (task, n, tuple(sorted(extra.items())))
    if key not in _ENVS:
        kw = task_overrides([f"{k}={v}" for k, v in extra.items()], "paper")
        _ENVS[key] = make_env(task, "leap", n, "cpu", seed=0, **kw)
    return _ENVS[key]


def test_control_rate_is_vtdexmanips_60_hz():
    env = paper_env()
    assert env.cfg.sim.control_hz == 60.0 and env._substeps == 4  # 1/240 s physics, 1/60 s per action
    assert task_overrides(["sim.control_hz=20"], "paper")["sim"].substeps == 12  # --env sim.* overrides
    # one sim.* entry keeps the protocol's others
    assert task_overrides(["sim.iterations=7"], "paper")["sim"].control_hz == 60.0


def test_hand_starts_flat_above_the_cap_and_action_0_does_not_grasp():
    env = paper_env()
    top = torch.tensor(env.scene.object_top)
    tips = env.fingertip_world()[:, 1:5]  # index .. ring pads
    over = tips[..., 2].mean(1) - top
    assert bool(((over > 0.035) & (over < 0.085)).all()), over  # ~6 cm above the cap top, +-1 cm root
    assert int(env.contact.sum()) == 0
    most = torch.zeros(env.num_envs, dtype=torch.long)
    for _ in range(15):  # action 0 (mid-range targets) held from reset
        env.step(torch.zeros(env.num_envs, env.num_actions))
        most = torch.maximum(most, env.contact.sum(-1))
    assert int(most.max()) < 2, most  # no world grasps the cap with two fingers
    env._reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))


def test_reset_pose_is_zero_plus_5_percent_of_each_range():
    env = paper_env()
    lo, hi = env._lo, env._hi
    assert torch.equal(env._q0, torch.zeros_like(env._q0).clamp(lo, hi))  # every joint at 0
    env._reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))
    q, qd = env.joint_q, env.joint_qd
    assert bool((q >= 0.05 * lo - 1e-5).all() and (q <= 0.05 * hi + 1e-5).all())  # 0 + 0.05 U(lo, hi)
    assert float(q.abs().max()) > 0.01  # drawn, not the bare default
    assert 0.0 < float(qd.abs().max()) <= 0.1 + 1e-6  # VTDexManip's +-0.1 rad/s


def test_hand_drive_is_the_shadows_scaled_by_finger_length():
    from dexmani_warp.hands import load_hand
    from dexmani_warp.hands.drive import drive_scale

    assert drive_scale(load_hand("shadow")) == pytest.approx(1.0)
    s = drive_scale(load_hand("leap"))
    assert 1.1 < s < 1.3  # LEAP's fingers 12.9 cm, the Shadow's 10.7 cm
    env = paper_env()
    dofs = slice(env._hd, env._hd + env.num_actions)  # world 0's hand DOFs
    ke = env.model.joint_target_ke.numpy()[dofs]
    kd = env.model.joint_target_kd.numpy()[dofs]
    effort = env.model.joint_effort_limit.numpy()[dofs]
    assert ke == pytest.approx([1.0 * s] * 16, rel=1e-5) and kd == pytest.approx([0.1 * s] * 16, rel=1e-5)
    assert effort == pytest.approx([0.9 * s] * 16, rel=1e-5)


def test_hand_gravity_is_compensated():
    env = paper_env()
    gc = env.solver.mjw_model.body_gravcomp.numpy()[0]
    mjc_to_newton = env.solver.mjc_body_to_newton.numpy()[0]
    hand = env.scene.hands[0]
    bodies = range(hand.body_offset, hand.body_offset + hand.body_count)
    hand_gc = [gc[i] for i, b in enumerate(mjc_to_newton) if b in bodies]
    assert hand_gc and all(g == 1.0 for g in hand_gc)
    # the flat hand held at 0 does not sag (with gravity the weak drive leaves up to 0.04 rad after 1 s)
    env._reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))
    noise, env.cfg.action_noise = env.cfg.action_noise, 0.0
    a = torch.tensor(env.hand.target_to_action([0.0] * env.num_actions), dtype=torch.float32)
    for _ in range(60):
        env.step(a.expand(env.num_envs, -1))
    env.cfg.action_noise = noise
    assert float(env.joint_q.abs().max()) < 2e-3
    env._reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))


def test_cap_is_damped_by_vtdexmanips_0_1_without_friction_and_stops_at_once():
    env = paper_env()
    damping = env._joint_damping[env._obj_dof]
    assert torch.allclose(damping, torch.full_like(damping, 0.1))
    assert float(env._joint_friction[env._obj_dof].abs().max()) == 0.0
    # a cap spun and left alone (the flat hand touches nothing) stops within its time constant
    # I/c <= 0.3 ms: one control step (16.7 ms) later nothing of 5 rad/s is left
    env._reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))
    env._qd[:, env._od] = 5.0
    env.simulate()
    assert float(env._qd[:, env._od].abs().max()) < 0.05


def test_faucet_takes_vtdexmanips_damping_and_keeps_its_friction_and_placement():
    env = paper_env("faucet", n=2)
    damping = env._joint_damping[env._obj_dof]
    assert torch.allclose(damping, torch.full_like(damping, 0.1))
    assert torch.allclose(env._joint_friction[env._obj_dof], torch.full_like(damping, 0.05))  # manifest
    over = env.fingertip_world()[:, 1:5, 2].mean(1) - torch.tensor(env.scene.object_top)
    assert bool((over > 0.035).all()), over
    assert env._substeps == 4


def test_ppo_reads_vtdexmanips_joint_input_under_paper():
    from dexmani_warp.rl.build import BuildCfg, wrap_for_method

    env = paper_env()
    joints = env.get_observations()["joints"]
    assert joints.shape == (env.num_envs, 2 * env.num_actions)  # 16 scaled positions + 16 velocities
    assert float(joints[:, :16].abs().max()) <= 1.0 + 0.1  # [-1, 1] plus observation noise
    cfg = BuildCfg(task="cap", hand="leap", protocol="paper", preset="cpu")
    assert cfg.preset == "paper"  # the protocol fixes the supplement's PPO table
    _, runner_cfg = wrap_for_method(cfg, env)
    assert runner_cfg["obs_groups"] == {"actor": ["joints"], "critic": ["joints"]}
    assert runner_cfg["num_steps_per_env"] == 32 and runner_cfg["algorithm"]["gamma"] == 0.96
    cfg = BuildCfg(task="cap", hand="leap", protocol="paper", env=["ppo.actor_obs=policy", "ppo.preset=cpu"])
    assert cfg.preset == "cpu" and cfg.ppo().actor_obs == "policy"  # --env ppo.* overrides
    with pytest.raises(ValueError, match="ppo.nope"):
        ppo_overrides(["ppo.nope=1"], "paper")


def test_paper_settings_are_typed_overridable_and_checked():
    kw = task_overrides(["hand_drive=asset", "hand_placement=pregrasp", "reset.joint_range_noise=0"], "paper")
    assert (kw["hand_drive"], kw["hand_placement"], kw["reset"].joint_range_noise) == ("asset", "pregrasp", 0)
    assert kw["hand_gravity"] is False and kw["object_joint"] == "vtdexmanip"
    with pytest.raises(ValueError, match="TaskCfg.hand_drive"):
        make_env("cap", "leap", 1, "cpu", hand_drive="shadow")
    with pytest.raises(ValueError, match="sim.control_hz=x"):
        task_overrides(["sim.control_hz=x"], "paper")
    assert PROTOCOLS["default"] == {}  # the fast-learning protocol stays as it is


def test_a_run_recorded_under_the_old_paper_settings_rebuilds_its_env():
    from dexmani_warp.rl.build import BuildCfg, make_task_env, wrap_for_method

    old = BuildCfg(
        task="cap", hand="leap", protocol="paper", preset="throughput", protocol_settings=OLD_PAPER
    )
    assert old.preset == "throughput" and old.ppo().actor_obs == "policy"
    back = BuildCfg.from_dict(old.to_dict())
    assert back.protocol_settings == OLD_PAPER and back.preset == "throughput"
    env = make_task_env(back, num_envs=2)
    assert env._substeps == 12 and env.cfg.hand_placement == "pregrasp" and env.cfg.hand_drive == "asset"
    assert env.cfg.reset.joint_noise == 0.3 and env.cfg.reset.object_dynamics_scale == 2.0
    assert env.get_observations()["policy"].shape == (2, 53)  # q, qd, tactile, last action
    assert float(env.model.joint_target_ke.numpy()[env._hd]) == pytest.approx(3.0)  # LEAP's USD drive
    _, runner_cfg = wrap_for_method(back, env)
    assert runner_cfg["obs_groups"] == {"actor": ["policy"], "critic": ["critic"]}


def test_env_counts_sensed_contacts_per_state():
    env = paper_env()
    env.pop_episode_stats()
    env.step(torch.zeros(env.num_envs, env.num_actions))
    stats = env.pop_episode_stats()
    assert stats["states"] == env.num_envs
    assert 0.0 <= stats["tactile_two"] <= stats["states"] and stats["tactile_sum"] >= 0.0
    assert not math.isnan(stats["tactile_sum"])

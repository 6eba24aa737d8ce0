"""Bad task configuration fails early with an error naming the field and value."""

import pytest
from dexmani_warp.tasks import SimCfg, task_cfg

from dexmani_warp.rl.ppo import ppo_preset


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"split": "train"}, "TaskCfg.split"),
        ({"num_envs": 0}, "TaskCfg.num_envs"),
        ({"sim": SimCfg(dt=1 / 250)}, "SimCfg.dt"),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_task_cfg_errors(kw, msg):
    with pytest.raises(ValueError, match=msg):
        task_cfg("cap", **kw)


def test_task_defaults_follow_the_supplement():
    assert task_cfg("cap").episode_length == 500 and task_cfg("cap").reward.touch_gate
    assert task_cfg("faucet").episode_length == 500 and not task_cfg("faucet").reward.touch_gate
    rot = task_cfg("rotate")
    assert rot.episode_length == 600 and rot.reward.success_bonus == 250.0
    assert task_cfg("cap").sim.substeps == 12
    with pytest.raises(ValueError, match="task"):
        task_cfg("cup")


def test_ppo_presets():
    p = ppo_preset("paper").to_runner_cfg()
    a = p["algorithm"]
    assert p["num_steps_per_env"] == 32 and ppo_preset("paper").num_envs == 200
    assert (a["num_mini_batches"], a["num_learning_epochs"], a["learning_rate"]) == (4, 10, 3e-4)
    assert (a["gamma"], a["lam"], a["clip_param"], a["desired_kl"], a["entropy_coef"]) == (
        0.96,
        0.95,
        0.2,
        0.016,
        0,
    )
    assert p["actor"]["hidden_dims"] == [1024, 1024, 512] and p["actor"]["activation"] == "elu"
    assert p["actor"]["distribution_cfg"]["init_std"] == 0.8
    assert ppo_preset("throughput").num_envs >= 4096
    with pytest.raises(ValueError, match="preset"):
        ppo_preset("fast")


def test_sim_overrides_from_the_command_line():
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    sim = sim_cfg_from_strings(["dt=1/120", "iterations=20", "use_graph=false", "broad_phase=sap"])
    assert sim.dt == pytest.approx(1 / 120) and sim.substeps == 6
    assert (sim.iterations, sim.use_graph, sim.broad_phase) == (20, False, "sap")
    assert sim_cfg_from_strings([]) == SimCfg()
    for bad, msg in [
        (["itertions=3"], "itertions"),
        (["njmax=many"], "SimCfg.njmax"),
        (["use_graph=maybe"], "SimCfg.use_graph"),
        (["broad_phase=bvh"], "SimCfg.broad_phase"),
        (["collide_every=0"], "SimCfg.collide_every"),
        (["solver_loop=while"], "SimCfg.solver_loop"),
        (["tolerance=0"], "SimCfg.tolerance"),
        (["dt"], "FIELD=VALUE"),
    ]:
        with pytest.raises(ValueError, match=msg):
            sim_cfg_from_strings(bad)


def test_contact_gap_follows_collide_every_unless_given():
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    assert SimCfg().contact_gap == 1e-5  # a pass every substep: the gap changes the work, not the physics
    assert SimCfg(collide_every=2).contact_gap == 0.005  # it decides what the substeps between passes see
    assert sim_cfg_from_strings(["collide_every=2", "contact_gap=0.002"]).contact_gap == 0.002
    with pytest.raises(ValueError, match="SimCfg.contact_gap"):
        SimCfg(contact_gap=-0.001)


def test_reward_fields_from_env_land_on_the_tasks_own_reward_config():
    from dexmani_warp.tasks.cfg import task_overrides

    kw = task_overrides(["reward.w_vel=2", "reward.success_bonus=7"], "paper")
    assert kw["reward"] == {"w_vel": 2.0, "success_bonus": 7.0}
    cap, faucet = task_cfg("cap", **kw).reward, task_cfg("faucet", **kw).reward
    assert (cap.w_vel, cap.success_bonus, cap.touch_gate) == (2.0, 7.0, True)  # the rest stays the task's
    assert (faucet.w_vel, faucet.touch_gate) == (2.0, False)
    assert task_cfg("rotate", **kw).reward.success_bonus == 7.0
    with pytest.raises(ValueError, match="reward.touch_gate: task 'rotate' has RotateRewardCfg"):
        task_cfg("rotate", **task_overrides(["reward.touch_gate=false"]))
    with pytest.raises(ValueError, match="not a valid float for reward.w_vel"):
        task_overrides(["reward.w_vel=fast"])


def test_protocols_and_task_overrides():
    from dexmani_warp.tasks.cfg import PROTOCOLS, task_overrides

    assert task_overrides() == {}
    kw = task_overrides(protocol="paper")
    assert kw["privileged_critic"] is False and kw["action_noise"] == 0.05
    assert kw["reset"].joint_range_noise == 0.05 and kw["sim"].control_hz == 60.0
    items = ["reset.joint_noise=0.1", "obs.tactile_model=literal", "privileged_critic=1"]
    kw = task_overrides(items, "paper")
    assert kw["reset"].joint_noise == 0.1 and kw["obs"].tactile_model == "literal" and kw["privileged_critic"]
    assert set(PROTOCOLS) >= {"default", "paper"}
    for bad, msg in ((["nope=1"], "unknown field"), (["action_noise=x"], "not a valid float"),
                     (["seed=3"], "set by the command itself"), (["split=unseen"], "set by the command"),
                     (["episode_length=9"], "set by the command"), (["reset.joint_noise"], "field=value")):
        with pytest.raises(ValueError, match=msg):
            task_overrides(bad)
    with pytest.raises(ValueError, match="--protocol"):
        task_overrides(protocol="hard")

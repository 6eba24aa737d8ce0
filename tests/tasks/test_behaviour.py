"""Success detection, masked resets, NaN recovery and fingertip Jacobians on LEAP (CPU, N = 2)."""

import math

import newton
import pytest
import torch

from dexmani_warp.quat import quat_mul


def _zero(env):
    return torch.zeros(env.num_envs, env.num_actions)


def test_scripted_cap_turn_succeeds(env_factory):
    env = env_factory("cap")
    env.step(_zero(env))
    env.pop_episode_stats()
    ep_len = env.episode_length_buf.clone()
    env._q[0, env._oc] = env._angle0[0] + 2 * math.pi + 0.05  # world 0: cap turned a full revolution
    _, rew, dones, extras = env.step(_zero(env))
    assert dones.tolist() == [1, 0] and not extras["time_outs"][0]
    assert bool(env.last_success[0]) and env.last_episode_angle[0] >= 2 * math.pi
    assert rew[0] > rew[1] + 4.0  # success bonus 5 (and min(θ,7) term)
    assert env.episode_length_buf[0] == 0 and env.episode_length_buf[1] == ep_len[1] + 1
    s = env.pop_episode_stats()
    assert s["episodes"] == 1 and s["successes"] == 1


def test_scripted_object_rotation_unwraps(env_factory):
    env = env_factory("rotate")
    env._reset_worlds(torch.ones(2, dtype=torch.bool))
    start = env.object_pose[0].clone()
    th0 = float(env.theta[0])
    done = False
    for k in range(1, 9):  # 8 x 45°: each step below π, so the unwrapped angle reaches 2π
        yaw = k * math.pi / 4 + 0.02
        q = torch.tensor([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
        pose = start.clone()
        pose[3:] = quat_mul(q, env._start[0, 3:])
        env._q[0, env._oc : env._oc + 7] = pose
        env._qd[0, env._od : env._od + 6] = 0.0
        newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
        theta_before = float(env.theta[0])
        _, _, dones, _ = env.step(_zero(env))
        if dones[0]:
            done = True
            break
    assert done and bool(env.last_success[0]), (th0, theta_before)
    assert env.last_episode_angle[0] >= 2 * math.pi


def test_reset_touches_only_ended_worlds(env_factory):
    env = env_factory("cap")
    for _ in range(3):
        env.step(torch.rand(2, env.num_actions) * 2 - 1)
    q, qd = env._q.clone(), env._qd.clone()
    bq = env._body_q.clone()
    ep = env.episode_length_buf.clone()
    env._reset_worlds(torch.tensor([True, False]))
    assert (
        torch.equal(env._q[1], q[1]) and torch.equal(env._qd[1], qd[1]) and torch.equal(env._body_q[1], bq[1])
    )
    assert env.episode_length_buf[0] == 0 and env.episode_length_buf[1] == ep[1]
    assert not torch.equal(env._q[0], q[0])
    hand0 = env.joint_q[0]
    assert bool(((hand0 >= env._lo - 1e-6) & (hand0 <= env._hi + 1e-6)).all())
    assert float((hand0 - env._q0).abs().max()) <= env.cfg.reset.joint_noise + 1e-6
    # through step(): a time-out of world 1 only
    env.episode_length_buf[1] = env.max_episode_length - 1
    before = env.episode_length_buf[0].item()
    _, _, dones, extras = env.step(_zero(env))
    assert dones.tolist() == [0, 1] and extras["time_outs"].tolist() == [False, True]
    assert env.episode_length_buf.tolist() == [before + 1, 0]


def test_exploded_world_is_reset_and_counted(env_factory):
    env = env_factory("faucet")
    env.step(_zero(env))
    env.pop_episode_stats()
    env._qd[1, env._hd] = float("nan")
    obs, rew, dones, _ = env.step(_zero(env))
    assert dones[1] == 1 and torch.isfinite(rew).all()
    assert all(torch.isfinite(v).all() for v in obs.values())
    assert env.pop_episode_stats()["exploded"] >= 1
    obs, rew, _, _ = env.step(_zero(env))  # the world keeps running after the reset
    assert torch.isfinite(env._q).all() and torch.isfinite(rew).all()


def test_fingertip_jacobian_matches_finite_differences(env_factory):
    env = env_factory("cap")
    eps = 1e-3
    p0 = env.fingertip_pos.clone()
    J = env.fingertip_jac.clone()
    q = env.joint_q.clone()
    active = env.active
    err = 0.0
    for k in range(env.num_actions):
        env.joint_q.copy_(q)
        env.joint_q[:, k] += eps
        newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
        env.kin.update(env.state)
        fd = (env.fingertip_pos - p0) / eps
        err = max(err, float((fd[:, active] - J[:, active, :, k]).abs().max()))
    env.joint_q.copy_(q)
    newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
    env.kin.update(env.state)
    assert float(J.abs().max()) > 0.01
    assert err < 2e-3, err


def test_captured_graph_matches_plain_loop(env_factory):
    from dexmani_warp.tasks import SimCfg

    graph = env_factory("cap", seed=5)
    plain = env_factory("cap", seed=5, sim=SimCfg(use_graph=False))
    gen = torch.Generator().manual_seed(3)
    for _ in range(4):
        a = torch.rand(2, graph.num_actions, generator=gen) * 2 - 1
        graph.step(a)
        plain.step(a)
    assert torch.allclose(graph._q, plain._q, atol=1e-5), (graph._q - plain._q).abs().max()
    assert torch.allclose(graph.fingertip_jac, plain.fingertip_jac, atol=1e-5)
    assert torch.equal(graph.forces.normal > 0, plain.forces.normal > 0)


def test_contact_buffer_follows_the_solver_capacity(env_factory):
    """By default Newton's contact buffer holds what MuJoCo can take (nconmax per world)."""
    from dexmani_warp.tasks import SimCfg

    env = env_factory("cap")
    assert env._contacts.rigid_contact_max == env.solver.get_max_contact_count() == 2 * env.cfg.sim.nconmax
    own = env_factory("cap", sim=SimCfg(rigid_contact_max=0))
    assert own._contacts.rigid_contact_max > env._contacts.rigid_contact_max


def test_simulate_with_actions_moves_the_targets_like_step(env_factory):
    """``env.simulate(actions)`` (benchmarks) sets the same joint targets as ``env.step`` would."""
    env = env_factory("cap", seed=11)
    a = torch.full((2, env.num_actions), 0.5)
    env.simulate(a)
    tgt = env._tgt[:, env._hc : env._hc + env.num_actions]
    assert torch.allclose(tgt, env.action_to_target(a))


def test_collide_every_reuses_the_contact_set_between_passes(env_factory):
    """``collide_every=k``: one collision pass per k substeps; the solver sees the contacts in between."""
    from dexmani_warp.tasks import SimCfg

    counts = {}
    for k in (1, 3):
        env = env_factory("cap", seed=2, sim=SimCfg(use_graph=False, collide_every=k))
        calls = [0]
        collide = env._pipe.collide

        def counted(*a, collide=collide, calls=calls):
            calls[0] += 1
            return collide(*a)

        env._pipe.collide = counted
        for _ in range(3):
            env.step(torch.full((2, env.num_actions), 0.3))
        counts[k] = calls[0]
        assert int(env._contacts.rigid_contact_count.numpy()[0]) > 0
        assert torch.isfinite(env.joint_q).all()
    subs = SimCfg().substeps
    assert counts == {1: 3 * subs, 3: 3 * subs // 3}


def test_fixed_bases_are_filtered_from_the_table_without_changing_the_physics():
    """No table pairs for a bottle welded to the world (its contacts were dropped by the solver anyway)."""
    from dexmani_warp.tasks import SimCfg, make_env

    def table_base_pairs(env):
        m = env.model
        world, body = m.shape_world.numpy(), m.shape_body.numpy()
        bases = {i for i, label in enumerate(m.body_label) if label.endswith("object/base")}
        assert len(bases) == env.num_envs
        pairs = m.shape_contact_pairs.numpy()
        return sum(
            1 for a, b in pairs if (world[a] < 0 and body[b] in bases) or (world[b] < 0 and body[a] in bases)
        )

    filtered = make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_00",))
    unfiltered = SimCfg(filter_fixed_bases=False)
    plain = make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_00",), sim=unfiltered)
    assert table_base_pairs(filtered) == 0 < table_base_pairs(plain)
    gen = torch.Generator().manual_seed(1)
    for _ in range(4):
        a = torch.rand(2, filtered.num_actions, generator=gen) * 2 - 1
        filtered.step(a)
        plain.step(a)
    err = (filtered.joint_q - plain.joint_q).abs().max()
    assert err < 1e-4, err


def test_contact_gap_changes_the_work_not_the_physics():
    """Collision every substep: a contact found at a positive distance never becomes a constraint row
    (MuJoCo's margin is 0, the solver reads the distance at the poses it was found at), so the default gap
    of 0.01 mm steps exactly as 0.1 mm, 1 mm and 5 mm with fewer narrow-phase pairs (docs/tasks.md, "Why
    these settings")."""
    from dexmani_warp.tasks import SimCfg, make_env

    gaps = (0.005, 0.001, 1e-4, 1e-5)
    envs = [
        make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_01",), sim=SimCfg(contact_gap=g))
        for g in gaps
    ]
    gen = torch.Generator().manual_seed(1)
    pairs, rows = [0] * len(gaps), 0
    for _ in range(6):
        a = torch.rand(2, envs[0].num_actions, generator=gen) * 2 - 1
        for k, env in enumerate(envs):
            env.step(a)
            pairs[k] += int(env._pipe.broad_phase_pair_count.numpy()[0])
        rows += int(envs[0].solver.mjw_data.nefc.numpy().sum())
    # the fingers touched the cap; less narrow-phase work
    assert rows > 0 and pairs[0] > pairs[1] > pairs[2] >= pairs[3]
    assert SimCfg().contact_gap == gaps[-1]
    for env in envs[1:]:
        assert (envs[0].joint_q - env.joint_q).abs().max() < 1e-6


def test_solver_settings_reach_mujoco_warp(env_factory):
    """``SimCfg`` caps and tolerances are what MuJoCo-Warp runs with (throughput levers, docs/tasks.md)."""
    from dexmani_warp.tasks import SimCfg

    sim = SimCfg(iterations=4, ls_iterations=6, tolerance=1e-5, ls_tolerance=0.05, solver_loop="unrolled")
    opt = env_factory("cap", sim=sim).solver.mjw_model.opt
    assert (opt.iterations, opt.ls_iterations, opt.graph_conditional) == (4, 6, False)
    assert float(opt.tolerance.numpy()[0]) == pytest.approx(1e-5)
    assert float(opt.ls_tolerance.numpy()[0]) == pytest.approx(0.05)
    default = env_factory("cap").solver.mjw_model.opt
    assert default.graph_conditional
    assert float(default.tolerance.numpy()[0]) == pytest.approx(1e-4)  # SimCfg's, not MuJoCo-Warp's 1e-6


def test_buffer_capacities_change_the_work_not_the_physics():
    """``njmax`` and ``nconmax`` are capacities: while no world needs more rows or contacts than they hold,
    the defaults' 180 / 32 step exactly as larger buffers (200 / 64)."""
    from dexmani_warp.tasks import SimCfg, make_env

    sims = (SimCfg(njmax=200, nconmax=64), SimCfg())
    assert (sims[1].njmax, sims[1].nconmax) == (180, 32)
    envs = [make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_01",), sim=s) for s in sims]
    gen = torch.Generator().manual_seed(1)
    rows = 0
    for _ in range(6):
        a = torch.rand(2, envs[0].num_actions, generator=gen) * 2 - 1
        for env in envs:
            env.step(a)
        rows += int(envs[1].solver.mjw_data.nefc.numpy().sum())
    stats = envs[1].pop_episode_stats()
    assert rows > 0  # the fingers touched the cap
    assert stats["row_overflow"] == 0 and stats["contact_overflow"] == 0
    assert (envs[0].joint_q - envs[1].joint_q).abs().max() < 1e-6
    assert torch.equal(envs[0].tactile, envs[1].tactile)


def test_unrolled_solver_loop_gives_the_same_physics(env_factory):
    """``solver_loop="unrolled"`` runs every iteration pass (converged worlds return early): same states."""
    from dexmani_warp.tasks import SimCfg

    qs = []
    for loop in ("conditional", "unrolled"):
        env = env_factory("cap", seed=4, sim=SimCfg(iterations=6, solver_loop=loop))
        for _ in range(3):
            env.step(torch.full((2, env.num_actions), 0.4))
        qs.append(env.joint_q.clone())
    assert torch.allclose(qs[0], qs[1], atol=1e-6)


def test_constraint_row_overflow_is_counted():
    """A world whose constraint rows outgrow ``SimCfg.njmax`` is counted per control step (stats and log);
    with the default buffer none is; ``rows_peak`` is the most rows a world needed. The same for the pooled
    contact buffer (``nconmax`` per world): ``contact_overflow`` counts the control steps past it,
    ``contacts_peak`` the most contacts per world of one collision pass."""
    from dexmani_warp.tasks import SimCfg, make_env

    tight = make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_01",), sim=SimCfg(njmax=4, nconmax=1))
    roomy = make_env("cap", "leap", 2, "cpu", seed=4, objects=("cap_01",))
    gen = torch.Generator().manual_seed(1)
    logged = 0.0
    for _ in range(6):
        a = torch.rand(2, tight.num_actions, generator=gen) * 2 - 1
        logged += float(tight.step(a)[3]["log"]["/task/row_overflow"])
        roomy.step(a)
    stats = tight.pop_episode_stats()
    assert stats["row_overflow"] > 0 and stats["row_overflow"] == logged
    assert stats["rows_peak"] > 4  # MuJoCo-Warp reports the rows a world asked for, past the cap
    roomy_stats = roomy.pop_episode_stats()
    assert roomy_stats["row_overflow"] == 0 and 0 < roomy_stats["rows_peak"] <= roomy.cfg.sim.njmax
    assert stats["contact_overflow"] > 0 and stats["contacts_peak"] > 1  # Newton counts past the capacity
    assert roomy_stats["contact_overflow"] == 0 and 0 < roomy_stats["contacts_peak"] <= roomy.cfg.sim.nconmax
    assert not tight._overflow.any()  # the bits are cleared after each control step
    again = tight.pop_episode_stats()
    assert again["rows_peak"] == 0 and again["contacts_peak"] == 0  # peaks since the last pop


@pytest.mark.parametrize("stiff", [False, True])
def test_shadow_open_hand_rests_on_its_joint_limits(stiff, monkeypatch):
    """Actions of -1 put every target on a lower limit. With Newton's limit gains (1e4 N·m/rad, 10 N·m·s/rad)
    the Shadow's J4 joints bounce there at 0.1-0.3 rad/s; the metadata's 1e3 / 3 hold them (docs/tasks.md
    "Why the Shadow hand has its own joint-limit gains and default pose")."""
    import dataclasses

    from dexmani_warp.tasks import make_env

    import dexmani_warp.hands as hands

    if stiff:
        real = hands.load_hand
        monkeypatch.setattr(
            hands,
            "load_hand",
            lambda name: dataclasses.replace(
                real(name), limit_ke=(1e4,) * real(name).num_dofs, limit_kd=(10.0,) * real(name).num_dofs
            ),
        )
    env = make_env("cap", "shadow", 2, "cpu", seed=0)
    a = -torch.ones(2, env.num_actions)
    speed = []
    for k in range(30):
        env.step(a)
        if k >= 20:
            speed.append(float(env.joint_qd.abs().max()))
    # stiff limits keep bouncing (0.10-0.16 rad/s in every step); soft ones settle (0.04 falling to 0.003)
    assert (min(speed) > 0.05) if stiff else (max(speed) < 0.1 and min(speed) < 0.01), speed

"""Rotate Object at action 0: the hand starts clear of the free object and leaves it where it was placed."""

import newton
import torch
from dexmani_warp.tasks import make_env
from dexmani_warp.tasks.rotate_object import TIP_CLEARANCE

torch.set_num_threads(1)
# a round object (the ones that passed the drift limit every episode), a tall one, a box and a mug
OBJECTS = ("ellipsoid_01", "cylinder_00", "box_04", "mug_00")


def test_action_zero_leaves_every_object_in_place_for_a_whole_episode():
    steps = 20  # the knock came in the control step the fingers reached the action-0 pose (step 2)
    env = make_env("rotate", "leap", 4, device="cpu", objects=OBJECTS, episode_length=steps)
    assert sorted(env.scene.object_names) == sorted(OBJECTS)
    # at the action-0 pose every active fingertip is TIP_CLEARANCE above the object's top
    mid = env.action_to_target(torch.zeros(4, env.num_actions))
    env.joint_q.copy_(mid)
    newton.eval_fk(env.model, env.state.joint_q, env.state.joint_qd, env.state)
    env.kin.update(env.state)
    tip_z = env.fingertip_world()[:, env.active, 2]
    top = torch.as_tensor(env.scene.object_top)
    assert bool((tip_z.amin(-1) >= top + TIP_CLEARANCE - 1e-4).all()), (tip_z.amin(-1), top)
    env._reset_worlds(torch.ones(4, dtype=torch.bool))
    start = env.object_pose[:, :3].clone()
    zero = torch.zeros(4, env.num_actions)
    for t in range(steps):
        _, _, dones, info = env.step(zero)
        if t < steps - 1:
            assert not bool(dones.any()), f"step {t + 1}: an episode ended (drift {env.drift.tolist()} m)"
            assert float(env.drift.max()) < 1e-3 and float(env.tilt.max()) < 0.02, (env.drift, env.tilt)
            assert float((env.object_pose[:, :3] - start).norm(dim=-1).max()) < 1e-3
    assert bool(info["time_outs"].all())  # the whole episode, ended by its length only

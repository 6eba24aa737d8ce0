"""The encoder history's frame cadence (``WrapperConfig.frame_hz``): a frame every
round(control_hz / frame_hz) control steps, z held in between, resets carried to the next frame;
encode_every rounded up to frames."""

from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict

from dexmani_warp.rl.wrappers import MethodEnv, WrapperConfig, frame_steps

N, H, S = 3, 4, 8


class StubEnv:
    """The task-env attributes MethodEnv reads; ``dones[t]`` [N] bool: envs done at step t (1-based)."""

    def __init__(self, control_hz: float | None):
        self.num_envs, self.device, self.max_episode_length, self.num_actions = N, "cpu", 100, 2
        self.joint_q = torch.zeros(N, 2)
        self.tactile = torch.zeros(N, 5, dtype=torch.bool)
        self.episode_length_buf = torch.zeros(N, dtype=torch.long)
        self.cfg = SimpleNamespace(sim=SimpleNamespace(control_hz=control_hz))
        self.t, self.dones = 0, {}

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": torch.zeros(N, 1), "critic": torch.zeros(N, 1)}, batch_size=[N])

    def step(self, actions):
        self.t += 1
        done = self.dones.get(self.t, torch.zeros(N, dtype=torch.bool))
        return self.get_observations(), torch.zeros(N), done.long(), {}


class StubCamera:
    """Frame k of every env is filled with k (0-based render count); records the reset masks."""

    def __init__(self):
        self.renders, self.resets = 0, []

    def render(self) -> torch.Tensor:
        img = torch.full((N, 3, S, S), self.renders, dtype=torch.uint8)
        self.renders += 1
        return img

    def reset(self, mask: torch.Tensor) -> None:
        self.resets.append(mask.clone())


class StubPrior:
    """z = the frames' values oldest first [B, H]: every pass returns what the history holds."""

    def __init__(self):
        self.config = SimpleNamespace(history=H, image_size=S)
        self.calls = 0

    def encode(self, rgb, tactile):
        self.calls += 1
        return rgb.float().mean((2, 3, 4))


def _wrap(control_hz, **kw):
    env, cam, prior = StubEnv(control_hz), StubCamera(), StubPrior()
    wenv = MethodEnv(env, WrapperConfig(use_encoder=True, **kw), prior=prior, camera=cam)
    return env, cam, prior, wenv


def _run(wenv, steps):
    zs = [wenv.get_observations()["z"].clone()]
    for _ in range(steps):
        obs, *_ = wenv.step(torch.zeros(N, wenv.num_actions))
        zs.append(obs["z"].clone())
    return zs


def test_frame_steps():
    assert frame_steps(60.0, 30.0) == 2 and frame_steps(120.0, 30.0) == 4
    assert frame_steps(20.0, 30.0) == 1 and frame_steps(30.0, 30.0) == 1  # never fewer than one step
    assert frame_steps(None, 30.0) == 1 and frame_steps(60.0, None) == 1
    with pytest.raises(ValueError, match="frame_hz"):
        WrapperConfig(frame_hz=0.0)


def test_frames_at_the_human_rate_at_60_hz():
    env, cam, prior, wenv = _wrap(60.0)
    assert wenv.frame_every == 2 and wenv.encode_every_frames == 1
    zs = _run(wenv, 8)  # observations 0..8: frames at 0, 2, 4, 6, 8
    assert cam.renders == 5 and prior.calls == 5
    for k in range(1, 9, 2):
        assert torch.equal(zs[k], zs[k - 1])  # held between frames
    assert torch.equal(zs[8][0], torch.tensor([1.0, 2.0, 3.0, 4.0]))  # consecutive frames, oldest first


def test_a_reset_between_frames_restarts_at_the_next_frame():
    env, cam, prior, wenv = _wrap(60.0)
    env.dones[3] = torch.tensor([False, True, False])  # observation 3: no frame
    zs = _run(wenv, 4)
    assert torch.equal(zs[3], zs[2])
    assert torch.equal(cam.resets[-1], torch.tensor([False, True, False]))  # the frame of observation 4
    assert torch.equal(zs[4][1], torch.full((H,), 2.0))  # env 1: H copies of its first frame
    assert torch.equal(zs[4][0], torch.tensor([0.0, 0.0, 1.0, 2.0]))


def test_encode_every_counts_control_steps_rounded_up_to_frames():
    env, cam, prior, wenv = _wrap(60.0, encode_every=4)
    assert wenv.encode_every_frames == 2
    _run(wenv, 8)
    assert cam.renders == 5 and prior.calls == 3  # z at observations 0, 4, 8
    env, cam, prior, wenv = _wrap(60.0, encode_every=3)
    assert wenv.encode_every_frames == 2


@pytest.mark.parametrize("kw", [{"frame_hz": None}, {}])
def test_a_frame_every_step_at_20_hz_or_without_frame_hz(kw):
    hz = 60.0 if kw else 20.0
    env, cam, prior, wenv = _wrap(hz, encode_every=3, **kw)
    assert wenv.frame_every == 1
    zs = _run(wenv, 6)
    assert cam.renders == 7 and prior.calls == 3  # z at observations 0, 3, 6
    assert torch.equal(zs[2], zs[0]) and not torch.equal(zs[3], zs[0])

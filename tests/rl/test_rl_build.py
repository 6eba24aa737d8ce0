"""rl/build.py: the configuration a checkpoint records, and what it refuses."""

import pytest

from dexmani_warp.registry import method_names
from dexmani_warp.rl.build import BuildCfg, checkpoint_build_cfg


def test_every_registered_method_is_a_build_method():
    for m in method_names():
        BuildCfg(method=m, prior="p.pt")  # accepted (a prior file is given to every method)
    with pytest.raises(ValueError, match="method: expected one of"):
        BuildCfg(method="nope")


def test_round_trip_and_preset_overrides():
    cfg = BuildCfg(task="faucet", hand="xhand", method="dexmani", prior="p.pt", preset="cpu",
                   env=["sim.dt=1/120", "ppo.actor_hidden=32,32"], num_envs=3)  # fmt: skip
    back = BuildCfg.from_dict(cfg.to_dict(), device="cuda")
    assert back == BuildCfg(**{**cfg.to_dict(), "device": "cuda"})
    assert back.ppo().actor_hidden == [32, 32] and back.envs == 3
    assert BuildCfg(preset="paper").envs == 200  # the preset's env count when num_envs is None


def test_overrides_recorded_apart_become_env_entries_after_env():
    """A checkpoint that recorded ``sim`` (SimCfg FIELD=VALUE) or ``ppo_overrides`` (PPOCfg fields), both
    applied after its env entries, rebuilds the same configs: they join ``env`` as sim.* / ppo.* entries,
    last, so they still win."""
    old = {**BuildCfg(protocol="paper").to_dict(), "env": ["sim.dt=1/120", "action_noise=0", "ppo.gamma=0.9"]}
    ppo = {"actor_hidden": [64, 32], "gamma": 0.99, "obs_normalization": False}
    cfg = BuildCfg.from_dict({**old, "sim": ["dt=1/480", "njmax=150"], "ppo_overrides": ppo})
    assert cfg.env == ["sim.dt=1/120", "action_noise=0", "ppo.gamma=0.9", "sim.dt=1/480", "sim.njmax=150",
                       "ppo.actor_hidden=64,32", "ppo.gamma=0.99", "ppo.obs_normalization=false"]  # fmt: skip
    kw = cfg.env_overrides()
    assert kw["sim"].dt == pytest.approx(1 / 480) and kw["sim"].njmax == 150 and kw["action_noise"] == 0
    assert kw["sim"].control_hz == 60.0  # the protocol's sim.* entry stays
    p = cfg.ppo()
    assert (p.actor_hidden, p.gamma, p.obs_normalization) == ([64, 32], 0.99, False)
    assert p.num_learning_epochs == 10  # the paper preset's
    assert not {"sim", "ppo_overrides"} & set(cfg.to_dict()) and BuildCfg.from_dict(cfg.to_dict()) == cfg


def test_older_checkpoints_and_refusals():
    args = dict(task="cap", hand="leap", preset=None, device="cpu", num_envs=2, sim=["iterations=9"],
                objects_root="", episode_length=None, seed=1, encode_every=1, prior=None)  # fmt: skip
    cfg = checkpoint_build_cfg("c.pt", {"args": args, "method": "ppo"})
    assert (cfg.method, cfg.preset, cfg.num_envs, cfg.seed) == ("ppo", "cpu", 2, 1)
    assert cfg.env == ["sim.iterations=9"]
    with pytest.raises(ValueError, match="c.pt: the checkpoint does not record its PPO preset"):
        checkpoint_build_cfg("c.pt", {"args": {**args, "device": None}, "method": "ppo"})
    with pytest.raises(ValueError, match="c.pt: no training configuration"):
        checkpoint_build_cfg("c.pt", None)
    with pytest.raises(ValueError, match="needs a frozen prior file"):
        BuildCfg(method="vt")
    with pytest.raises(ValueError, match="method: expected one of"):
        BuildCfg(method="sac")

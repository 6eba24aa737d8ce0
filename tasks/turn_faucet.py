"""Turn Faucet: a fixed base and a handle on a vertical revolute joint, turned clockwise by 2π (suppl. §4.1).

Same reward form as Unscrew Cap, but the velocity term is never gated by contact and the distance term sums
each fingertip's distance to its own target point on the handle (the manifest's ``fingertip_targets``, which
turn with the handle). Episode 500 control steps.
"""

from __future__ import annotations

from .cfg import CapRewardCfg, TaskCfg
from .unscrew_cap import RevoluteObjectEnv


class TurnFaucetEnv(RevoluteObjectEnv):
    """Turn Faucet (the handle joint axis points down, so a positive angle is clockwise seen from above)."""

    turn_axis_world = (0.0, 0.0, -1.0)  # clockwise seen from above: d points down


def default_cfg(task: str = "faucet", **kw) -> TaskCfg:
    """TaskCfg of Turn Faucet with the supplement's settings; keyword overrides go to TaskCfg."""
    kw.setdefault("reward", CapRewardCfg(touch_gate=False))
    kw.setdefault("episode_length", 500)
    return TaskCfg(task=task, **kw)

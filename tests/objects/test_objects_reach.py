"""objects.reach: the sampled fingertip workspace agrees with the task scene's placement, every shipped
object is in reach of the default hand, and the table in docs/objects.md is the one the code computes."""

import math

import numpy as np
import pytest
import warp as wp

from dexmani_warp.objects import reach
from dexmani_warp.objects.loader import load_manifest

wp.config.quiet = True


def test_placement_matches_the_task_scene():
    from dexmani_warp.tasks.cfg import TaskCfg
    from dexmani_warp.tasks.scene import _mean_tip_in_wrist

    from dexmani_warp.hands import load_hand

    assert reach.PALM_CLEARANCE == TaskCfg().palm_clearance
    ws = reach.workspace("leap")
    np.testing.assert_allclose(ws.tip_centre, _mean_tip_in_wrist(load_hand("leap")), atol=1e-6)
    assert ws.points.shape == (reach.SAMPLES, 5, 3) and ws.active.tolist() == [True] * 4 + [False]
    assert np.isnan(ws.points[:, 4]).all() and np.isfinite(ws.points[:, :4]).all()
    assert ws.pad_radius == pytest.approx(0.0105)  # LEAP's pad capsules


def test_criteria():
    assert math.degrees(reach.opposition(0.8)) == pytest.approx(102.68, abs=0.01)
    ws = reach.workspace("leap")
    lo, hi = reach.grasp_range(ws, 0.02)
    assert lo == pytest.approx(ws.pad_radius, abs=0.0025) and 0.05 < hi < 0.25
    assert not reach.grasp_ok(ws, 0.5 * ws.pad_radius, 0.02)  # thinner than a fingertip
    assert not reach.grasp_ok(ws, 0.3, 0.02) and not reach.push_ok(ws, 0.5, 0.02)  # beyond any finger


@pytest.mark.parametrize("task", ["cap", "rotate", "faucet"])
def test_every_shipped_object_is_in_reach_of_leap(task):
    ws = reach.workspace("leap")
    for split in ("seen", "unseen"):
        for e in load_manifest(task, split):
            assert reach.reachable(task, ws, e.radius, e.height, e.mu), (e.name, e.radius, e.height)


def test_docs_table_is_current():
    from dexmani_warp.hands import BUILTIN

    text = reach.DOCS.read_text()
    assert reach.BEGIN in text and reach.END in text
    body = text.split(reach.BEGIN)[1].split(reach.END)[0].strip()
    assert body == reach.render_table(sorted(BUILTIN)), "run `python -m dexmani_warp.objects.reach --docs`"

"""dexmani_warp.evaluation.aggregate: mean ± std over seeds, undefined metrics, the run summary."""

import numpy as np
import pytest

from dexmani_warp import evaluation


def test_aggregate_mean_std_over_seeds_and_undefined_metrics():

    def ep(obj, success, tci):
        return {"object": obj, "success": success, "angle": 1.0, "length": 5, "tci": tci}

    seed0 = [ep("a", True, 0.5), ep("b", False, float("nan"))]
    seed1 = [ep("a", False, 0.3), ep("b", False, 0.1)]
    for e in seed0 + seed1:
        e.update(ldlj=float("nan"), sparc=-2.0)
    r = evaluation.aggregate([seed0, seed1], ["a", "b"])
    assert r["success_rate"]["per_seed"] == [0.5, 0.0]
    assert r["success_rate"]["mean"] == pytest.approx(0.25)
    assert r["success_rate"]["std"] == pytest.approx(np.std([0.5, 0.0], ddof=1))
    assert r["tci"]["per_seed"] == [pytest.approx(0.5), pytest.approx(0.2)]  # NaN episodes left out
    assert r["tci_defined_per_seed"] == [1, 2]
    assert r["ldlj"]["mean"] is None and r["ldlj"]["per_seed"] == [None, None]
    assert r["tci_success"]["per_seed"][1] is None  # no successful episode in seed 1
    assert r["per_object"]["a"]["success_rate"]["per_seed"] == [1.0, 0.0]
    assert r["per_object"]["b"]["episodes_per_seed"] == [1, 1]
    one = evaluation.aggregate([seed0], ["a", "b"])
    assert one["success_rate"]["std"] is None  # one seed: no spread


def test_run_summary_holds_the_figures_of_eval_json():
    """eval.json: per (policy, split) the success rate and angle over the seeds, per object, the method."""

    def ep(obj, success):
        return {"object": obj, "success": success, "angle": 2.0, "length": 5, "tci": 0.1, "ldlj": -1.0,
                "sparc": -2.0}  # fmt: skip

    block = evaluation.aggregate(
        [[ep("a", True), ep("b", False)], [ep("a", True), ep("b", True)]], ["a", "b"]
    )
    report = {
        "results": {"mean": {"seen": block}, "sample": {"unseen": block}},
        "run": {"method": "dexmani", "guidance": "zero", "prior": "p.pt"},
        "settings": {"tag": "quick"},
    }
    s = evaluation.run_summary(report)
    assert set(s) == {"seen", "unseen_sampled", "method", "source"} and s["source"] == "eval_quick.json"
    assert s["seen"]["policy"] == "mean" and s["unseen_sampled"]["policy"] == "sample"
    assert s["seen"]["episodes"] == 4 and s["seen"]["seeds"] == 2
    assert s["seen"]["success_rate"] == pytest.approx(0.75) and s["seen"]["mean_angle"] == pytest.approx(2.0)
    assert s["seen"]["per_object"] == {"a": 1.0, "b": 0.5}
    assert s["method"] == {"method": "dexmani", "guidance": "zero", "prior": "p.pt"}


def test_quick_config_is_a_small_quota_without_quality():
    q = evaluation.EvalConfig.quick(device="cpu", policy="both")
    assert (q.episodes_per_object, q.seeds, q.quality, q.landscape) == (2, 1, False, False)
    assert q.resolved_tag == "quick" and q.policy == "both"

"""dexmani_warp.benchmarks.signal_ceiling: a rung whose input determines the turn learns to rank it on
held-out objects; the bias cosine finds the direction of the turn's gradient."""

import numpy as np

from dexmani_warp.benchmarks import report, signal_ceiling
from dexmani_warp.benchmarks.record import write_result


def _states(S=180, C=9, A=16, D=16, objects=6, seed=0):
    rng = np.random.default_rng(seed)
    xi = np.concatenate([np.zeros((S, 1, A)), 0.1 * rng.standard_normal((S, C - 1, A))], 1)
    w = np.zeros(A)
    w[:3] = 1.0  # the turn depends on three action dimensions
    dtheta = xi @ w + 1e-3 * rng.standard_normal((S, C))
    v = rng.standard_normal((S, C, 6))
    st = {"dtheta": dtheta, "valid": np.ones((S, C), bool), "xi": xi, "a0": rng.uniform(-1, 1, (S, A)),
          "q": rng.standard_normal((S, D)), "m": rng.standard_normal((S, 6)),
          "d": np.tile([0, 0, 1.0], (S, 1)),
          "active": rng.random((S, 5)) < 0.5, "p": rng.standard_normal((S, 5, 3)) * 0.05,
          "Ju": rng.standard_normal((S, C, 5, 3)) * 0.01, "v_target": v, "v_local": v,
          "object": np.arange(S) % objects, "group": np.arange(S) // 2}  # fmt: skip
    for k in ("energy_target", "energy_local", "greedy_m_target", "greedy_m_local", "kinematic",
              "realized_contacts", "random"):  # fmt: skip
        st[f"score_{k}"] = rng.random((S, C))
    st["score_kinematic"] = -dtheta  # an oracle in the kinematic slot: its cosine must be high
    return {k: np.asarray(v, np.float32) if np.asarray(v).dtype == np.float64 else np.asarray(v)
            for k, v in st.items()}  # fmt: skip


def test_ceiling_ladder_learns_a_predictable_turn_and_not_noise(tmp_path):
    path = tmp_path / "states.npz"
    np.savez(path, **_states())
    res = signal_ceiling.ceiling([str(path)], seeds=1, folds=3, epochs=100)
    rungs = res["rungs"]
    assert rungs["d_actions"]["object_heldout"]["spearman"]["mean"] > 0.6  # xi decides the turn
    assert abs(rungs["a_m_eq9"]["object_heldout"]["spearman"]["mean"]) < 0.15  # random directions: nothing
    assert res["probe"]["kinematic"]["spearman"]["mean"] > 0.95
    assert res["bias"]["kinematic"]["argmin"]["mean"] > 0.3 > abs(res["bias"]["random"]["argmin"]["mean"])
    # the record: one row per scorer, tabulated on the benchmark page
    from dexmani_warp import results as R

    rows = signal_ceiling.figure_rows([str(path)], res)
    cmd = ["python bench/signal_ceiling.py states.npz"]
    write_result(tmp_path / "rec", "signal_ceiling", "the ceiling", rows, "cpu", cmd)
    found = R.load_all(tmp_path)
    (res_path, rec), = found
    assert rec["kind"] == "signal_ceiling"
    assert {r["scorer"] for r in rec["figures"]} >= {"d_actions", "random"}
    page = report.report(found, R.sim_defaults(), tmp_path)
    assert "The ceiling of the signal" in page and "| d_actions | robot |" in page


def test_gates_split_the_states_where_a_min_gap_bias_speaks(tmp_path):
    """Where the energy's gap S(a0) - S(a*) is large it ranks the turn (here: by construction), elsewhere
    it is noise: the split at G finds it and counts the states on each side."""
    st = _states(S=120)
    rng = np.random.default_rng(1)
    decisive = np.arange(120) < 40
    score = rng.random((120, 9)).astype(np.float32)
    score[decisive] = -10.0 * st["dtheta"][decisive]  # large spread, ordered by the turn
    score[decisive, 0] = score[decisive].max(1) + 1.0  # a0 the worst: gap > 1
    st["score_energy_local"] = score
    got = signal_ceiling.gated(st, ["energy_local"], [1.0])["energy_local"]["1"]
    assert got["above"]["states"] == 40 and got["below"]["states"] == 80
    assert got["above"]["spearman"]["mean"] > 0.6 > 0.3 > abs(got["below"]["spearman"]["mean"])
    valid = np.ones((2, 9), bool)
    valid[1, 0] = False  # a0 invalid: any valid pick is decisive (+inf), as GuidanceConfig.min_gap has it
    gap = signal_ceiling.score_gap(np.tile(np.arange(9.0), (2, 1))[:, ::-1], valid)
    assert gap[0] == 8.0 and np.isinf(gap[1])
    res = {"states": 120, "objects": 6, "rungs": {}, "probe": {}, "bias": {},
           "gates": {"energy_local": {"1": got}}}  # fmt: skip
    rows = signal_ceiling.figure_rows([str(tmp_path / "states.npz")], res)
    assert [(r["scorer"], r["states"]) for r in rows] == [("energy_local, gap ≥ 1", 40),
                                                          ("energy_local, gap < 1", 80)]  # fmt: skip

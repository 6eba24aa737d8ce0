"""train/report.py on fixture run folders: the paper's table layouts, "not run" cells, figures, same files."""

import csv
import json
import pathlib

import pytest

from dexmani_warp import evaluation as EV
from dexmani_warp.commands import report as REPORT

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _episodes(rate: float, n: int = 20, tci: float = 0.4) -> list[dict]:
    k = round(rate * n)
    return [
        {"object": "o1", "success": i < k, "angle": 6.3 if i < k else 1.0, "length": 100, "tci": tci,
         "ldlj": -20.0, "sparc": -4.0}
        for i in range(n)
    ]  # fmt: skip


def _run(root, task, hand, method, guidance, seed, rates, *, landscape=None, curve=True, evaluated=True):
    """A run folder as experiments.py + evaluate.py leave it; rates = (seen, unseen) per evaluation seed."""
    name = f"{task}_{hand}_{method}{'' if guidance in (None, 'energy') else '_' + guidance}_s{seed}"
    folder = root / "runs" / name
    folder.mkdir(parents=True)
    ident = {"task": task, "hand": hand, "method": method, "guidance": guidance, "seed": seed}
    (folder / "experiment.json").write_text(json.dumps({"run": ident, "budget": 1000}))
    if curve:
        with open(folder / "curve.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["iteration", "env_steps", "success_rate", "mean_angle"])
            w.writeheader()
            for i in range(1, 6):
                w.writerow({"iteration": i, "env_steps": 1000 * i, "success_rate": 0.1 * i + 0.01 * seed,
                            "mean_angle": i})  # fmt: skip
    if evaluated:
        results = {
            split: EV.aggregate([_episodes(r[j]) for r in rates], ["o1"])
            for j, split in enumerate(("seen", "unseen"))
        }
        ev = {
            "format": EV.FORMAT,
            "run": {**{k: v for k, v in ident.items() if k != "seed"}, "train_seed": seed, "env_steps": 5000},
            "settings": {"episodes_per_object": 10, "seeds": len(rates)},
            "provenance": {"git_commit": "0123456789abcdef", "device_name": "NVIDIA H100"},
            "results": {"mean": results},
            "landscape": landscape,
        }
        (folder / "eval_10x2.json").write_text(json.dumps(EV.jsonable(ev)))
    return folder


def _landscape():
    ticks = [-0.2, 0.0, 0.2]
    return {
        "split": "seen", "seed": 1000, "policy": "mean", "step": 3, "world": 1, "object": "faucet_lever",
        "sigma_a": 0.1, "b_max": 0.1, "num_candidates": 2, "axes": {"e1": [1, 0], "e2": [0, 1]},
        "grid": {"ticks": ticks, "energy": [[0.3, 0.2, None], [0.2, 0.1, 0.0], [0.3, 0.2, 0.1]],
                 "greedy_score": [[4.0, 3.0, 2.0], [3.0, 2.0, 1.0], [2.0, 1.0, 0.5]]},
        "candidates": {"s": [0.0, 0.1, 0.05], "t": [0.0, 0.0, 0.1], "energy": [0.1, 0.05, None]},
        "picks": {
            "zero": {"s": 0.0, "t": 0.0, "off_plane": 0.0, "energy": 0.1},
            "energy": {"s": 0.1, "t": 0.0, "off_plane": 0.0, "energy": 0.05},
            "shuffled": {"s": 0.02, "t": 0.01, "off_plane": 0.12, "energy": 0.09},
            "greedy-m": {"s": 0.05, "t": 0.1, "off_plane": 0.0, "energy": None},
        },
    }  # fmt: skip


@pytest.fixture
def results(tmp_path):
    root = tmp_path / "results"
    # PPO on LEAP + cap: 3 training seeds with values 10, 20, 30 % (each the mean of 2 evaluation seeds)
    for s, v in enumerate((0.1, 0.2, 0.3)):
        _run(root, "cap", "leap", "ppo", None, s, [(v - 0.1, v / 2), (v + 0.1, v / 2)])
    # DexMani: 2 of 3 seeds on the cap, all six conditions of Table 1 with seed 0
    for s in (0, 1):
        _run(root, "cap", "leap", "dexmani", "energy", s, [(0.6, 0.4), (0.6, 0.4)])
    _run(root, "rotate", "leap", "dexmani", "energy", 0, [(0.5, 0.3), (0.5, 0.3)])
    _run(root, "faucet", "leap", "dexmani", "energy", 0, [(0.8, 0.7), (0.8, 0.7)], landscape=_landscape())
    _run(root, "cap", "leap", "dexmani", "zero", 0, [(0.2, 0.1), (0.2, 0.1)])
    _run(root, "cap", "shadow", "ppo", None, 0, [(0.3, 0.1), (0.3, 0.1)], curve=False)
    _run(root, "cap", "leap", "vtm", None, 0, [], evaluated=False)  # training, not evaluated yet
    return root


def _build(results, out):
    return REPORT.main([str(results), "--out", str(out), "--eval-tag", "10x2"])


def _row(md: str, label: str, table: str) -> tuple[list[str], list[str]]:
    """(this project's cells, the paper's cells) of ``label`` in the table titled ``table``."""
    lines = md[md.index(table) :].splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(f"| **{label}** | this project |"))
    cells = lambda ln: [c.strip() for c in ln.strip("|").split("|")][2:]  # noqa: E731
    return cells(lines[i]), cells(lines[i + 1])


def test_tables_in_the_paper_layout(results, tmp_path, capsys):
    out = tmp_path / "docs" / "results.md"
    assert _build(results, out) == 0
    assert "10 runs (9 evaluated)" in capsys.readouterr().out
    md = out.read_text()
    ours, paper = _row(md, "PPO", "### Table 1")
    assert ours[:2] == ["20.0 ± 10.0", "10.0 ± 5.0"]  # mean ± std (ddof 1) over the 3 training seeds
    assert ours[2:6] == ["not run"] * 4 and ours[6] == "partial (2 of 6)"
    assert paper == [
        "11.8 ± 2.1",
        "5.0 ± 1.9",
        "26.5 ± 0.7",
        "21.5 ± 0.6",
        "33.2 ± 3.5",
        "20.5 ± 1.0",
        "19.8",
    ]
    ours, _ = _row(md, "DexMani", "### Table 1")
    assert ours[0] == "60.0 ± 0.0 (2 of 3 seeds)" and ours[2] == "50.0 (1 of 3 seeds)"
    assert ours[6] == f"{(60 + 40 + 50 + 30 + 80 + 70) / 6:.1f}"  # Avg. SR: all six conditions present
    assert _row(md, "VTM", "### Table 1")[0] == ["not run"] * 7  # trained but not evaluated
    # Table 2: Shadow Hand's PPO cell, paper row below it
    ours, paper = _row(md, "PPO", "### Table 2")
    assert ours[:2] == ["30.0 (1 of 3 seeds)", "10.0 (1 of 3 seeds)"] and paper[:2] == [
        "20.8 ± 2.6",
        "6.8 ± 2.6",
    ]
    # Table 3: the ablation layout, the paper without std
    ours, paper = _row(md, "Zero Guidance", "### Table 3")
    assert ours[:4] == ["20.0 (1 of 3 seeds)", "10.0 (1 of 3 seeds)", "not run", "not run"]
    assert paper == ["18.6", "9.4", "48.6", "20.2", "24.2"]
    assert _row(md, "Greedy-M", "### Table 3")[0][0] == "not run"
    # Table 4: quality on the seen split (TCI 0.40, LDLJ -20.0, SPARC -4.0 in every fixture episode)
    ours, paper = _row(md, "DexMani", "### Table 4")
    assert ours[:3] == [
        "0.40 ± 0.00 (2 of 3 seeds)",
        "-20.0 ± 0.0 (2 of 3 seeds)",
        "-4.0 ± 0.0 (2 of 3 seeds)",
    ]
    assert paper[:3] == ["0.50 ± 0.13", "-23.1 ± 0.5", "-4.5 ± 0.4"]
    # the decisive comparison: DexMani 60 vs PPO 20 +- 10 and zero guidance 20
    dec = md[md.index("| DexMani minus |") :]
    assert "| PPO | +40.0 (spread 10.0: beyond the spread) | +30.0 (spread 5.0: beyond the spread) |" in dec
    assert "| Zero Guidance | +40.0 (spread 0.0: beyond the spread)" in dec
    assert "| Context-Shuffled | not run | not run |" in md
    # figures and the JSON behind the page
    figs = out.parent / "results_figures"
    assert sorted(p.name for p in figs.iterdir()) == [
        "curves_cap_leap.png", "curves_faucet_leap.png", "curves_rotate_leap.png", "landscape.png",
    ]  # fmt: skip
    assert "![landscape](results_figures/landscape.png)" in md and "faucet_leap_dexmani_s0" in md
    assert "| Context-shuffled | 0.0900 | 0.020 | 0.010 |" in md and "| Greedy-M | invalid |" in md
    data = json.loads(out.with_suffix(".json").read_text())
    assert data["tables"][0]["rows"][0]["ours"][0]["per_seed"] == pytest.approx(
        {"0": 10.0, "1": 20.0, "2": 30.0}
    )
    cap = data["curves"]["cap_leap"]["series"]
    assert cap["PPO"]["seeds"] == [0, 1, 2] and cap["PPO"]["min"][0] == pytest.approx(0.1)
    assert cap["PPO"]["max"][0] == pytest.approx(0.12) and "VTM" in cap  # curves of unevaluated runs too
    # every run: where its evaluation ran (the fixture's commit, no uncommitted changes)
    assert "| `0123456789` | NVIDIA H100 |" in md and "+ changes" not in md
    vtm = next(r for r in data["runs"] if r["method"] == "vtm")
    assert not vtm["evaluated"] and vtm["curve_env_steps"] == 5000
    assert "| cap_leap_vtm_s0 | 0.01 M (curve) | not evaluated |" in md


def test_same_inputs_same_files(results, tmp_path):
    a, b = tmp_path / "a" / "results.md", tmp_path / "b" / "results.md"
    _build(results, a)
    _build(results, b)
    for name in ("results.md", "results.json"):
        x, y = (a.parent / name).read_text(), (b.parent / name).read_text()
        assert x.replace(str(a), "OUT") == y.replace(str(b), "OUT"), name
    for png in (a.parent / "results_figures").iterdir():
        assert png.read_bytes() == (b.parent / "results_figures" / png.name).read_bytes(), png.name


def test_empty_results_and_errors(tmp_path, capsys):
    (tmp_path / "results" / "runs").mkdir(parents=True)
    out = tmp_path / "r.md"
    assert _build(tmp_path / "results", out) == 0
    md = out.read_text()
    assert md.count("not run") > 60 and "Evaluations read**: none yet" in md
    with pytest.raises(SystemExit, match="no such results folder"):
        _build(tmp_path / "missing", out)
    bad = _run(tmp_path / "results", "cap", "leap", "ppo", None, 0, [(0.1, 0.1)])
    (bad / "curve.csv").write_text("iteration,steps\n1,2\n")
    with pytest.raises(SystemExit, match=r"curve.csv: expected columns env_steps"):
        _build(tmp_path / "results", out)


def test_decisive_names_a_deficit_unequal_budgets_contacts_and_the_reading(tmp_path):
    res = tmp_path / "results"
    for s in (0, 1):
        _run(res, "cap", "leap", "ppo", None, s, [(0.5, 0.5)])
        _run(res, "cap", "leap", "dexmani", "energy", s, [(0.1, 0.1)])
        _run(res, "cap", "leap", "dexmani", "zero", s, [(0.3, 0.3)])
    ppo = res / "runs" / "cap_leap_ppo_s0"
    ev = json.loads((ppo / "eval_10x2.json").read_text())
    ev["run"]["env_steps"] = 9000  # one PPO seed trained longer than every other run
    ev["provenance"].update(git_commit="", git_dirty=True)  # evaluated where no commit was known
    (ppo / "eval_10x2.json").write_text(json.dumps(ev))
    dm = res / "runs" / "cap_leap_dexmani_s0" / "curve.csv"
    dm.write_text("iteration,env_steps,success_rate,mean_angle,contacts_per_state,two_contact_share\n"
                  "5,5000,0.1,1.0,0.9,0.2\n")  # fmt: skip
    reading = tmp_path / "reading.md"
    reading.write_text("Zero guidance is ahead.\n")
    out = tmp_path / "docs" / "results.md"
    assert REPORT.main([str(res), "--out", str(out), "--eval-tag", "10x2", "--reading", str(reading)]) == 0
    md = out.read_text()
    assert "--eval-tag 10x2 --reading" in md.splitlines()[2]  # the command that regenerates the page
    assert "| Zero Guidance | -20.0 (spread 0.0: behind, beyond the spread) |" in md
    assert "| PPO | 5,000, 9,000 | 0.40 ± 0.00 | -20.0 ± 0.0 | -4.0 ± 0.0 | — | — |" in md
    assert "| DexMani | 5,000 | 0.40 ± 0.00 | -20.0 ± 0.0 | -4.0 ± 0.0 | 0.90 | 20.0 % |" in md
    assert "do not compare at one budget" in md and "**Reading.** Zero guidance is ahead." in md
    assert "| not recorded + changes | NVIDIA H100 |" in md
    # DexMani seed 0's curve is one chunk (the whole run): not drawn, said under the figure
    assert "Not drawn in cap / leap: DexMani (1 run): their curve is one chunk" in md
    series = json.loads(out.with_suffix(".json").read_text())["curves"]["cap_leap"]["series"]
    assert series["DexMani"]["seeds"] == [1] and series["PPO"]["seeds"] == [0, 1]
    with pytest.raises(SystemExit, match="--reading .*: no such file"):
        REPORT.main([str(res), "--out", str(out), "--eval-tag", "10x2", "--reading", str(tmp_path / "x")])
    # one iteration apart (runs that record their iterations: 1,000 env-steps each) is one budget
    for run in (res / "runs").iterdir():
        ev = json.loads((run / "eval_10x2.json").read_text())
        ev["run"]["iterations"] = 5
        ev["run"]["env_steps"] = 6000 if run.name == "cap_leap_ppo_s0" else 5000
        (run / "eval_10x2.json").write_text(json.dumps(ev))
    assert REPORT.main([str(res), "--out", str(out), "--eval-tag", "10x2"]) == 0
    md = out.read_text()
    assert "do not compare at one budget" not in md and "at most one iteration" in md


def test_the_decisive_table_has_the_papers_numbers_beside_ours(tmp_path):
    res = tmp_path / "results"
    _run(res, "cap", "leap", "dexmani", "zero", 0, [(0.3, 0.3)])
    out = tmp_path / "r.md"
    assert REPORT.main([str(res), "--out", str(out), "--eval-tag", "10x2"]) == 0
    md = out.read_text()
    assert "| PPO | not run | not run | 11.8 ± 2.1 | 5.0 ± 1.9 |" in md  # Table 1
    zero = "| Zero Guidance | 30.0 (1 of 3 seeds) [30.0] | 30.0 (1 of 3 seeds) [30.0] | 18.6 | 9.4 |"
    assert zero in md  # Table 3: means only

"""The measurement record (dexmani_warp/results.py) and the pages made from it
(dexmani_warp.benchmarks.report)."""

from pathlib import Path

import pytest

from dexmani_warp import results as R
from dexmani_warp.benchmarks import report as REPORT

ROOT = Path(__file__).resolve().parents[2]


def _result(kind, date, figures, time="12:00:00Z", gpu="h100", **extra):
    return {
        "schema": R.SCHEMA,
        "kind": kind,
        "topic": f"{kind} on {date}",
        "date": date,
        "time": time,
        "commit": "abc1234",
        "device": {"name": f"NVIDIA {gpu.upper()}", "gpu": gpu},
        "versions": {"warp": "1.19.0"},
        "command": [f"python bench/{kind}.py"],
        "settings": {},
        "figures": figures,
        **extra,
    }


def _tp(value, sim=(), hand="leap", task="cap"):
    return {
        "hand": hand,
        "task": task,
        "num_envs": 8192,
        "sim": list(sim),
        "sim_resolved": R.sim_resolved(sim),
        "control_steps_per_s": value,
        "physics_only_control_steps_per_s": value * 1.02,
        "ms_per_control_step": 8192 / value * 1e3,
        "rows_peak": 100,
        "contacts_peak": 3.0,
        "row_overflow": 0,
    }


@pytest.fixture
def record(tmp_path):
    """A tiny results tree (two dates, one override, one suite run with a step folder) and a README."""
    root = tmp_path / "results"
    R.write(root / "2026-01-01_h100_old", _result("sim_throughput", "2026-01-01", [_tp(150_000)]))
    R.write(
        root / "2026-02-01_h100_new",
        _result("sim_throughput", "2026-02-01", [_tp(210_000), _tp(209_000), _tp(250_000, ["njmax=300"])]),
    )
    curve = [
        {"iteration": 1, "env_steps": 0.2e6, "success_rate": 0.0},
        {"iteration": 5, "env_steps": 1.31e6, "success_rate": 0.1},
        {"iteration": 40, "env_steps": 5.3e6, "success_rate": 0.9},
    ]
    ev = {
        s: {"success_rate": v, "mean_angle_rad": 6.0, "episodes": 256, "policy": "mean"}
        for s, v in (("seen", 0.8), ("unseen", 0.7))
    }
    train = {
        "method": "ppo",
        "task": "cap",
        "hand": "leap",
        "num_envs": 8192,
        "sim": [],
        "sim_resolved": R.sim_resolved(),
        "env_steps": 5.3e6,
        "success_rate": 0.9,
        "eval": ev,
        "curve": curve,
    }
    R.write(root / "2026-02-02_h100_suite" / "train", _result("train", "2026-02-02", [train]))
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n{REPORT.BEGIN}\nstale\n{REPORT.END}\nafter\n")
    return root, readme, tmp_path / "docs" / "benchmarks.md"


def test_report_shows_the_latest_figure_per_setting_with_its_history(record):
    root, readme, out = record
    assert REPORT.main(["--results", str(root), "--out", str(out), "--readme", str(readme)]) == 0
    page = out.read_text()
    today = next(ln for ln in page.splitlines() if ln.startswith("| leap | cap | 8192 | defaults |"))
    assert "210,000 / 209,000" in today and "2026-02-01" in today  # the repeats of the newest run
    assert "150,000 ([2026-01-01, h100](../results/2026-01-01_h100_old/))" in today  # its history
    assert "[2026-02-01_h100_new](../results/2026-02-01_h100_new/)" in today
    other = next(ln for ln in page.splitlines() if "`sim.njmax=300`" in ln)
    assert "250,000" in other and "150,000" not in other  # another setting, its own row
    trained = next(ln for ln in page.splitlines() if ln.startswith("| ppo |"))
    assert trained.startswith("| ppo | 8,192 | default |")  # envs, protocol
    assert "| 0.00 / 0.10 / 0.90 |" in trained and "0.800 / 0.700" in trained  # success at budgets, eval
    assert "[2026-02-02_h100_suite/train](../results/2026-02-02_h100_suite/train/)" in trained  # a suite step
    text = readme.read_text()
    assert (
        text.startswith("# x\n\nbefore\n") and text.endswith(f"{REPORT.END}\nafter\n") and "stale" not in text
    )
    block = text.split(REPORT.BEGIN)[1].split(REPORT.END)[0]
    rows = [ln for ln in block.splitlines() if ln.startswith("| ") and not ln.startswith("| what")]
    sim = next(r for r in rows if r.startswith("| simulation, LEAP + cap"))
    assert "| defaults | 210,000 / 209,000 | ≥ 200,000: met |" in sim  # only the defaults' setting
    assert "(results/2026-02-01_h100_new/)" in sim
    assert any(
        r.startswith("| PPO training") and "eval (mean action) seen 0.80, unseen 0.70" in r for r in rows
    )
    # --check passes now, and fails once a new measurement is added
    assert REPORT.main(["--results", str(root), "--out", str(out), "--readme", str(readme), "--check"]) == 0
    R.write(root / "2026-03-01_h100_newer", _result("sim_throughput", "2026-03-01", [_tp(190_000)]))
    assert REPORT.main(["--results", str(root), "--out", str(out), "--readme", str(readme), "--check"]) == 1
    REPORT.main(["--results", str(root), "--out", str(out), "--readme", str(readme)])
    block = readme.read_text().split(REPORT.BEGIN)[1]
    assert "190,000 | ≥ 200,000: not met |" in block


def test_results_schema_errors_name_the_file_and_field(tmp_path):
    good = _result("sim_throughput", "2026-01-01", [_tp(1.0)])
    with pytest.raises(R.ResultError, match=r"x\.json: missing field 'figures'"):
        R.validate({k: v for k, v in good.items() if k != "figures"}, "x.json")
    with pytest.raises(R.ResultError, match="field 'kind' is 'speed'"):
        R.validate({**good, "kind": "speed"}, "x.json")
    with pytest.raises(R.ResultError, match="field 'date' is '14.12.2026'"):
        R.validate({**good, "date": "14.12.2026"}, "x.json")
    bad = tmp_path / "r" / "result.json"
    bad.parent.mkdir()
    bad.write_text("{not json")
    with pytest.raises(R.ResultError, match=str(bad)):
        R.load_all(tmp_path / "r")
    with pytest.raises(R.ResultError, match="field 'device.gpu'"):  # nothing is written for a bad result
        R.write(tmp_path / "w", {**good, "device": {"name": "x"}})
    assert not (tmp_path / "w" / "result.json").exists()


def test_sim_diff_names_what_differs_from_the_defaults():
    base = R.sim_defaults()
    assert R.sim_diff(base, base) == []
    got = R.sim_diff(R.sim_resolved(["njmax=200", "dt=1/120", "box_hulls=false"]), base)
    assert got == ["dt=1/120", "njmax=200", "box_hulls=false"]  # SimCfg field order, FIELD=VALUE
    assert R.gpu_slug("NVIDIA H100 80GB HBM3") == "h100" and R.gpu_slug("NVIDIA H200") == "h200"
    assert R.gpu_slug("NVIDIA GeForce RTX 4090") == "rtx4090" and R.gpu_slug("CPU (x86_64)") == "cpu"


def test_committed_benchmarks_page_and_readme_are_up_to_date(capsys):
    assert REPORT.main(["--check"]) == 0, capsys.readouterr().err
    for path, result in R.load_all(ROOT / "results"):
        for name in result.get("files", {}):
            assert (path / name).is_file(), f"{path}/result.json lists {name}, which is not there"


def test_throughput_rows_of_another_protocol_are_their_own_setting(tmp_path):
    """A paper-protocol or staggered-episode throughput row never stands in for the defaults' figure."""
    root = tmp_path / "results"
    R.write(root / "2026-01-01_h100_a", _result("sim_throughput", "2026-01-01", [_tp(200_000)]))
    paper = {**_tp(150_000), "protocol": "paper", "random_episode_length": True}
    R.write(root / "2026-01-02_h100_b", _result("sim_throughput", "2026-01-02", [paper]))
    rows = REPORT.rows_of(R.load_all(root), "sim_throughput", R.sim_defaults())
    assert sorted(r.settings for r in rows) == ["defaults", "protocol=paper random episode length"]
    page = REPORT.report(R.load_all(root), R.sim_defaults(), root)
    assert "| leap | cap | 8192 | defaults | 200,000 |" in page
    assert "`protocol=paper random episode length`" in page

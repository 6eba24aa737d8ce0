"""train/plot_curves.py: curve.json and curve.csv inputs, PNG output, clear error for a missing run."""

import json
import math
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _load():
    from dexmani_warp.commands import plot_curves

    return plot_curves


def test_json_and_csv_curves_plot(tmp_path):
    pc = _load()
    rows = [{"env_steps": 100 * i, "success_rate": 0.1 * i, "mean_angle": 0.5 * i} for i in range(4)]
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "curve.json").write_text(json.dumps(rows))
    csv_path = tmp_path / "b.csv"
    csv_path.write_text("iteration,env_steps,success_rate,mean_angle\n1,10,0.0,0.3\n2,20,0.5,3.1\n")
    assert pc.load_curve(str(csv_path))[1] == {
        "iteration": 2.0,
        "env_steps": 20.0,
        "success_rate": 0.5,
        "mean_angle": 3.1,
    }
    out = tmp_path / "c.png"
    pc.main([str(tmp_path / "a"), str(csv_path), "--out", str(out)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    fig = pc.plot([str(tmp_path / "a" / "curve.json"), str(csv_path)], str(out))  # legend: folder, else stem
    assert [ln.get_label() for ln in fig.axes[0].lines] == ["a", "b"]


def test_missing_or_malformed_curve_names_the_file(tmp_path):
    pc = _load()
    with pytest.raises(SystemExit, match="curve.json: not found"):
        pc.load_curve(str(tmp_path))
    bad = tmp_path / "bad.csv"
    bad.write_text("iteration,env_steps\n1,10\n")
    with pytest.raises(SystemExit, match="bad.csv: expected rows with field 'success_rate'"):
        pc.load_curve(str(bad))


def test_single_points_have_markers_and_missing_chunks_are_gaps(tmp_path):
    """A one-row curve is visible; a chunk without a finished episode (null / empty cell) is NaN, not 0."""
    pc = _load()
    one = tmp_path / "one.json"
    one.write_text(json.dumps([{"env_steps": 16, "success_rate": 0.5, "mean_angle": 1.0}]))
    gap = tmp_path / "gap.csv"
    gap.write_text("env_steps,success_rate,mean_angle\n10,0.5,1.0\n20,,\n30,0.7,2.0\n")
    rows = pc.load_curve(str(gap))
    assert math.isnan(rows[1]["success_rate"]) and math.isnan(rows[1]["mean_angle"])
    fig = pc.plot([str(one), str(gap)], str(tmp_path / "p.png"))
    one_line, gap_line = fig.axes[0].lines
    assert one_line.get_marker() == "o" and list(one_line.get_ydata()) == [0.5]
    y = list(gap_line.get_ydata())
    assert y[0] == 0.5 and math.isnan(y[1]) and y[2] == 0.7
    bad = tmp_path / "bad.json"
    bad.write_text('[{"env_steps": 1, "success_rate": "high", "mean_angle": 1}]')
    with pytest.raises(SystemExit, match="row 1, field 'success_rate': not a number"):
        pc.load_curve(str(bad))
    bad.write_text("[{")
    with pytest.raises(SystemExit, match="bad.json: not a readable curve"):
        pc.load_curve(str(bad))


def test_a_curve_without_data_says_so_and_writes_nothing(tmp_path, capsys):
    """A run in which no episode ended (make run's 3 iterations): named, no figure, exit status 1; an
    existing --out is replaced only with --overwrite."""
    from dexmani_warp.cli import run_main

    pc = _load()
    empty = tmp_path / "empty.json"
    empty.write_text(
        json.dumps([{"env_steps": 64 * i, "success_rate": None, "mean_angle": None} for i in (1, 2, 3)])
    )
    out = tmp_path / "c.png"
    with pytest.raises(SystemExit, match=r"no episode ended in any chunk \(3 rows\): nothing to plot"):
        pc.main([str(empty), "--out", str(out)])  # SystemExit(str): the message on stderr, exit status 1
    assert not out.exists()
    full = tmp_path / "full.json"
    full.write_text(json.dumps([{"env_steps": 64, "success_rate": 0.5, "mean_angle": 1.0}]))
    assert run_main(pc.main, [str(empty), str(full), "--out", str(out)]) == 0  # the empty one named, left out
    assert "empty.json: no episode ended in any of its 3 chunks" in capsys.readouterr().out
    before = out.read_bytes()
    with pytest.raises(SystemExit, match="exists; pass --overwrite"):
        pc.main([str(full), "--out", str(out)])
    assert out.read_bytes() == before
    assert run_main(pc.main, [str(full), "--out", str(out), "--overwrite"]) == 0

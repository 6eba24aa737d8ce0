"""bench/suite.py: a CPU smoke run of the throughput preset, resume, bad input, and the output parsers."""

import argparse
import json
from pathlib import Path

import pytest
from script_loader import load_script

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"


def _load(name: str):
    return load_script(f"bench/{name}.py", name)


SUITE = _load("suite")
from dexmani_warp import results as R  # noqa: E402


def test_throughput_smoke_run_writes_a_result_and_resumes(tmp_path, capsys):
    out = tmp_path / "run"
    assert SUITE.main(["throughput", "--device", "cpu", "--tiny", "--out", str(out)]) == 0
    result = R.load(out / "leap_cap" / "result.json")  # validated against the schema
    assert result["kind"] == "sim_throughput" and result["device"]["gpu"] == "cpu"
    assert result["command"] == [
        "python bench/sim_throughput.py --steps 1 --out "
        f"{out}/leap_cap/rows.json --device cpu --hands leap --tasks --sizes 2"
    ]
    (row,) = result["figures"]
    assert (row["hand"], row["task"], row["num_envs"]) == ("leap", "cap", 2) and row[
        "control_steps_per_s"
    ] > 0
    assert row["sim_resolved"] == R.sim_defaults()  # the complete SimCfg the row ran with
    assert (
        set(result["files"]) == {"log.txt", "rows.json"}
        and "| leap | cap | 2 |" in (out / "leap_cap" / "log.txt").read_text()
    )
    # the report reads a suite run like any measurement
    page = _load("report_benchmarks").report(R.load_all(tmp_path), R.sim_defaults(), tmp_path)
    assert "[run/leap_cap](run/leap_cap/)" in page
    # a step whose result.json exists is skipped: the same command resumes instead of rerunning
    stamp = (out / "leap_cap" / "result.json").stat().st_mtime_ns
    capsys.readouterr()
    assert SUITE.main(["throughput", "--device", "cpu", "--tiny", "--out", str(out)]) == 0
    assert "leap_cap: done before" in capsys.readouterr().out
    assert (out / "leap_cap" / "result.json").stat().st_mtime_ns == stamp


def test_bad_input_stops_before_any_step(tmp_path):
    with pytest.raises(ValueError, match="SimCfg.njmax"):
        SUITE.main(["throughput", "--device", "cpu", "--tiny", "--out", str(tmp_path), "--sim", "njmax=lots"])
    with pytest.raises(SystemExit):
        SUITE.main(["grid", "--device", "cpu", "--tiny", "--out", str(tmp_path), "--only", "leap_nothing"])
    assert not any(tmp_path.iterdir())


def test_a_failing_or_hanging_step_is_reported_and_writes_no_result(tmp_path, monkeypatch):
    broken = SUITE.Step(
        "broken", "sim_throughput", "fails", ["-c", "raise SystemExit(3)"], SUITE.parse_throughput
    )
    silent = SUITE.Step(
        "silent", "sim_throughput", "hangs", ["-c", "import time; time.sleep(60)"], SUITE.parse_throughput
    )
    monkeypatch.setattr(SUITE, "steps_of", lambda preset, a: [broken, silent])
    out = tmp_path / "r"
    args = ["throughput", "--device", "cpu", "--tiny", "--out", str(out), "--step-timeout", "2"]
    assert SUITE.main(args) == 1  # both ran (the second after the first failed), neither wrote a result
    assert not (out / "broken" / "result.json").exists() and not (out / "silent" / "result.json").exists()
    assert "killed after 2 s" in (out / "silent" / "log.txt").read_text()  # a silent hang is killed too


GUIDANCE_OUT = """device: NVIDIA H100 80GB HBM3  torch 2.11.0+cu130
guidance  hand=leap D=16 envs=8192 candidates=9 prior=dexmani.pt (z_dim 192, energy_hidden 256)
  candidate FK + J (Warp, 1 launch)             0.495 ms / control step
  whole guidance step (Algorithm 1)             1.643 ms / control step
  host synchronisations in the guidance step: none (torch.cuda.set_sync_debug_mode('error') passed)
vision    task=cap hand=leap envs=8192 image=64px history=8 prior=dexmani.pt
  render (SensorCamera + DR)                   35.219 ms / control step
    of which raytrace (refit + SensorCamera)   34.600 ms
  encoder z = F(rgb, tactile)                  89.957 ms / control step
  torch.compile of the encoder (first call)      14.0 s
  encoder, torch.compile                       46.429 ms / control step (1.94x eager)
iteration task=cap hand=leap envs=8192 PPO preset=throughput steps/iter=16 SimCfg overrides=none
  PPO         1.474 s / iteration  (rollout 1.038 s, update 0.436 s)
      task env.step                  0.650 s (16 calls)
  DexMani     2.734 s / iteration  (1.85x PPO; encoder every 4, torch.compile; rollout 2.114 s, update 0.62 s)
      render                         0.563 s (16 calls)
"""


def test_guidance_output_becomes_rows():
    step = SUITE.Step(
        "g",
        "guidance",
        "",
        ["bench/guidance.py", "--num-envs", "8192", "--vision-envs", "8192", "--iter-envs", "8192"],
        SUITE.parse_guidance,
    )
    rows = SUITE.parse_guidance(step, GUIDANCE_OUT, Path("."), argparse.Namespace(sim=[]))
    by = {r["part"]: r for r in rows}
    assert by["whole guidance step (Algorithm 1)"]["ms_per_step"] == 1.643
    assert by["host synchronisations in the guidance step"]["count"] == 0
    assert by["of which raytrace (refit + SensorCamera)"]["ms_per_step"] == 34.6
    assert by["torch.compile of the encoder (first call)"]["seconds"] == 14.0
    assert by["encoder, torch.compile"]["speedup_vs_eager"] == 1.94
    assert by["PPO"]["rollout_parts_s"] == {"task env.step": 0.65}
    dex = by["DexMani, z every 4 steps, compiled encoder"]
    assert dex["x_ppo"] == 1.85 and dex["encode_every"] == 4 and dex["rollout_parts_s"] == {"render": 0.563}


def test_tables_with_repeated_headers_keep_every_column():
    text = "x\n| a | p99 | b | p99 |\n|---|---|---|---|\nModule noise\n| 1 | 2,000 | 3.5 | 4 |\n"
    assert SUITE.parse_table(text) == [{"a": 1, "p99": 2000, "b": 3.5, "p99 (3)": 4}]
    line = "reference: SimCfg(dt=0.001, solver_loop='conditional', contact_gap=1e-05, use_graph=True)"
    assert SUITE.simcfg_from_repr(line) == {
        "dt": 0.001,
        "solver_loop": "conditional",
        "contact_gap": 1e-05,
        "use_graph": True,
    }
    assert json.loads(json.dumps(R.finite({"a": float("nan"), "b": [1.0, float("inf")]}))) == {
        "a": None,
        "b": [1.0, None],
    }


def test_signal_preset_probes_three_tasks_and_a_checkpoint(tmp_path):
    ck = tmp_path / "checkpoint.pt"
    a = argparse.Namespace(tiny=False, device="cuda", sim=[], checkpoint=str(ck), prior="p.pt",
                           tactile_model="literal", protocol="paper", states=64, action_std=0.3, rounds=5,
                           gap=2, probe_minutes=None)  # fmt: skip
    steps = SUITE.steps_of("signal", a)
    assert [s.name for s in steps] == ["checkpoint", "random_cap", "random_rotate", "random_faucet"]
    assert all(s.kind == "guidance_signal" and "--prior" in s.argv for s in steps)
    assert all(s.argv[s.argv.index("--groups") + 1] == "64" for s in steps)  # --states: groups per round
    assert all(s.argv[s.argv.index("--rounds") + 1] == "5" and "--states-out" in s.argv for s in steps)
    assert steps[0].argv[-2:] == ["--checkpoint", str(ck)] and "--protocol" not in steps[0].argv
    rand = ["--random", "--action-std", "0.3", "--task", "rotate", "--hand", "leap", "--protocol", "paper"]
    assert steps[2].argv[-9:] == rand
    out = tmp_path / "o"
    with pytest.raises(SystemExit):  # a checkpoint that is not there stops the suite before any step
        SUITE.main(["signal", "--device", "cpu", "--tiny", "--out", str(out), "--checkpoint", str(ck)])
    assert not out.exists()

"""dexmani_warp.benchmarks.suite (bench/suite.py): a CPU smoke run of the throughput preset, resume, bad
input, the step tables and the readers of the steps' files."""

import argparse
import json
from pathlib import Path

import pytest

from dexmani_warp import results as R
from dexmani_warp.benchmarks import guidance, report, suite_steps
from dexmani_warp.benchmarks import suite as SUITE

ROOT = Path(__file__).resolve().parents[2]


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
    page = report.report(R.load_all(tmp_path), R.sim_defaults(), tmp_path)
    assert "[run/leap_cap](run/leap_cap/)" in page
    # a step whose result.json exists is skipped: the same command resumes instead of rerunning
    stamp = (out / "leap_cap" / "result.json").stat().st_mtime_ns
    capsys.readouterr()
    assert SUITE.main(["throughput", "--device", "cpu", "--tiny", "--out", str(out)]) == 0
    assert "leap_cap: done before" in capsys.readouterr().out
    assert (out / "leap_cap" / "result.json").stat().st_mtime_ns == stamp


def test_bad_input_stops_before_any_step(tmp_path):
    with pytest.raises(ValueError, match="SimCfg.njmax"):
        bad = ["--env", "sim.njmax=1.5"]
        SUITE.main(["throughput", "--device", "cpu", "--tiny", "--out", str(tmp_path), *bad])
    with pytest.raises(SystemExit):
        SUITE.main(["grid", "--device", "cpu", "--tiny", "--out", str(tmp_path), "--only", "leap_nothing"])
    assert not any(tmp_path.iterdir())


def test_a_failing_or_hanging_step_is_reported_and_writes_no_result(tmp_path, monkeypatch):
    read = suite_steps.read_throughput
    broken = SUITE.Step("broken", "sim_throughput", "fails", ["-c", "raise SystemExit(3)"], read)
    silent = SUITE.Step("silent", "sim_throughput", "hangs", ["-c", "import time; time.sleep(60)"], read)
    monkeypatch.setattr(SUITE, "steps_of", lambda preset, a: [broken, silent])
    out = tmp_path / "r"
    args = ["throughput", "--device", "cpu", "--tiny", "--out", str(out), "--step-timeout", "2"]
    assert SUITE.main(args) == 1  # both ran (the second after the first failed), neither wrote a result
    assert not (out / "broken" / "result.json").exists() and not (out / "silent" / "result.json").exists()
    assert "killed after 2 s" in (out / "silent" / "log.txt").read_text()  # a silent hang is killed too


def _guidance_out() -> dict:
    """What dexmani_warp.benchmarks.guidance.run returns, for the parts the suite's figure rows read."""
    args = {"num_envs": 8192, "vision_envs": 8192, "iter_envs": 8192, "hand": "leap", "task": "cap",
            "encoder": "compile+graph"}  # fmt: skip
    it = {"nan_check": False, "rollout_s": 1.038, "update_s": 0.436}
    ppo = {**it, "method": "ppo", "encode_every": 1, "s_per_iter": 1.474, "x_ppo": 1.0, "parts_s": {},
           "rollout_split": [("task env.step", 0.65)]}  # fmt: skip
    dex = {**it, "method": "dexmani", "encode_every": 4, "s_per_iter": 2.734, "x_ppo": 1.8549,
           "rollout_s": 2.114, "update_s": 0.62, "parts_s": {"guidance": 0.034},
           "rollout_split": [("vision", 0.7), ("  render", 0.563)]}  # fmt: skip
    return {
        "args": args,
        "guidance_ms": {
            "candidate FK + J (Warp, 1 launch)": 0.4951,
            "whole guidance step (Algorithm 1)": 1.643,
        },
        "guidance_host_syncs": "none (torch.cuda.set_sync_debug_mode('error') passed)",
        "vision_ms": {"raytrace_sensor": 34.6, "encoder_compiled": 46.429, "compile_s": 14.04},
        "vision_labels": {"raytrace_sensor": "of which raytrace (refit + SensorCamera)",
                          "encoder_compiled": "encoder, torch.compile"},  # fmt: skip
        "iterations": [ppo, dex, {**dex, "method": "vt", "nan_check": True}],
    }


def test_guidance_figures_become_rows():
    rows = guidance.figure_rows(_guidance_out())
    by = {r["part"]: r for r in rows}
    assert by["whole guidance step (Algorithm 1)"]["ms_per_step"] == 1.643
    assert by["candidate FK + J (Warp, 1 launch)"]["ms_per_step"] == 0.495  # the printed precision
    assert by["host synchronisations in the guidance step"]["count"] == 0
    assert by["of which raytrace (refit + SensorCamera)"]["ms_per_step"] == 34.6
    assert by["torch.compile of the encoder (first call)"]["seconds"] == 14.0
    assert by["encoder, torch.compile"]["ms_per_step"] == 46.429
    assert by["PPO"]["rollout_parts_s"] == {"task env.step": 0.65}
    dex = by["DexMani, z every 4 steps, compiled encoder"]
    assert dex["x_ppo"] == 1.85 and dex["encode_every"] == 4 and dex["rollout_parts_s"]["render"] == 0.563
    assert dex["guidance_s"] == 0.034 and dex["num_envs"] == 8192 and dex["task"] == "cap"
    assert "VT, z every 4 steps, compiled encoder, NaN check on" in by


def test_train_step_reads_the_curve_and_whichever_evaluation_the_run_wrote(tmp_path):
    run, folder = tmp_path / "run", tmp_path / "step"
    run.mkdir(), folder.mkdir()
    curve = [{"iteration": 2, "env_steps": 64, "success_rate": None, "mean_angle": None}]
    (run / "curve.json").write_text(json.dumps(curve))
    (run / "curve.csv").write_text("iteration,env_steps,success_rate,mean_angle\n2,64,,\n")
    (folder / "log.txt").write_text("x\nnefc overflow - increase njmax\n")
    argv = ["train/run.py", "--task", "cap", "--hand", "leap", "--method", "ppo", "--out", str(run)]
    step = SUITE.Step("ppo", "train", "t", argv, suite_steps.read_train)
    a = argparse.Namespace(sim=[])
    (row,) = suite_steps.read_train(step, folder, a)
    assert (row["method"], row["task"], row["num_envs"]) == ("ppo", "cap", None)
    assert row["nefc_overflow_lines"] == 1
    assert "eval" not in row and "eval_protocol" not in row and (folder / "curve.csv").exists()
    # the protocol evaluator's eval_<tag>.json when there is no eval.json
    ev = {"results": {"mean": {"seen": {"success_rate": {"mean": 0.5, "std": None}, "per_object": {}}}}}
    (run / "eval_2x1.json").write_text(json.dumps(ev))
    (run / "eval_2x1.partial.json").write_text("{}")
    (row,) = suite_steps.read_train(step, folder, a)
    assert row["eval_protocol"] == {"mean": {"seen": {"success_rate": 0.5}}} and "eval" not in row
    assert (folder / "eval_2x1.json").exists() and "eval_2x1.json" in step.files
    # train/run.py's quick evaluation (eval.json) beside it: both are read
    (run / "eval.json").write_text(json.dumps({"seen": {"success_rate": 0.25, "mean_angle": 1.0}}))
    (row,) = suite_steps.read_train(step, folder, a)
    assert row["eval"]["seen"]["success_rate"] == 0.25 and row["eval_protocol"]["mean"]["seen"]


def test_warp_noise_is_dropped_from_a_step_log_and_figures_stay_finite():
    assert SUITE.noise("Module newton._src.x 6e1b744 load on device 'cpu' took 0.45 ms  (cached)\n")
    assert SUITE.noise("Warp 1.19.0 initialized:\n") and SUITE.noise('     "cpu"      : "CPU"\n')
    assert not SUITE.noise("| leap | cap | 2 | 1,234 |\n")
    assert not SUITE.noise("Warp CUDA warning: no driver\n")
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


def _command_text(script: Path) -> str:
    """The text of ``script`` and of the command modules it imports (dexmani_warp.commands / .benchmarks,
    transitively): where its flags are declared."""
    import ast
    import importlib.util

    seen, todo, texts = set(), [script], []
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        text = path.read_text()
        texts.append(text)
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, ast.ImportFrom) or not node.module:
                continue
            mod = node.module
            if node.level:  # relative: inside the package of ``path``
                mod = ".".join(("dexmani_warp", path.parent.name, mod))
            if mod.split(".")[:2] in (["dexmani_warp", "commands"], ["dexmani_warp", "benchmarks"]):
                todo.append(Path(importlib.util.find_spec(mod).origin))
    return "\n".join(texts)


@pytest.mark.parametrize("tiny", [True, False])
def test_every_step_passes_only_flags_its_script_declares(tiny, tmp_path):
    """Each step's command, at smoke and at full size, names its script and only flags that script (or the
    shared parsers of dexmani_warp/cli.py) declares."""
    a = argparse.Namespace(tiny=tiny, device="cuda", sim=["njmax=200"], work=str(tmp_path), checkpoint="c.pt",
                           prior="p.pt", tactile_model="literal", protocol="paper", states=64, action_std=0.3,
                           rounds=5, gap=2, probe_minutes=3.0)  # fmt: skip
    shared = (ROOT / "dexmani_warp" / "cli.py").read_text()
    for preset in suite_steps.PRESETS:
        for step in suite_steps.steps_of(preset, a):
            script = ROOT / step.argv[0]
            text = _command_text(script)
            flags = {x for x in step.argv[1:] if x.startswith("--")}
            missing = sorted(f for f in flags if f'"{f}"' not in text and f'"{f}"' not in shared)
            assert not missing, f"{preset}/{step.name}: {script.name} declares no {missing}"

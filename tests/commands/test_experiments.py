"""train/experiments.py: grids, the printed commands, skip / resume / evaluate-only with a mocked run.py."""

import json
import pathlib
import sys
import threading

import pytest
import torch

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMALL = ["--seeds", "1", "--budget", "1000", "--preset", "cpu", "--num-envs", "2", "--device", "cpu"]


def _load():
    from dexmani_warp.commands import experiments

    return experiments


@pytest.fixture
def exp(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)  # commands name train/run.py relative to the working folder
    (tmp_path / "priors").mkdir()
    for v in ("dexmani", "vt", "vtm", "vta", "vta-e"):
        (tmp_path / "priors" / f"{v}.pt").write_bytes(b"frozen prior stand-in")
    return _load()


def _line(res, name, method, extra=""):
    """The printed line of a decisive-grid run: train (63 iterations, cpu preset, 2 envs) && evaluate."""
    out = f"{res}/runs/{name}"
    return (
        f"python train/run.py --task cap --hand leap --method {method}{extra} --seed 0 --out {out} "
        "--iterations 63 --preset cpu --num-envs 2 --no-eval --device cpu && python train/evaluate.py "
        f"{out} --episodes-per-object 1000 --seeds 3 --policy mean --tag 1000x3 --device cpu"
    )


def test_grids(exp):
    g = exp.GRIDS
    assert len(g["table1"]) == 18 and len(g["table2"]) == 12 and len(g["ablation"]) == 8
    assert g["quality"] == g["table1"]  # Table 4 is measured on Table 1's runs
    assert set(g["decisive"]) <= set(g["table1"]) | set(g["ablation"])
    assert len(g["all"]) == 18 + 8 + 12 - 2  # DexMani energy on LEAP cap / faucet is in table1 and ablation
    runs = exp.grid_runs("decisive", 2)
    assert [r.name for r in runs[:4]] == [
        "cap_leap_ppo_s0",
        "cap_leap_dexmani_s0",
        "cap_leap_dexmani_zero_s0",
        "cap_leap_dexmani_shuffled_s0",
    ]
    assert runs[4].name == "cap_leap_ppo_s1"  # seed-major
    assert {r.guidance for r in exp.grid_runs("table2", 1) if r.method == "vta-e"} == {"energy"}
    with pytest.raises(SystemExit, match="GRID 'table9'"):
        exp.grid_runs("table9", 1)


def test_print_lists_the_expected_commands(exp, tmp_path, capsys):
    res = tmp_path / "res"
    pri = tmp_path / "priors"
    argv = ["decisive", *SMALL, "--results", str(res), "--priors", str(pri), "--print", "--protocol", ""]
    assert exp.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    # 1000 env-steps / (2 envs x 8 steps per env of the cpu preset) = 62.5 -> 63 iterations for every method
    dm = f" --guidance energy --prior {pri}/dexmani.pt"
    assert lines == [
        _line(res, "cap_leap_ppo_s0", "ppo"),
        _line(res, "cap_leap_dexmani_s0", "dexmani", dm),
        _line(res, "cap_leap_dexmani_zero_s0", "dexmani", dm.replace("energy", "zero")),
        _line(res, "cap_leap_dexmani_shuffled_s0", "dexmani", dm.replace("energy", "shuffled")),
    ]
    assert not res.exists()  # --print writes nothing
    rec = exp.run_settings(exp.grid_runs("decisive", 1)[0], exp.parse_args(argv))
    assert rec["iterations"] == 63 and rec["env_steps"] == 63 * 16 and rec["budget"] == 1000
    # the default protocol is passed through; --extra goes to every run.py command; --parallel leaves it
    argv = ["table1", *SMALL, "--results", str(tmp_path / "r2"), "--priors", str(pri), "--print"]
    assert exp.main([*argv, "--extra", "--env sim.collide_every=2", "--only", "faucet_leap_vta-e_s0"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    assert (
        "--method vta-e --guidance energy" in line
        and "--protocol paper --device cpu --env sim.collide_every=2 &&" in line
    )
    assert "--preset paper" in line  # the paper protocol fixes its PPO preset, and the budget counts in it
    # a missing prior blocks its runs (listed with the command that makes it), others still print
    (pri / "vtm.pt").unlink()
    assert (
        exp.main(["table2", *SMALL, "--results", str(tmp_path / "r3"), "--priors", str(pri), "--print"]) == 0
    )
    out = capsys.readouterr()
    assert len(out.out.splitlines()) == 9
    assert out.err.count("# blocked:") == 3 and "train/pretrain.py --variant vtm" in out.err


class FakeRunPy:
    """Stands in for subprocess.run of train/run.py and train/evaluate.py: writes what they would."""

    def __init__(self, fail: str | None = None):
        self.calls, self.fail, self.lock = [], fail, threading.Lock()

    def __call__(self, cmd, **kw):
        with self.lock:
            self.calls.append(cmd)
        script = pathlib.Path(cmd[1]).name
        out = pathlib.Path(cmd[cmd.index("--out") + 1] if script == "run.py" else cmd[2])
        if self.fail and self.fail in str(out):
            return type("R", (), {"returncode": 3})()
        if script == "run.py":
            it = int(cmd[cmd.index("--iterations") + 1])
            prev = (
                torch.load(out / "checkpoint.pt", weights_only=False)["infos"]["next_iter"]
                if "--resume" in cmd
                else 0
            )
            torch.save({"infos": {"next_iter": prev + it}}, out / "checkpoint.pt")
            (out / "curve.json").write_text(json.dumps([{"env_steps": (prev + it) * 16}]))
        else:
            tag = cmd[cmd.index("--tag") + 1]
            (out / f"eval_{tag}.json").write_text("{}")
        return type("R", (), {"returncode": 0})()


def test_skip_resume_evaluate_only_and_new(exp, tmp_path, monkeypatch, capsys):
    res, pri = tmp_path / "res", tmp_path / "priors"
    argv = ["decisive", *SMALL, "--results", str(res), "--priors", str(pri), "--protocol", ""]
    runs = res / "runs"
    for name in ("cap_leap_ppo_s0", "cap_leap_dexmani_s0", "cap_leap_dexmani_zero_s0"):
        (runs / name).mkdir(parents=True)
    (runs / "cap_leap_ppo_s0" / "eval_1000x3.json").write_text("{}")  # finished: skipped
    torch.save({"infos": {"next_iter": 20}}, runs / "cap_leap_dexmani_s0" / "checkpoint.pt")  # interrupted
    torch.save({"infos": {"next_iter": 63}}, runs / "cap_leap_dexmani_zero_s0" / "checkpoint.pt")  # trained
    fake = FakeRunPy()
    monkeypatch.setattr(exp.subprocess, "run", fake)
    assert exp.main([*argv, "--parallel", "2"]) == 0
    out = capsys.readouterr()
    assert "# done: cap_leap_ppo_s0" in out.err and "3/3 runs finished" in out.out
    by_run = {}
    for cmd in fake.calls:
        script = pathlib.Path(cmd[1]).name
        run = pathlib.Path(cmd[cmd.index("--out") + 1] if script == "run.py" else cmd[2]).name
        by_run.setdefault(run, []).append(cmd)
    assert sorted(by_run) == [
        "cap_leap_dexmani_s0",
        "cap_leap_dexmani_shuffled_s0",
        "cap_leap_dexmani_zero_s0",
    ]
    resume, ev = by_run["cap_leap_dexmani_s0"]
    assert "--resume" in resume and resume[resume.index("--iterations") + 1] == "43"  # 63 - 20 more
    assert pathlib.Path(ev[1]).name == "evaluate.py"
    (only_eval,) = by_run["cap_leap_dexmani_zero_s0"]
    assert pathlib.Path(only_eval[1]).name == "evaluate.py"
    new, _ = by_run["cap_leap_dexmani_shuffled_s0"]
    assert "--resume" not in new and new[new.index("--iterations") + 1] == "63"
    assert new[0] == sys.executable
    log = (runs / "cap_leap_dexmani_s0" / "queue.log").read_text()
    assert log.count("$ ") == 2 and "--resume" in log
    # everything is done now: nothing runs, nothing prints
    fake.calls.clear()
    assert exp.main(argv) == 0 and fake.calls == []
    assert exp.main([*argv, "--print"]) == 0
    assert capsys.readouterr().out == ""
    # a queue with another budget refuses the folders
    with pytest.raises(
        SystemExit, match=r"experiment.json: made with budget=1000, this queue has budget=2000"
    ):
        exp.main([*argv[:4], "2000", *argv[5:]])
    with pytest.raises(SystemExit, match="--only: \\['cap_leap_vt_s0'\\] not in grid decisive"):
        exp.main([*argv, "--only", "cap_leap_vt_s0"])


def test_failed_run_is_reported(exp, tmp_path, monkeypatch, capsys):
    res, pri = tmp_path / "res", tmp_path / "priors"
    monkeypatch.setattr(exp.subprocess, "run", FakeRunPy(fail="dexmani_zero"))
    argv = ["decisive", *SMALL, "--results", str(res), "--priors", str(pri), "--protocol", ""]
    assert exp.main(argv) == 1
    err = capsys.readouterr().err
    assert "FAILED cap_leap_dexmani_zero_s0" in err and "queue.log" in err
    assert "exit code 3" in (res / "runs" / "cap_leap_dexmani_zero_s0" / "queue.log").read_text()
    assert (res / "runs" / "cap_leap_ppo_s0" / "eval_1000x3.json").is_file()  # the others finished


def test_train_run_claims_the_folder_the_queue_prepared(exp, tmp_path):
    """The queue writes experiment.json (and queue.log) before train/run.py starts in the same folder."""
    from dexmani_warp.commands import train as run
    from dexmani_warp.runs import check_output

    spec = exp.grid_runs("decisive", 1)[0]
    p = exp.plan(spec, exp.parse_args(["decisive", *SMALL, "--results", str(tmp_path)]), "python")
    exp.write_record(p)
    (pathlib.Path(p["out"]) / exp.LOG_FILE).write_text("$ python train/run.py ...\n")
    assert check_output(p["out"], **run.RUN_FILES) == "new"

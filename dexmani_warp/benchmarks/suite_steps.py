"""The steps of the benchmark suite (``dexmani_warp.benchmarks.suite``): per preset, which script runs with
which arguments, and how its figures are read back from the files it writes (its ``result.json``, or the
run folder of a training) — never from its printed output.

A step's ``argv`` may hold ``{folder}``: the step's folder inside ``--out``, where the step writes its
``result.json`` (``--result {folder}``) and its raw files.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from dexmani_warp import results as R
from dexmani_warp.benchmarks.record import ROOT
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names

PRESETS = ("throughput", "grid", "accuracy", "profile", "train", "signal")


@dataclass
class Step:
    """One measurement: a script run in its own process, and how the files it writes become figures."""

    name: str  # folder name inside --out
    kind: str  # results.KINDS key
    topic: str
    argv: list[str]  # the command, from the repository root
    read: Callable  # (step, step folder, suite args) -> list of figure rows
    settings: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)  # raw files the command writes into the step folder


# -------------------------------------------------------------------------------------------- readers
def read_result(step: Step, folder: Path, args) -> list[dict]:
    """The figures of the ``result.json`` the step wrote (``--result {folder}``)."""
    return R.load(folder / "result.json")["figures"]


def read_throughput(step: Step, folder: Path, args) -> list[dict]:
    """The rows bench/sim_throughput.py appended to ``rows.json`` (``--out``)."""
    from dexmani_warp.benchmarks.sim_throughput import figure_row

    rows = json.loads((folder / "rows.json").read_text())
    for row in rows:
        row["sim_resolved"] = row.get("sim_resolved") or R.sim_resolved(row["sim"])  # the env's own SimCfg
    return [figure_row(r) for r in rows]


def read_profile(step: Step, folder: Path, args) -> list[dict]:
    """The profile's row, with the Chrome trace (``--trace``) summarised into parts, then dropped (a trace
    is megabytes) unless ``--keep-traces``."""
    from dexmani_warp.benchmarks import trace_summary

    (row,) = read_result(step, folder, args)
    trace = folder / "trace.json"
    if trace.exists():
        row.update(trace_summary.figures(str(trace), steps=3))
        if not args.keep_traces:
            trace.unlink()
    return [row]


def eval_files(run: Path) -> list[Path]:
    """The run's evaluations: ``eval.json`` (train/run.py's quick evaluation) and the newest
    ``eval_<tag>.json`` (train/evaluate.py's protocol), those that exist."""
    out = [run / "eval.json"] if (run / "eval.json").exists() else []
    tagged = [p for p in run.glob("eval_*.json") if not p.name.endswith(".partial.json")]
    return out + ([max(tagged, key=lambda p: p.stat().st_mtime)] if tagged else [])


def protocol_eval_figures(ev: dict) -> dict:
    """An ``eval_<tag>.json`` as {policy: {split: {metric: mean over seeds}}} (its ``results``)."""
    out = {}
    for policy, splits in (ev.get("results") or {}).items():
        for split, metrics in (splits or {}).items():
            if isinstance(metrics, dict):
                out.setdefault(policy, {})[split] = {
                    k: v["mean"] for k, v in metrics.items() if isinstance(v, dict) and "mean" in v
                }
    return out


def read_train(step: Step, folder: Path, args) -> list[dict]:
    """The run folder's ``curve.json`` (else ``curve.csv``), its evaluations (``eval_files``) and the envs per
    process of its checkpoint; the curve and the evaluations are copied beside result.json."""
    from dexmani_warp.rl.build import checkpoint_build_cfg
    from dexmani_warp.rl.runner import read_checkpoint

    run = Path(step.argv[step.argv.index("--out") + 1])
    run = run if run.is_absolute() else ROOT / run
    if (run / "curve.json").exists():
        curve = json.loads((run / "curve.json").read_text())
    else:
        curve = [{k: _number(v) if v != "" else None for k, v in r.items()}
                 for r in csv.DictReader((run / "curve.csv").open())]  # fmt: skip
    method = step.argv[step.argv.index("--method") + 1]
    row = {
        "method": method,
        "task": step.argv[step.argv.index("--task") + 1],
        "hand": step.argv[step.argv.index("--hand") + 1],
        "sim": list(args.sim),
        "sim_resolved": R.sim_resolved(args.sim),
        **R.train_figures(curve),
    }
    ckpt = run / "checkpoint.pt"
    row["num_envs"] = None
    if ckpt.exists():
        row["num_envs"] = checkpoint_build_cfg(ckpt, read_checkpoint(ckpt).get("infos")).envs
    for ev_path in eval_files(run):
        ev = json.loads(ev_path.read_text())
        if ev_path.name == "eval.json":
            row["eval"] = R.eval_figures(ev)
        else:
            row["eval_protocol"] = protocol_eval_figures(ev)
        (folder / ev_path.name).write_text(json.dumps(ev, indent=1))
        step.files[ev_path.name] = f"{ev_path.name} of the run"
    (folder / "curve.csv").write_text((run / "curve.csv").read_text())
    step.files["curve.csv"] = "curve.csv of the run"
    # MuJoCo-Warp's constraint-buffer warnings in the step's log (a library warning, not a figure line)
    row["nefc_overflow_lines"] = (folder / "log.txt").read_text().count("nefc overflow")
    return [row]


def _number(cell: str):
    for kind in (int, float):
        try:
            return kind(cell)
        except ValueError:
            pass
    return cell


# ------------------------------------------------------------------------------------------- presets
RESULT = ["--result", "{folder}"]  # the step writes {folder}/result.json
ROWS = {"rows.json": "rows"}


def _sizes(a, tiny, full):
    return tiny if a.tiny else full


def throughput_cmd(a, which: list[str], extra: list[str] = ()) -> list[str]:
    """bench/sim_throughput.py on the hands / tasks ``which`` at the preset's size, then ``extra``."""
    steps, n = _sizes(a, "1", "20"), str(_sizes(a, 2, 8192))
    return ["bench/sim_throughput.py", "--steps", steps, "--out", "{folder}/rows.json", *a.dev, *a.simargs,
            *which, "--sizes", n, *extra]  # fmt: skip


def throughput_steps(a) -> list[Step]:
    n, stagger = _sizes(a, 2, 8192), ["--random-episode-length"]
    table = [  # name, what differs, arguments
        ("leap_cap", "", []),
        ("leap_cap_resets", ", episodes staggered (resets in every step)", stagger),
        ("leap_cap_paper", ", paper protocol, episodes staggered", ["--protocol", "paper", *stagger]),
    ]
    return [Step(name, "sim_throughput", f"LEAP + cap throughput at {n} worlds{what}",
                 throughput_cmd(a, ["--hands", "leap", "--tasks"], args), read_throughput, files=dict(ROWS))
            for name, what, args in table]  # fmt: skip


def grid_steps(a) -> list[Step]:
    n = _sizes(a, 2, 8192)
    out = [Step(f"{h}_cap", "sim_throughput", f"{h} + cap throughput at {n} worlds",
                throughput_cmd(a, ["--hands", h, "--tasks"]), read_throughput, files=dict(ROWS))
           for h in BUILTIN]  # fmt: skip
    out += [Step(f"leap_{t}", "sim_throughput", f"LEAP + {t} throughput at {n} worlds",
                 throughput_cmd(a, ["--hands", "--tasks", t]), read_throughput, files=dict(ROWS))
            for t in task_names() if t != "cap"]  # fmt: skip  (cap: in the hand loop above)
    peaks = _sizes(a, ["--num-envs", "2", "--steps", "3", "--hands", "leap", "--tasks", "cap"],
                   ["--num-envs", "1024", "--steps", "30"])  # fmt: skip
    argv = ["bench/contact_peaks.py", *peaks, "--actions", "ppo0", *a.dev, *a.simargs, *RESULT]
    topic = "contacts and constraint rows per world, PPO-like actions"
    return [*out, Step("contact_peaks", "contact_peaks", topic, argv, read_result)]


def accuracy_steps(a) -> list[Step]:
    tiny = ["--num-envs", "2", "--steps", "4", "--dts", "240", "--ref", "480"]
    full = ["--num-envs", "256", "--steps", "100", "--dts", "120", "240", "480", "--ref", "960"]
    size = _sizes(a, tiny, full)
    ref = ["--ref-sim", ",".join(a.sim)] if a.sim else []
    argv = ["bench/dt_accuracy.py", *size, *a.dev, *ref, *RESULT]
    return [Step("dt_check", "dt_check", "dt check at scale against a 1/960 reference", argv, read_result)]


GUIDANCE_FULL = ["--num-envs", "8192", "--steps", "10", "--vision-envs", "8192", "--iterations", "2",
                 "--iter-envs", "8192", "--encode-every", "4"]  # fmt: skip


def profile_steps(a) -> list[Step]:
    prof = _sizes(a, ["--num-envs", "2", "--steps", "1"], ["--num-envs", "8192", "--steps", "10"])
    trace = _sizes(a, [], ["--trace", "{folder}/trace.json"])
    prior = _sizes(a, ["--tiny"], ["--steps", "3", "--reps", "10"])
    envs = _sizes(a, "16", "8192")

    def prior_step(name: str, encoder: str, extra: list[str], n: str) -> Step:
        argv = ["bench/prior.py", *prior, "--json", *extra, "--num-envs", n, *a.dev, *RESULT]
        topic = f"prior pretraining step and encoder cost, {encoder} encoder"
        return Step(name, "prior_cost", topic, argv, read_result)

    out = [
        Step("sim_profile", "sim_profile", "where a LEAP + cap control step goes",
             ["bench/sim_profile.py", *prof, *trace, *a.dev, *a.simargs, *RESULT], read_profile),
        Step("kernels", "kernels", "manipulability kernels",
             ["bench/manipulability_kernels.py", *_sizes(a, ["--quick"], ["--iters", "50"]), *a.dev, *RESULT],
             read_result),
        prior_step("prior_encode", "eager", [], envs),
    ]  # fmt: skip
    if not a.tiny:  # the guidance bench builds three 8192-env trainings; the compiled encoder compiles
        argv = ["bench/guidance.py", *GUIDANCE_FULL, *a.dev, *a.simargs, *RESULT]
        topic = "guidance, vision and PPO vs DexMani iteration time"
        out.insert(1, Step("guidance", "guidance", topic, argv, read_result))
        out.append(prior_step("prior_encode_compiled", "compiled", ["--compile"], "8192"))
    return out


def train_steps(a) -> list[Step]:
    work = Path(a.work)
    # the final evaluation: its defaults on a GPU (100 episodes per object x 3 seeds); on the CPU smoke run
    # the quick evaluation with every split's worlds in one env
    base = _sizes(a, ["--preset", "cpu", "--num-envs", "2", "--iterations", "2", "--eval-envs", "16",
                      "--save-every", "1"], ["--save-every", "5"])  # fmt: skip
    table = [  # name, method, title, full-size arguments
        ("ppo_leap_cap", "ppo", "PPO", ["--iterations", "86", "--max-minutes", "3"]),
        ("dexmani_leap_cap", "dexmani", "DexMani",
         ["--iterations", "30", "--max-minutes", "8", "--encode-every", "4"]),
    ]  # fmt: skip
    return [Step(name, "train", f"{title} on LEAP + Unscrew Cap",
                 ["train/run.py", "--task", "cap", "--hand", "leap", "--method", method, *base,
                  *_sizes(a, [], full), "--out", str(work / name), *a.dev, *a.simargs], read_train)
            for name, method, title, full in table]  # fmt: skip


def signal_steps(a) -> list[Step]:
    size = _sizes(a, ["--groups", "2", "--rounds", "1", "--warmup", "4"],
                  ["--groups", str(a.states), "--rounds", str(a.rounds), "--gap", str(a.gap)])  # fmt: skip
    size += ["--max-minutes", str(a.probe_minutes)] if a.probe_minutes else []
    probe = ["bench/guidance_signal.py", *size, "--json", "{folder}/signal.json", *a.dev]
    probe += ["--states-out", "{folder}/states.npz", *RESULT]
    probe += ["--tactile-model", a.tactile_model] + (["--prior", a.prior] if a.prior else [])
    files = {"signal.json": "the probe's figures (mean, sem, n)",
             "states.npz": "the used states (bench/signal_ceiling.py reads them)"}  # fmt: skip

    def step(name: str, topic: str, source: list[str]) -> Step:
        return Step(name, "guidance_signal", topic, [*probe, *source], read_result, files=dict(files))

    out = [step("checkpoint", f"the guidance's signal on the states of {a.checkpoint}",
                ["--checkpoint", a.checkpoint])] if a.checkpoint else []  # fmt: skip
    rand = ["--random", "--action-std", str(a.action_std)]
    proto = ["--protocol", a.protocol] if a.protocol else []
    return out + [step(f"random_{t}", f"the guidance's signal on LEAP + {t}, states from random actions",
                       [*rand, "--task", t, "--hand", "leap", *proto])
                  for t in _sizes(a, ("cap",), task_names())]  # fmt: skip


STEPS = {
    "throughput": throughput_steps,
    "grid": grid_steps,
    "accuracy": accuracy_steps,
    "profile": profile_steps,
    "train": train_steps,
    "signal": signal_steps,
}


def steps_of(preset: str, a) -> list[Step]:
    """The steps of one preset for the options ``a`` (device, tiny, sim, work, the signal options)."""
    if preset not in STEPS:
        raise ValueError(f"preset: expected one of {PRESETS} or all, got {preset!r}")
    a.dev = ["--device", a.device]
    a.simargs = ["--env", *(f"sim.{s}" for s in a.sim)] if a.sim else []
    return STEPS[preset](a)

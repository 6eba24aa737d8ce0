"""The benchmark suite: run the bench/*.py scripts on this machine and record each step in results/.

    python bench/suite.py throughput            # LEAP + cap, 8192 worlds: the defaults, with resets in every
                                                # step, and the paper protocol (a few minutes)
    python bench/suite.py grid                  # every hand on cap and every task on LEAP at 8192; peaks
    python bench/suite.py accuracy              # the dt check at scale (256 worlds, 100 steps, 1/960 ref)
    python bench/suite.py profile               # step profile + kernel trace, guidance, vision, kernels
    python bench/suite.py train                 # PPO (86 iterations) and DexMani (30) on LEAP + cap
    python bench/suite.py signal                # the guidance's signal on LEAP + cap, rotate, faucet
    python bench/suite.py signal --checkpoint runs/cap_leap_ppo/checkpoint.pt --prior runs/prior/frozen.pt
    python bench/suite.py all --out results/2026-12-20_h100_all
    python bench/suite.py throughput --sim njmax=200 tolerance=1e-6      # the same steps on other settings
    python bench/suite.py throughput --device cpu --tiny                 # a CPU smoke run (seconds)

Needs only the project installed and this checkout (the steps run bench/*.py and train/run.py from it, each in
its own process, on ``--device``). Every step writes ``<out>/<step>/result.json`` (schema:
``dexmani_warp/results.py``) atomically as it finishes, with its log beside it when that is small; a step
whose result.json exists is skipped, so rerunning the same command after an interruption resumes (``--force``
reruns; on another day pass the same ``--out``). Training steps resume their run folder (``--work``).
``--out`` defaults to ``results/<date>_<gpu>_<preset>`` in this checkout;
``python bench/report_benchmarks.py`` then regenerates docs/benchmarks.md and the README's status table from
results/.
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from dexmani_warp import results as R
from dexmani_warp.cli import add_device
from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import task_names

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PRESETS = ("throughput", "grid", "accuracy", "profile", "train", "signal")
LOG_LIMIT = 64_000  # bytes of a step's log kept beside its result.json (the tail, when longer)
# Warp's start-up block and per-module load lines: thousands of lines that say nothing about the figures
NOISE = re.compile(
    r"^Module .* load on device|^Warp [\d.]+ initialized"
    r"|^   (CUDA Toolkit|Devices:|Kernel cache:)|^     [\"/]"
)


@dataclass
class Step:
    """One measurement: a script run in its own process, and how its output becomes figures."""

    name: str  # folder name inside --out
    kind: str  # results.KINDS key
    topic: str
    argv: list[str]  # the command, from the repository root
    parse: object  # (step, output text, step folder, args) -> list of figure rows
    settings: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)  # raw files the command writes into the step folder


# ------------------------------------------------------------------------------------------- parsers
def parse_table(text: str) -> list[dict]:
    """The rows of the Markdown tables in ``text`` as {header: cell} (other lines between rows skipped; a
    repeated header gets its column number appended)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.startswith("|")]
    rows, head = [], None
    for i, line in enumerate(lines):
        if set(line) <= set("|-"):
            continue
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        if i + 1 < len(lines) and set(lines[i + 1]) <= set("|-"):
            head = [h if h not in cells[:j] else f"{h} ({j})" for j, h in enumerate(cells)]
        elif head is not None:
            rows.append(dict(zip(head, (number(c) for c in cells))))
    return rows


def number(cell: str):
    text = cell.replace(",", "")
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return cell


def simcfg_from_repr(line: str) -> dict:
    """``SimCfg(dt=..., ...)`` as the scripts print it -> dict."""
    body = line[line.index("SimCfg(") + 7 : line.rindex(")")]
    return {k: ast.literal_eval(v) for k, _, v in (p.partition("=") for p in re.split(r", (?=\w+=)", body))}


def parse_throughput(step: Step, text: str, folder: Path, args) -> list[dict]:
    rows = json.loads((folder / "rows.json").read_text())
    for row in rows:
        row["sim_resolved"] = row.get("sim_resolved") or R.sim_resolved(row["sim"])  # the env's own SimCfg
        row.pop("device", None)
    return rows


DT_KEYS = {
    "median |Δθ| end [rad]": "angle_err_median_rad",
    "p90 |Δθ| end [rad]": "angle_err_p90_rad",
    "force RMS err [N]": "force_rms_err_n",
    "ref force RMS [N]": "ref_force_rms_n",
    "contact agreement": "contact_agreement",
    "control env-steps/s": "control_steps_per_s",
    "exploded": "exploded",
    "force RMS [N]": "force_rms_n",
    "max force [N]": "max_force_n",
}


def int_arg(argv: list[str], *flags: str) -> int:
    """The int after the first of ``flags`` (a flag and its older aliases) that ``argv`` holds."""
    flag = next(f for f in flags if f in argv)
    return int(argv[argv.index(flag) + 1])


def parse_dt(step: Step, text: str, folder: Path, args) -> list[dict]:
    ref_line = next(ln for ln in text.splitlines() if ln.startswith("reference: SimCfg("))
    ref = simcfg_from_repr(ref_line)
    envs, steps = int_arg(step.argv, "--num-envs"), int_arg(step.argv, "--steps")
    out = []
    for t in parse_table(text):
        label = str(t["dt / settings"])
        if "(reference)" in label:
            continue
        sim = [*args.sim, f"dt={label}"] if label.startswith("1/") else label.split(",")
        row = {"hand": "leap", "task": "cap", "num_envs": envs, "steps": steps, "label": label, "sim": sim}
        row["sim_resolved"] = R.sim_resolved(sim)
        row["reference_resolved"] = ref
        row.update({k: t[h] for h, k in DT_KEYS.items() if h in t})
        out.append(row)
    return out


PART = re.compile(r"^(\S.*?)\s{2,}([\d.]+)\s+(\d+)\s+([\d.]+)\s*$")


def parse_profile(step: Step, text: str, folder: Path, args) -> list[dict]:
    row = {"hand": "leap", "task": "cap", "num_envs": int_arg(step.argv, "--num-envs", "--envs")}
    row["sim"] = list(args.sim)
    pats = {
        r"per world: contacts mean ([\d.]+) max (\d+) .*constraint rows mean ([\d.]+) max (\d+)": (
            "contacts_mean",
            "contacts_max",
            "rows_mean",
            "rows_max",
        ),
        r"host time to issue one env.step: ([\d.]+) ms": ("host_issue_ms",),
        r"host syncs in one env.step \(torch\): (\d+)": ("host_syncs",),
        r"broad-phase pairs to the narrow phase: ([\d.]+) per world": ("broad_phase_pairs_per_world",),
        r"solver iterations per world .*: mean ([\d.]+), p99 (\d+), max \d+, at the cap \(\d+\) ([\d.]+)%": (
            "solver_iterations_mean",
            "solver_iterations_p99",
            "solver_iterations_at_cap",
        ),
        r"per env.step: (\d+) GPU kernels / copies, ([\d.]+) ms of kernel time, ([\d.]+) ms wall": (
            "trace_kernels_per_step",
            "trace_gpu_ms",
            "trace_wall_ms",
        ),
    }
    for line in text.splitlines():
        if line.startswith("SimCfg: SimCfg("):
            row["sim_resolved"] = simcfg_from_repr(line)
        for pat, keys in pats.items():
            m = re.search(pat, line)
            if m:
                row.update({k: number(v) for k, v in zip(keys, m.groups())})
    if "solver_iterations_at_cap" in row:  # printed as a percentage
        row["solver_iterations_at_cap"] /= 100
        m = PART.match(line)
        if m and not line.startswith("part "):
            row.setdefault("parts_ms", {})[m[1].strip()] = float(m[2])
            row.setdefault("parts_per_step", {})[m[1].strip()] = int(m[3])
    trace = folder / "trace.json"
    if trace.exists():  # summarised into parts, then dropped: a trace is megabytes
        sys.path.insert(0, str(HERE))
        import trace_summary

        s = trace_summary.summarize(trace_summary.load(str(trace)), steps=3)
        row["trace_parts_ms"] = {k: round(v, 3) for k, v in s["parts"].items()}
        row["trace_busy_ms"] = round(s["busy_ms"], 3)
        row["trace_top_kernels"] = [
            {"kernel": n, "ms_per_step": round(ms, 3), "launches_per_step": round(c, 1)}
            for n, ms, c in s["top"][:10]
        ]
        if not args.keep_traces:
            trace.unlink()
    return [row]


GUIDE = re.compile(r"^  (\s*\S.*?)\s{2,}(-?[\d.]+) (ms|s)\b(.*)$")
RUN = re.compile(r"^  (PPO|DexMani)\s+([\d.]+) s / iteration\s+\((.*)\)")
SPLIT = re.compile(r"^      (\S.*?)\s{2,}(-?[\d.]+) s(?: \((\d+) calls\))?")


def parse_guidance(step: Step, text: str, folder: Path, args) -> list[dict]:
    rows, section, last = [], None, None
    envs = {"guidance": ("--num-envs", "--envs"), "vision": ("--vision-envs",), "iteration": ("--iter-envs",)}
    for line in text.splitlines():
        head = line.split(" ", 1)[0]
        if head in envs:
            section = head
            continue
        if section is None:
            continue
        n = int_arg(step.argv, *envs[section])
        m = RUN.match(line)
        if m:
            info = m[3]
            enc = re.search(r"encoder every (\d+)(, torch.compile)?", info)
            part = m[1]
            if enc:
                every = "step" if enc[1] == "1" else f"{enc[1]} steps"
                part = f"DexMani, z every {every}" + (", compiled encoder" if enc[2] else ", eager")
            if "NaN check on" in info:
                part += ", NaN check on"
            last = {
                "section": "iteration",
                "part": part,
                "num_envs": n,
                "hand": "leap",
                "task": "cap",
                "s_per_iteration": float(m[2]),
            }
            for key, pat in (
                ("rollout_s", r"rollout ([\d.]+) s"),
                ("update_s", r"update ([\d.]+) s"),
                ("guidance_s", r"guidance ([\d.]+) s"),
                ("x_ppo", r"([\d.]+)x PPO"),
            ):
                mm = re.search(pat, info)
                if mm:
                    last[key] = float(mm[1])
            if enc:
                last.update(encode_every=int(enc[1]), compiled_encoder=bool(enc[2]))
            rows.append(last)
            continue
        m = SPLIT.match(line)
        if m and last is not None:
            last.setdefault("rollout_parts_s", {})[m[1].strip()] = float(m[2])
            continue
        m = GUIDE.match(line)
        if m and section in ("guidance", "vision"):
            label = m[1].strip()
            row = {"section": section, "part": label, "num_envs": n, "hand": "leap"}
            if m[3] == "ms":
                row["ms_per_step"] = float(m[2])
            else:
                row["seconds"] = float(m[2])
            sp = re.search(r"\(([\d.]+)x eager\)", m[4])
            if sp:
                row["speedup_vs_eager"] = float(sp[1])
            rows.append(row)
        if "host synchronisations in the guidance step: none" in line:
            rows.append(
                {
                    "section": "guidance",
                    "part": "host synchronisations in the guidance step",
                    "num_envs": n,
                    "hand": "leap",
                    "count": 0,
                }
            )
    return rows


KERNEL = re.compile(
    r"^\s+(\d+)\s+(\d+)\s+(\d+) \|\s+([\d.]+)\s+([\d.]+)\s+([\d.]+|-) \|\s+([\d.e+]+) \|\s+([\d.]+)"
)


def parse_kernels(step: Step, text: str, folder: Path, args) -> list[dict]:
    rows = []
    for line in text.splitlines():
        m = KERNEL.match(line)
        if m:
            graph = None if m[6] == "-" else float(m[6])  # no graph replay on the CPU
            rows.append(
                {
                    "B": int(m[1]),
                    "K": int(m[2]),
                    "D": int(m[3]),
                    "api_ms": float(m[4]),
                    "kernel_ms": float(m[5]),
                    "graph_ms": graph,
                    "candidates_per_s": float(m[7]),
                    "m_t_ms": float(m[8]),
                }
            )
    return rows


def parse_prior(step: Step, text: str, folder: Path, args) -> list[dict]:
    j = json.loads(next(ln for ln in reversed(text.splitlines()) if ln.startswith("{")))
    return [
        {
            "preset": j["preset"],
            "variant": j["variant"],
            "compile": "--compile" in step.argv,
            "params_m": j["params_m"],
            "step_ms": 1e3 * j["step_s"],
            "epoch_s": j["epoch_s"],
            "epochs_in_15min": j["epochs_in_15min"],
            "peak_train_gib": j["peak_train_gib"],
            "envs": int_arg(step.argv, "--num-envs", "--envs"),
            "encode_ms": j["encode_ms"],
            "energy_ms": j.get("energy_ms"),
            "peak_rl_gib": j["peak_rl_gib"],
        }
    ]


def parse_peaks(step: Step, text: str, folder: Path, args) -> list[dict]:
    rows = []
    for t in parse_table(text):
        keys = list(t)  # hand, task, then contacts mean / p99 / max and rows mean / p99 / max, over njmax
        rows.append(
            {
                "hand": t["hand"],
                "task": t["task"],
                "contacts_mean": t[keys[2]],
                "contacts_p99": t[keys[3]],
                "contacts_max": t[keys[4]],
                "rows_mean": t[keys[5]],
                "rows_p99": t[keys[6]],
                "rows_max": t[keys[7]],
                "over_njmax": t[keys[8]],
                "sim": list(args.sim),
                "sim_resolved": R.sim_resolved(args.sim),
            }
        )
    return rows


# every score bench/guidance_signal.py computes (its SCORES): the energy with the literal and the local
# displacement of Eq. 9, the local energy with one link of its context replaced (-d, another state's z,
# another state's m_t), greedy-M with either displacement, a random pick, the kinematic rule and the
# realized turn of the contacts
SIGNAL_SCORES = ("energy_target", "energy_local", "energy_local_flipped_d", "energy_local_other_z")
SIGNAL_SCORES += ("energy_local_other_m", "greedy_m_target", "greedy_m_local", "random", "kinematic")
SIGNAL_SCORES += ("realized_contacts",)


def parse_signal(step: Step, text: str, folder: Path, args) -> list[dict]:
    """One row: the probe's settings and, per score, Spearman(-S, Δθ) and the gain of its pick [rad]."""
    j = json.loads((folder / "signal.json").read_text())
    s = j["settings"]
    row = {
        "task": s["task"],
        "hand": s["hand"],
        "protocol": s["protocol"],
        "states_from": "checkpoint" if s.get("checkpoint") else f"random (std {s['action_std']})",
        "prior": s["prior"],
        "prior_sha256": j.get("prior_sha256"),
        "tactile_model": s["tactile_model"],
        "local_travel": s["local_travel"],
        "groups": j["groups"],
        "rounds": j["rounds"],
        "states_used": j["states_used"],
        "active_share": j["active_share"],
        "contacts_mean": j["contacts_mean"],
        "replica_spread": j["replica_spread"],
        "phantom_rate": j["phantom_rate"],
        "spread": j["spread"]["mean"],
        "best_gain_vs_mean": j["best_gain_vs_mean"]["mean"],
        "best_gain_vs_mean_sem": j["best_gain_vs_mean"]["sem"],
    }
    for k in SIGNAL_SCORES:
        for f in ("spearman", "gain_vs_mean", "gain_vs_random"):
            row[f"{k}_{f}"] = j[f"{k}_{f}"]["mean"]
            row[f"{k}_{f}_sem"] = j[f"{k}_{f}"]["sem"]
    return [row]


def parse_train(step: Step, text: str, folder: Path, args) -> list[dict]:
    run = Path(step.argv[step.argv.index("--out") + 1])
    run = run if run.is_absolute() else ROOT / run
    curve = [
        {k: number(v) if v != "" else None for k, v in r.items()}
        for r in csv.DictReader((run / "curve.csv").open())
    ]
    method = step.argv[step.argv.index("--method") + 1]
    row = {
        "method": method,
        "task": "cap",
        "hand": "leap",
        "sim": list(args.sim),
        "sim_resolved": R.sim_resolved(args.sim),
        **R.train_figures(curve),
    }
    m = re.search(r"envs=(\d+) per process", text)
    row["num_envs"] = int(m[1]) if m else None
    if (run / "eval.json").exists():
        ev = json.loads((run / "eval.json").read_text())
        row["eval"] = R.eval_figures(ev)
        (folder / "eval.json").write_text(json.dumps(ev, indent=1))
        step.files["eval.json"] = "eval.json of the run"
    (folder / "curve.csv").write_text((run / "curve.csv").read_text())
    step.files["curve.csv"] = "curve.csv of the run"
    row["nefc_overflow_lines"] = text.count("nefc overflow")
    return [row]


# --------------------------------------------------------------------------------------------- steps
def steps_of(preset: str, a) -> list[Step]:
    """The steps of one preset for the options ``a`` (device, tiny, sim, work)."""
    tiny, dev = a.tiny, ["--device", a.device]
    sim = ["--sim", *a.sim] if a.sim else []
    thr = [
        "bench/sim_throughput.py",
        "--steps",
        "1" if tiny else "20",
        "--out",
        "{folder}/rows.json",
        *dev,
        *sim,
    ]
    n = 2 if tiny else 8192
    size = ["--sizes", str(n)]
    if preset == "throughput":
        staggered = ["--random-episode-length"]
        return [
            Step(
                "leap_cap",
                "sim_throughput",
                f"LEAP + cap throughput at {n} worlds",
                [*thr, "--hands", "leap", "--tasks", *size],
                parse_throughput,
                files={"rows.json": "rows"},
            ),
            Step(
                "leap_cap_resets",
                "sim_throughput",
                f"LEAP + cap throughput at {n} worlds, episodes staggered (resets in every step)",
                [*thr, "--hands", "leap", "--tasks", *size, *staggered],
                parse_throughput,
                files={"rows.json": "rows"},
            ),
            Step(
                "leap_cap_paper",
                "sim_throughput",
                f"LEAP + cap throughput at {n} worlds, paper protocol, episodes staggered",
                [*thr, "--hands", "leap", "--tasks", *size, "--protocol", "paper", *staggered],
                parse_throughput,
                files={"rows.json": "rows"},
            ),
        ]
    if preset == "grid":
        out = [
            Step(
                f"{h}_cap",
                "sim_throughput",
                f"{h} + cap throughput at {n} worlds",
                [*thr, "--hands", h, "--tasks", *size],
                parse_throughput,
                files={"rows.json": "rows"},
            )
            for h in BUILTIN
        ]
        out += [
            Step(
                f"leap_{t}",
                "sim_throughput",
                f"LEAP + {t} throughput at {n} worlds",
                [*thr, "--hands", "--tasks", t, *size],
                parse_throughput,
                files={"rows.json": "rows"},
            )
            for t in task_names()
            if t != "cap"  # cap: in the hand loop above
        ]
        peaks = (
            ["--num-envs", "2", "--steps", "3", "--hands", "leap", "--tasks", "cap"]
            if tiny
            else ["--num-envs", "1024", "--steps", "30"]
        )
        out.append(
            Step(
                "contact_peaks",
                "contact_peaks",
                "contacts and constraint rows per world, PPO-like actions",
                ["bench/contact_peaks.py", *peaks, "--actions", "ppo0", *dev, *sim],
                parse_peaks,
            )
        )
        return out
    if preset == "accuracy":
        size = (
            ["--num-envs", "2", "--steps", "4", "--dts", "240", "--ref", "480"]
            if tiny
            else ["--num-envs", "256", "--steps", "100", "--dts", "120", "240", "480", "--ref", "960"]
        )
        ref = ["--ref-sim", ",".join(a.sim)] if a.sim else []
        return [
            Step(
                "dt_check",
                "dt_check",
                "dt check at scale against a 1/960 reference",
                ["bench/dt_accuracy.py", *size, *dev, *ref],
                parse_dt,
            )
        ]
    if preset == "profile":
        prof = ["--num-envs", "2", "--steps", "1"] if tiny else ["--num-envs", "8192", "--steps", "10"]
        trace = [] if tiny else ["--trace", "{folder}/trace.json"]
        g = (
            [
                "--num-envs",
                "4",
                "--steps",
                "1",
                "--vision-envs",
                "2",
                "--iterations",
                "1",
                "--iter-envs",
                "2",
                "--preset",
                "cpu",
                "--encode-every",
                "2",
            ]
            if tiny
            else [
                "--num-envs",
                "8192",
                "--steps",
                "10",
                "--vision-envs",
                "8192",
                "--iterations",
                "2",
                "--iter-envs",
                "8192",
                "--encode-every",
                "4",
                "--compile-encoder",
            ]
        )
        gsim = ["--sim", *a.sim] if a.sim else []
        prior = ["--tiny"] if tiny else ["--steps", "3", "--reps", "10"]
        kern = ["--quick"] if tiny else ["--iters", "50"]
        out = [
            Step(
                "sim_profile",
                "sim_profile",
                "where a LEAP + cap control step goes",
                ["bench/sim_profile.py", *prof, *trace, *dev, *sim],
                parse_profile,
            ),
            Step(
                "kernels",
                "kernels",
                "manipulability kernels",
                ["bench/manipulability_kernels.py", *kern, *dev],
                parse_kernels,
            ),
            Step(
                "prior_encode",
                "prior_cost",
                "prior pretraining step and encoder cost, eager encoder",
                ["bench/prior.py", *prior, "--json", "--num-envs", "16" if tiny else "8192", *dev],
                parse_prior,
            ),
        ]
        if not tiny:  # the guidance bench builds three 8192-env trainings; the compiled encoder compiles
            out.insert(
                1,
                Step(
                    "guidance",
                    "guidance",
                    "guidance, vision and PPO vs DexMani iteration time",
                    ["bench/guidance.py", *g, *dev, *gsim],
                    parse_guidance,
                ),
            )
            out.append(
                Step(
                    "prior_encode_compiled",
                    "prior_cost",
                    "prior pretraining step and encoder cost, compiled encoder",
                    ["bench/prior.py", *prior, "--json", "--compile", "--num-envs", "8192", *dev],
                    parse_prior,
                )
            )
        return out
    if preset == "train":
        work = Path(a.work)
        base = (
            [
                "--preset",
                "cpu",
                "--num-envs",
                "2",
                "--iterations",
                "2",
                "--eval-envs",
                "2",
                "--save-every",
                "1",
            ]
            if tiny
            else ["--eval-envs", "256", "--save-every", "5"]
        )
        ppo = [] if tiny else ["--iterations", "86", "--max-minutes", "3"]
        dex = [] if tiny else ["--iterations", "30", "--max-minutes", "8", "--encode-every", "4"]
        return [
            Step(
                "ppo_leap_cap",
                "train",
                "PPO on LEAP + Unscrew Cap",
                [
                    "train/run.py",
                    "--task",
                    "cap",
                    "--hand",
                    "leap",
                    "--method",
                    "ppo",
                    *base,
                    *ppo,
                    "--out",
                    str(work / "ppo_leap_cap"),
                    *dev,
                    *sim,
                ],
                parse_train,
            ),
            Step(
                "dexmani_leap_cap",
                "train",
                "DexMani on LEAP + Unscrew Cap",
                [
                    "train/run.py",
                    "--task",
                    "cap",
                    "--hand",
                    "leap",
                    "--method",
                    "dexmani",
                    *base,
                    *dex,
                    "--out",
                    str(work / "dexmani_leap_cap"),
                    *dev,
                    *sim,
                ],
                parse_train,
            ),
        ]
    if preset == "signal":
        size = ["--groups", "2", "--rounds", "1", "--warmup", "4"] if tiny else ["--groups", str(a.states)]
        size += [] if tiny else ["--rounds", str(a.rounds), "--gap", str(a.gap)]
        size += ["--max-minutes", str(a.probe_minutes)] if a.probe_minutes else []
        probe = ["bench/guidance_signal.py", *size, "--json", "{folder}/signal.json", *dev]
        probe += ["--states-out", "{folder}/states.npz"]
        probe += ["--tactile-model", a.tactile_model] + (["--prior", a.prior] if a.prior else [])
        proto = ["--protocol", a.protocol] if a.protocol else []
        rand = ["--random", "--action-std", str(a.action_std)]

        def signal_step(name: str, topic: str, source: list[str]) -> Step:
            files = {"signal.json": "the probe's figures (mean, sem, n)",
                     "states.npz": "the used states (bench/signal_ceiling.py reads them)"}  # fmt: skip
            return Step(name, "guidance_signal", topic, [*probe, *source], parse_signal, files=files)

        out = [signal_step("checkpoint", f"the guidance's signal on the states of {a.checkpoint}",
                           ["--checkpoint", a.checkpoint])] if a.checkpoint else []  # fmt: skip
        out += [
            signal_step(
                f"random_{t}",
                f"the guidance's signal on LEAP + {t}, states from random actions",
                [*rand, "--task", t, "--hand", "leap", *proto],
            )  # fmt: skip
            for t in (("cap",) if tiny else task_names())
        ]
        return out
    raise ValueError(f"preset: expected one of {PRESETS} or all, got {preset!r}")


# ----------------------------------------------------------------------------------------------- run
def run_step(step: Step, folder: Path, a, env: dict, timeout: float | None) -> bool:
    """Run ``step`` into ``folder``; True when its result.json was written."""
    folder.mkdir(parents=True, exist_ok=True)
    argv = [x.replace("{folder}", str(folder)) for x in step.argv]
    step.argv = argv
    try:  # the recorded command names the step folder as it sits in this checkout
        shown = [x.replace(str(folder), str(folder.resolve().relative_to(ROOT))) for x in argv]
    except ValueError:
        shown = argv
    if step.kind == "train" and (Path(argv[argv.index("--out") + 1]) / "checkpoint.pt").exists():
        argv = [*argv, "--resume"]  # an interrupted training continues from its last chunk
    for stale in ("rows.json",):  # what an interrupted attempt left behind is not this attempt's output
        (folder / stale).unlink(missing_ok=True)
    cmd = ["python", *shown]
    print(f"[suite] {folder.name}: {' '.join(cmd)}", flush=True)
    t0 = time.perf_counter()
    log = []
    with subprocess.Popen(
        [sys.executable, *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    ) as proc:
        # a step that hangs without printing is killed too (the watchdog does not wait for a line)
        watchdog = threading.Timer(timeout, proc.kill) if timeout else None
        if watchdog:
            watchdog.start()
        try:
            for line in proc.stdout:
                if NOISE.match(line):
                    continue
                log.append(line)
                if a.verbose or line.startswith(("|", "device", "  ")):
                    print(f"  {line}", end="", flush=True)
        finally:
            proc.wait()
            if watchdog:
                watchdog.cancel()
    if timeout and time.perf_counter() - t0 >= timeout:
        log.append(f"[suite] killed after {timeout:.0f} s (--step-timeout)\n")
    text = "".join(log)
    seconds = time.perf_counter() - t0
    keep = (
        text
        if len(text) <= LOG_LIMIT
        else f"[suite] first {len(text) - LOG_LIMIT} bytes cut\n" + text[-LOG_LIMIT:]
    )
    (folder / "log.txt").write_text(keep)
    if proc.returncode != 0:
        print(
            f"[suite] {folder.name}: exit {proc.returncode} after {seconds:.0f} s; see {folder}/log.txt",
            flush=True,
        )
        return False
    try:
        figures = step.parse(step, text, folder, a)
    except Exception as e:  # a step whose output cannot be read is a failed step, not a crashed suite
        print(f"[suite] {folder.name}: unreadable output ({type(e).__name__}: {e}); see {folder}/log.txt")
        return False
    date, clock = R.now()
    result = {
        "schema": R.SCHEMA,
        "kind": step.kind,
        "topic": step.topic,
        "date": date,
        "time": clock,
        "commit": env["commit"],
        "device": env["device"],
        "versions": env["versions"],
        "command": [" ".join(cmd)],
        "settings": {"sim": list(a.sim)} if a.sim else {},
        "figures": figures,
        "notes": f"bench/suite.py step; {seconds:.0f} s wall including the process start and kernel loads"
        + ("; --tiny (smoke-test sizes)" if a.tiny else ""),
        "files": {"log.txt": "the step's output (Warp module-load lines dropped)", **step.files},
    }
    result["files"] = {k: v for k, v in result["files"].items() if (folder / k).exists()}
    R.write(folder, result)
    print(
        f"[suite] {folder.name}: {len(figures)} rows in {seconds:.0f} s -> {folder}/result.json", flush=True
    )
    return True


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("preset", choices=(*PRESETS, "all"), help="which steps to run (all: every preset in turn)")
    p.add_argument("--out", default=None, help="run folder (default: results/<date>_<gpu>_<preset> here)")
    add_device(p)
    p.add_argument(
        "--tiny", action="store_true", help="smoke-test sizes (a few worlds and steps), e.g. on a CPU"
    )
    p.add_argument(
        "--sim", nargs="*", default=[], metavar="FIELD=VALUE", help="SimCfg overrides for every step"
    )
    p.add_argument("--force", action="store_true", help="rerun steps whose result.json exists")
    p.add_argument(
        "--only", nargs="*", default=None, metavar="STEP", help="run only these steps of the preset"
    )
    p.add_argument(
        "--work", default=None, help="training run folders (default: runs/suite/<out folder name>)"
    )
    p.add_argument(
        "--step-timeout", type=float, default=0, help="kill a step after this many seconds (0: never)"
    )
    p.add_argument(
        "--keep-traces", action="store_true", help="keep the profile step's Chrome trace (megabytes)"
    )
    p.add_argument("--verbose", action="store_true", help="print every line of the steps' output")
    sig = p.add_argument_group("signal preset")
    sig.add_argument("--checkpoint", default=None, help="also probe the states of this PPO checkpoint.pt")
    sig.add_argument("--prior", default=None, help="frozen dexmani prior (default: the shipped one)")
    sig.add_argument(
        "--tactile-model", default="proportional", choices=("proportional", "literal"), help="sensor model"
    )
    sig.add_argument("--protocol", default=None, help="task protocol of the random-action steps")
    sig.add_argument("--states", type=int, default=120,
                     help="states per round of each probe (groups of 9 replicas; --tiny: 2)")  # fmt: skip
    sig.add_argument("--action-std", type=float, default=0.8, help="std of the random actions")
    sig.add_argument("--rounds", type=int, default=12, help="rounds at most per probe (until 1000 states)")
    sig.add_argument("--gap", type=int, default=10, help="policy control steps between a probe's rounds")
    sig.add_argument("--probe-minutes", type=float, default=None, help="a probe starts no round after this")
    a = p.parse_args(argv)
    import torch

    a.device = a.device or ("cuda" if torch.cuda.is_available() else "cpu")
    if a.device.startswith("cuda") and not torch.cuda.is_available():
        p.error(f"--device {a.device}: torch sees no CUDA device (use --device cpu --tiny for a smoke run)")
    R.sim_resolved(a.sim)  # a bad --sim stops here, naming the field, before any step runs
    for opt in ("checkpoint", "prior"):
        if getattr(a, opt) and not Path(getattr(a, opt)).is_file():
            p.error(f"--{opt} {getattr(a, opt)}: no such file")
    env = {"device": R.device_info(a.device), "versions": R.versions(), "commit": R.git_commit(ROOT)}
    out = Path(a.out) if a.out else ROOT / "results" / f"{R.now()[0]}_{env['device']['gpu']}_{a.preset}"
    a.work = a.work or str(Path("runs") / "suite" / out.name)  # relative: the steps run in this checkout
    presets = PRESETS if a.preset == "all" else (a.preset,)
    steps = [
        (f"{pr}_{s.name}" if a.preset == "all" else s.name, s) for pr in presets for s in steps_of(pr, a)
    ]
    if a.only is not None:
        names = {n for n, _ in steps}
        bad = sorted(set(a.only) - names)
        if bad:
            p.error(f"--only {' '.join(bad)}: not a step of {a.preset} (steps: {', '.join(sorted(names))})")
        steps = [(n, s) for n, s in steps if n in a.only]
    print(f"[suite] {a.preset} on {env['device']['name']} ({a.device}), commit {env['commit']}, out {out}")
    from tqdm import tqdm

    failed = []
    for name, step in tqdm(steps, desc="suite", unit="step", disable=len(steps) < 2):
        folder = out / name
        if (folder / "result.json").exists() and not a.force:
            print(f"[suite] {name}: done before ({folder}/result.json), skipped (--force reruns)")
            continue
        if not run_step(step, folder, a, env, a.step_timeout or None):
            failed.append(name)
    if failed:
        print(f"[suite] failed: {', '.join(failed)}; rerun the same command to retry them")
        return 1
    print(f"[suite] done: {out}  (python bench/report_benchmarks.py regenerates docs/benchmarks.md)")
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

"""A training run folder becomes a measurement: ``results/<date>_<gpu>_<topic>/result.json`` (kind ``train``).

    python bench/train_result.py runs/ppo_cap_leap --out results/2026-12-17_cpu_train-ppo-cap-leap
    python bench/train_result.py runs/ppo_cap_leap --out DIR --device-name "NVIDIA H100 80GB HBM3"

Reads the run's ``checkpoint.pt`` (the arguments and build settings ``train/run.py`` recorded, and the
curve: env-steps, success rate and mean angle per chunk) and, where they exist, its ``eval.json`` (the quick
evaluation). Writes one row in the schema of ``bench/results.py``, with the ``train/run.py`` command that
reproduces the run (its arguments that differ from the defaults) and ``curve.csv`` beside it, so
``bench/report_benchmarks.py`` tabulates it with the runs ``bench/suite.py train`` records.

The date and time are those of the checkpoint's last save. The device is the one the run trained on
(``--device`` of the run; ``--device-name`` when the folder was copied from another machine); the commit is
the checkout this command runs in unless ``--commit`` is given.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path

import results as R

ROOT = Path(__file__).resolve().parents[1]


def run_defaults() -> dict:
    """``train/run.py``'s argument defaults (its ``parse_args([])``), to leave them out of a command."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_run_script", ROOT / "train" / "run.py")
    run = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = run  # (its dataclasses look the module up)
    spec.loader.exec_module(run)
    return vars(run.parse_args([]))


NOT_IN_COMMAND = ("resume", "overwrite")  # how the folder was (re)opened, not what was trained
ALWAYS_IN_COMMAND = ("task", "hand")  # a reader should not need run.py's defaults to see what trained


def command_of(args: dict, defaults: dict) -> str:
    """The ``python train/run.py ...`` line of the recorded ``args`` that differ from ``defaults``."""
    words = ["python", "train/run.py"]
    for key, value in args.items():
        if key in NOT_IN_COMMAND or (key not in ALWAYS_IN_COMMAND and value == defaults.get(key, object())):
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            words.append(flag)
        elif value is False:
            words.append("--no-" + key.replace("_", "-"))
        elif isinstance(value, list):
            words += [flag, *map(str, value)]
        elif value is not None:
            words += [flag, str(value)]
    return " ".join(words)


def load_run(run: Path) -> dict:
    """The ``infos`` train/run.py stores in ``run/checkpoint.pt`` (args, build, curve); an error if absent."""
    import torch

    ck = run / "checkpoint.pt"
    if not ck.is_file():
        raise SystemExit(f"{ck}: no checkpoint (is {run} a train/run.py folder?)")
    infos = torch.load(ck, map_location="cpu", weights_only=False).get("infos") or {}
    missing = [k for k in ("args", "build", "curve") if k not in infos]
    if missing:
        raise SystemExit(f"{ck}: infos lack {missing}; not written by train/run.py")
    return infos


def curve_csv(curve: list[dict]) -> str:
    keys = list(dict.fromkeys(k for row in curve for k in row))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    w.writerows(curve)
    return buf.getvalue()


def row_of(infos: dict, run: Path) -> dict:
    """The result row: method, task, hand, envs, protocol, the curve's last chunk, the quick evaluation."""
    build, curve = infos["build"], infos["curve"]
    if not curve:
        raise SystemExit(f"{run / 'checkpoint.pt'}: the curve is empty (no chunk finished)")
    last = curve[-1]
    sim = list(build.get("sim") or [])
    row = {
        "method": infos.get("method", build["method"]),
        "guidance": infos.get("guidance") if infos.get("method") in ("dexmani", "vta-e") else None,
        "task": build["task"],
        "hand": build["hand"],
        "num_envs": build["num_envs"] * int(infos.get("world_size", 1)),
        "preset": build.get("preset"),
        "protocol": build.get("protocol", "default"),
        "env": list(build.get("env") or []),
        "seed": build.get("seed"),
        "sim": sim,
        "sim_resolved": R.sim_resolved(sim),
        "iterations": last["iteration"],
        "env_steps": last["env_steps"],
        "success_rate": last["success_rate"],
        "mean_angle_rad": last["mean_angle"],
        "train_minutes": last.get("minutes"),
        "curve": curve,
    }
    for k in ("exploded", "row_overflow", "contact_overflow"):
        if k in last:
            row[k] = int(sum(c.get(k) or 0 for c in curve))
    if (run / "eval.json").exists():
        ev = json.loads((run / "eval.json").read_text())
        keep = ("success_rate", "episodes", "per_object")
        row["eval"] = {
            k: {
                **{f: v[f] for f in keep if f in v},
                "mean_angle_rad": v["mean_angle"],
                "policy": v.get("policy", "mean"),
            }
            for k, v in ev.items()
            if isinstance(v, dict) and "success_rate" in v
        }
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="train/run.py output folder (holds checkpoint.pt)")
    ap.add_argument("--out", type=Path, required=True, help="results/<date>_<gpu>_<topic>")
    ap.add_argument("--topic", help="one line: what the run was for (default: method, task, hand, steps)")
    ap.add_argument("--notes", default="", help="what a reader must know to use the figures")
    ap.add_argument("--device-name", help="the card the run trained on, when not this machine's")
    ap.add_argument("--commit", help="the commit the run trained at (default: this checkout's)")
    a = ap.parse_args(argv)

    infos = load_run(a.run)
    row = row_of(infos, a.run)
    if a.device_name:
        device = {"name": a.device_name, "gpu": R.gpu_slug(a.device_name), "count": 1}
    else:
        device = R.device_info(str(infos["build"].get("device") or "cpu"))
    from datetime import UTC, datetime

    ended = datetime.fromtimestamp((a.run / "checkpoint.pt").stat().st_mtime, UTC)  # the last chunk's save
    date, time = ended.strftime("%Y-%m-%d"), ended.strftime("%H:%M:%SZ")
    topic = a.topic or (
        f"{row['method'].upper()} on {row['hand']} + {row['task']}, {row['protocol']} protocol, "
        f"{row['num_envs']} envs, {row['env_steps'] / 1e6:.2f} M env-steps"
    )
    result = {
        "schema": R.SCHEMA,
        "kind": "train",
        "topic": topic,
        "date": date,
        "time": time,
        "commit": a.commit or R.git_commit(ROOT),
        "device": device,
        "versions": R.versions(),
        "command": [command_of(infos["args"], run_defaults())],
        "settings": {k: row[k] for k in ("preset", "env", "sim") if row[k]}
        | ({"protocol": row["protocol"]} if row["protocol"] != "default" else {}),
        "figures": [row],
        "files": {"curve.csv": "the run's curve (one row per chunk)"},
    }
    if a.notes:
        result["notes"] = a.notes
    a.out.mkdir(parents=True, exist_ok=True)
    from dexmani_warp.atomic import atomic_write_text

    atomic_write_text(a.out / "curve.csv", curve_csv(row["curve"]))
    path = R.write(a.out, result)
    print(f"[train_result] {path}: {topic}; success {row['success_rate']:.3f} at {row['env_steps']} steps")
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

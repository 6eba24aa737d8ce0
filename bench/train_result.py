"""A training run folder becomes a measurement: ``results/<date>_<gpu>_<topic>/result.json`` (kind ``train``).

    python bench/train_result.py runs/ppo_cap_leap --out results/2026-12-17_cpu_train-ppo-cap-leap
    python bench/train_result.py runs/ppo_cap_leap --out DIR --device-name "NVIDIA H100 80GB HBM3"
    python bench/train_result.py RUN --out DIR --device-name NAME --command "python train/run.py ..."

Reads the run's ``checkpoint.pt`` (the arguments and build settings ``train/run.py`` recorded, and the
curve: env-steps, success rate and mean angle per chunk) and, where they exist, its ``eval.json`` (the
evaluation's figures). A folder that came back from another machine without its checkpoint (a paper-preset PPO
checkpoint is ~40 MB) is read with ``--command``: the ``train/run.py`` command it was made with, planned by
``train/run.py`` itself (nothing is built) for the settings, and the folder's ``curve.json`` for the curve.
Writes one row in the schema of ``dexmani_warp/results.py``, with the ``train/run.py`` command that
reproduces the run (its arguments that differ from the defaults) and ``curve.csv`` / ``curve.json`` beside
it (as ``train/run.py`` writes them), so ``bench/report_benchmarks.py`` tabulates it with the runs
``bench/suite.py train`` records.

The date and time are those of the checkpoint's last save (of ``curve.json`` with ``--command``). The
device is the one the run trained on (``--device`` of the run; ``--device-name`` when the folder was copied
from another machine); the commit is the checkout this command runs in unless ``--commit`` is given.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dexmani_warp import results as R
from dexmani_warp.cli import add_out
from dexmani_warp.registry import guided_methods

ROOT = Path(__file__).resolve().parents[1]


def run_script():
    """The training command's module (``dexmani_warp.commands.train``): its argument defaults
    (``parse_args([])``), ``plan_run`` and ``write_curve``."""
    from dexmani_warp.commands import train

    return train


NOT_IN_COMMAND = ("resume", "overwrite")  # how the folder was (re)opened, not what was trained
ALWAYS_IN_COMMAND = ("task", "hand")  # a reader should not need run.py's defaults to see what trained


def command_of(args: dict, defaults: dict) -> str:
    """The ``python train/run.py ...`` line of the recorded ``args`` that differ from ``defaults``."""
    words = ["python", "train/run.py"]
    for key, value in args.items():
        if key in NOT_IN_COMMAND or (key not in ALWAYS_IN_COMMAND and value == defaults.get(key, object())):
            continue
        if value == [] and key not in defaults:  # an empty list of a flag the command no longer has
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


def infos_from_command(run: Path, command: str, run_py) -> dict:
    """The ``infos`` of a folder without its checkpoint: ``command`` (``python train/run.py ARGS``) planned by
    run.py (``plan_run``: method, prior, preset, protocol; nothing is built) and the folder's curve.json."""
    import shlex

    from dexmani_warp.dist_info import DistInfo

    words = shlex.split(command)
    at = next((i for i, w in enumerate(words) if w.endswith("run.py")), None)
    if at is None:
        raise SystemExit(f"--command: {command!r} is not a train/run.py command")
    argv = words[at + 1 :]
    try:
        plan = run_py.plan_run(run_py.parse_args(argv), DistInfo(), run_py.given_flags(argv))
    except SystemExit as err:
        raise SystemExit(f"--command: {err}") from None
    curve_path = run / "curve.json"
    if not curve_path.is_file():
        raise SystemExit(f"{curve_path}: no curve (is {run} a train/run.py folder?)")
    cfg = plan.cfg
    return {
        "curve": json.loads(curve_path.read_text()),
        "args": vars(plan.args),
        "method": cfg.method,
        "guidance": cfg.guidance,
        "world_size": 1,
        "build": cfg.to_dict(),
    }


def sim_of(build: dict) -> dict:
    """The complete SimCfg (a dict) the run's env used: the protocol's recorded ``sim.*`` entries and the
    run's --env entries applied (rl/build.py ``BuildCfg.env_overrides``)."""
    import dataclasses

    from dexmani_warp.tasks.cfg import SimCfg

    from dexmani_warp.rl.build import BuildCfg

    sim = BuildCfg.from_dict(build).env_overrides().get("sim") or SimCfg()
    return dataclasses.asdict(sim)


def row_of(infos: dict, run: Path) -> dict:
    """The result row: method, task, hand, envs, protocol, the curve's last chunk, the quick evaluation."""
    build, curve = infos["build"], infos["curve"]
    if not curve:
        raise SystemExit(f"{run / 'checkpoint.pt'}: the curve is empty (no chunk finished)")
    from dexmani_warp.rl.build import BuildCfg

    env = BuildCfg.from_dict(build).env  # the --env entries (physics recorded apart joins them as sim.*)
    row = {
        "method": infos.get("method", build["method"]),
        "guidance": infos.get("guidance") if infos.get("method") in guided_methods() else None,
        "task": build["task"],
        "hand": build["hand"],
        "num_envs": build["num_envs"] * int(infos.get("world_size", 1)),
        "preset": build.get("preset"),
        "protocol": build.get("protocol", "default"),
        "env": env,
        "seed": build.get("seed"),
        "sim": [e[len("sim.") :] for e in env if e.startswith("sim.")],  # SimCfg FIELD=VALUE, as other rows
        "sim_resolved": sim_of(build),
        # the protocol's entries as the run recorded them (its env is built from these)
        "protocol_settings": build.get("protocol_settings"),
        **R.train_figures(curve),
    }
    if (run / "eval.json").exists():
        row["eval"] = R.eval_figures(json.loads((run / "eval.json").read_text()))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="train/run.py output folder (holds checkpoint.pt)")
    add_out(ap, "results/<date>_<gpu>_<topic>", required=True, type=Path)
    ap.add_argument("--topic", help="one line: what the run was for (default: method, task, hand, steps)")
    ap.add_argument("--notes", default="", help="what a reader must know to use the figures")
    ap.add_argument("--device-name", help="the card the run trained on, when not this machine's")
    ap.add_argument("--commit", help="the commit the run trained at (default: this checkout's)")
    ap.add_argument(
        "--command", help="the run's train/run.py command, for a folder without its checkpoint.pt"
    )
    a = ap.parse_args(argv)

    run_py = run_script()
    infos = infos_from_command(a.run, a.command, run_py) if a.command else load_run(a.run)
    row = row_of(infos, a.run)
    if a.device_name:
        device = {"name": a.device_name, "gpu": R.gpu_slug(a.device_name), "count": 1}
    else:
        device = R.device_info(str(infos["build"].get("device") or "cpu"))
    from datetime import UTC, datetime

    saved = a.run / ("curve.json" if a.command else "checkpoint.pt")
    ended = datetime.fromtimestamp(saved.stat().st_mtime, UTC)  # the last chunk's save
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
        "command": [command_of(infos["args"], vars(run_py.parse_args([])))],
        "settings": {k: row[k] for k in ("preset", "env") if row[k]}
        | ({"protocol": row["protocol"]} if row["protocol"] != "default" else {}),
        "figures": [row],
        "files": {"curve.csv": "the run's curve (one row per chunk)", "curve.json": "the same as JSON"},
    }
    if a.notes:
        result["notes"] = a.notes
    a.out.mkdir(parents=True, exist_ok=True)
    run_py.write_curve(str(a.out), row["curve"])
    path = R.write(a.out, result)
    print(f"[train_result] {path}: {topic}; success {row['success_rate']:.3f} at {row['env_steps']} steps")
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

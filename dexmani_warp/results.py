"""The measurement record: one ``result.json`` per measurement, in one schema, under ``results/``.

A measurement folder is ``results/<date>_<gpu>_<topic>/`` (``bench/suite.py`` writes one per step of a run
inside the run's folder) holding ``result.json`` and, where they are small, the raw logs it was read from.
``result.json`` fields:

    schema    "dexmani_warp.result/1"
    kind      what was measured, one of KINDS (decides how bench/report_benchmarks.py tabulates it)
    topic     one line: what the measurement was for
    date      YYYY-MM-DD (UTC) of the run
    time      HH:MM:SSZ (UTC) of the run, optional: orders measurements of one day
    commit    git commit of the tree that ran, or null when the tree was not a git checkout
    device    {"name": "NVIDIA H100 80GB HBM3", "gpu": "h100", ...}: the card (or "CPU", "cpu")
    versions  {"python", "torch", "warp", "newton", "mujoco_warp", "rsl_rl", "cuda"}: those known
    command   [str]: the commands that produced the figures, as run from the repository root
    settings  {...}: what differed from the defaults of that commit (e.g. {"sim": ["njmax=200"]})
    figures   [dict]: the rows; kind-specific keys (hand, task, num_envs, sim, sim_resolved, ...) + figures
    notes     str: what a reader must know to use the figures (optional)
    files     {name: what it is}: the raw files kept beside result.json (optional)

``sim_resolved`` in a row is the complete ``SimCfg`` the row ran with (``dataclasses.asdict``), so a row can
be compared with today's defaults however the defaults have changed since.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import re
import subprocess
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

SCHEMA = "dexmani_warp.result/1"
KINDS = {
    "sim_throughput": "simulation throughput (bench/sim_throughput.py)",
    "dt_check": "physics accuracy against a finer dt (bench/dt_accuracy.py)",
    "sim_profile": "where a control step goes (bench/sim_profile.py, bench/trace_summary.py)",
    "contact_peaks": "contacts and constraint rows per world (bench/contact_peaks.py)",
    "guidance": "guidance, vision and iteration time (bench/guidance.py)",
    "guidance_signal": "does the guidance's pick turn the object (bench/guidance_signal.py)",
    "signal_ceiling": "how much of the turn robot-trained energies predict (bench/signal_ceiling.py)",
    "kernels": "manipulability kernels (bench/manipulability_kernels.py)",
    "prior_cost": "prior pretraining and encoding cost (bench/prior.py)",
    "prior_pretrain": "prior pretraining runs (train/pretrain.py)",
    "train": "training runs (train/run.py)",
    "human_data": "synthetic human dataset (python -m dexmani_warp.human.synth)",
    "gpu_tests": "CUDA tests (pytest)",
}
REQUIRED = {
    "schema": str,
    "kind": str,
    "topic": str,
    "date": str,
    "device": dict,
    "versions": dict,
    "command": list,
    "settings": dict,
    "figures": list,
}
PACKAGES = {
    "torch": "torch",
    "warp": "warp-lang",
    "newton": "newton",
    "mujoco_warp": "mujoco-warp",
    "rsl_rl": "rsl-rl-lib",
    "dexmani_warp": "dexmani_warp",
}


class ResultError(ValueError):
    """A result.json that does not follow the schema (the message names the file and the field)."""


def validate(result: dict, where: str = "result.json") -> dict:
    """``result`` itself when it follows the schema; else ``ResultError`` naming ``where`` and the field."""
    if not isinstance(result, dict):
        raise ResultError(f"{where}: expected a JSON object, got {type(result).__name__}")
    for key, kind in REQUIRED.items():
        if key not in result:
            raise ResultError(f"{where}: missing field {key!r}")
        if not isinstance(result[key], kind):
            raise ResultError(f"{where}: field {key!r} must be a {kind.__name__}, got {result[key]!r:.60}")
    if result["schema"] != SCHEMA:
        raise ResultError(f"{where}: field 'schema' is {result['schema']!r}, expected {SCHEMA!r}")
    if result["kind"] not in KINDS:
        raise ResultError(f"{where}: field 'kind' is {result['kind']!r}, expected one of {sorted(KINDS)}")
    if not re.fullmatch(r"\d{4}-\d{2}-\d{2}", result["date"]):
        raise ResultError(f"{where}: field 'date' is {result['date']!r}, expected YYYY-MM-DD")
    for key in ("name", "gpu"):
        if not isinstance(result["device"].get(key), str):
            raise ResultError(f"{where}: field 'device.{key}' must be a string")
    if not all(isinstance(c, str) for c in result["command"]):
        raise ResultError(f"{where}: field 'command' must be a list of strings")
    for i, row in enumerate(result["figures"]):
        if not isinstance(row, dict):
            raise ResultError(f"{where}: figures[{i}] must be an object, got {row!r:.60}")
    if "time" in result and not re.fullmatch(r"\d{2}:\d{2}:\d{2}Z", str(result["time"])):
        raise ResultError(f"{where}: field 'time' is {result['time']!r}, expected HH:MM:SSZ (UTC)")
    if "commit" in result and result["commit"] is not None and not isinstance(result["commit"], str):
        raise ResultError(f"{where}: field 'commit' must be a string or null")
    return result


def load(path: str | os.PathLike) -> dict:
    """One result.json, validated."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ResultError(f"{path}: not valid JSON ({e.msg}, line {e.lineno})") from None
    return validate(data, str(path))


def load_all(root: str | os.PathLike) -> list[tuple[Path, dict]]:
    """Every ``result.json`` under ``root`` (any depth), sorted by date then folder: [(folder, result)]."""
    root = Path(root)
    if not root.is_dir():
        raise ResultError(f"{root}: no such results folder")
    found = [(p.parent, load(p)) for p in root.rglob("result.json")]
    return sorted(found, key=lambda fr: (fr[1]["date"], str(fr[0])))


def finite(obj):
    """``obj`` with every NaN / inf float replaced by None (JSON has no NaN; a missing figure is null)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def write(folder: str | os.PathLike, result: dict) -> Path:
    """Validate ``result`` and write ``folder/result.json`` atomically (temp file + os.replace)."""
    from dexmani_warp.atomic import atomic_write_text

    path = Path(folder) / "result.json"
    result = finite(result)
    validate(result, str(path))
    atomic_write_text(path, json.dumps(result, indent=1, sort_keys=False) + "\n")
    return path


def train_figures(curve: list[dict]) -> dict:
    """The figures of a ``train/run.py`` curve (rows per chunk): its last chunk, overflow sums and peaks."""
    last = curve[-1]
    row = {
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
    for k in ("rows_peak", "contacts_peak"):
        if k in last:
            row[k] = max(c.get(k) or 0 for c in curve)
    return row


def eval_figures(ev: dict) -> dict:
    """The splits of a run's ``eval.json``: success rate, mean angle [rad], episodes, policy, per object."""
    keep = ("success_rate", "episodes", "per_object")
    return {
        k: {
            **{f: v[f] for f in keep if f in v},
            "mean_angle_rad": v["mean_angle"],
            "policy": v.get("policy", "mean"),
        }
        for k, v in ev.items()
        if isinstance(v, dict) and "success_rate" in v
    }


def gpu_slug(name: str) -> str:
    """A short lower-case card name for folder names: "NVIDIA H100 80GB HBM3" -> "h100", "CPU" -> "cpu"."""
    low = name.lower()
    if "cpu" in low or not low.strip():
        return "cpu"
    m = re.search(r"\b([a-z]{1,4}\d{2,4}[a-z]?)\b", low.replace("geforce", "").replace("rtx ", "rtx"))
    return m.group(1) if m else re.sub(r"[^a-z0-9]+", "-", low).strip("-")[:24]


def device_info(device: str) -> dict:
    """{"name", "gpu", "count", "driver"} of a torch device string ("cuda", "cuda:1", "cpu")."""
    import torch

    if device.startswith("cuda") and torch.cuda.is_available():
        name = torch.cuda.get_device_name(device)
        info = {"name": name, "gpu": gpu_slug(name), "count": torch.cuda.device_count()}
        try:
            out = subprocess.run(
                ["nvidia-smi", "--query-gpu=driver_version", "--format=csv,noheader"],
                capture_output=True,
                text=True,
                timeout=20,
            )
            if out.returncode == 0 and out.stdout.strip():
                info["driver"] = out.stdout.splitlines()[0].strip()
        except (OSError, subprocess.TimeoutExpired):
            pass
        return info
    return {"name": f"CPU ({platform.processor() or platform.machine()})", "gpu": "cpu", "count": 1}


def versions() -> dict:
    """Python, CUDA (torch's build) and the installed versions of the packages that decide the figures."""
    out = {"python": platform.python_version()}
    for key, dist in PACKAGES.items():
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        import torch

        if torch.version.cuda:
            out["cuda"] = torch.version.cuda
    except ImportError:
        pass
    return out


def git_commit(cwd: str | os.PathLike | None = None) -> str | None:
    """Short commit of the checkout at ``cwd`` (``+dirty``: uncommitted changes); None outside git."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=20
        )
        if head.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=20,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.TimeoutExpired):
        return None


def now() -> tuple[str, str]:
    """(date, time) in UTC: ("2026-12-14", "07:09:16Z")."""
    t = datetime.now(UTC)
    return t.strftime("%Y-%m-%d"), t.strftime("%H:%M:%SZ")


def sim_resolved(overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """The complete ``SimCfg`` (as a dict) that ``overrides`` (FIELD=VALUE: ``--env sim.*`` entries without
    their prefix) give on this code."""
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    return dataclasses.asdict(sim_cfg_from_strings(list(overrides)))


def sim_defaults() -> dict:
    """Today's ``SimCfg()`` as a dict."""
    return sim_resolved(())


def fmt_value(key: str, value) -> str:
    """A SimCfg value as ``--env sim.FIELD=VALUE`` takes it: ``dt=1/240``, ``box_hulls=false``,
    ``contact_gap=1e-05``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if key == "dt" and value > 0 and abs(1 / value - round(1 / value)) < 1e-6:
        return f"1/{round(1 / value)}"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def sim_diff(resolved: dict, defaults: dict) -> list[str]:
    """``field=value`` for every field of ``resolved`` that differs from ``defaults`` (SimCfg order)."""
    out = []
    for key, value in resolved.items():
        if key not in defaults:
            out.append(f"{key}={fmt_value(key, value)}")
            continue
        base = defaults[key]
        same = (
            abs(value - base) <= 1e-12 * max(1.0, abs(base))
            if isinstance(value, float) and isinstance(base, (int, float)) and not isinstance(base, bool)
            else value == base
        )
        if not same:
            out.append(f"{key}={fmt_value(key, value)}")
    return out

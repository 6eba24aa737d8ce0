"""A benchmark's figures as a ``result.json`` of the measurement record (schema: ``dexmani_warp.results``)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from dexmani_warp import results as R

ROOT = Path(__file__).resolve().parents[2]  # the checkout the package is installed (editable) from


def command_line(script: str, argv: list[str] | None) -> str:
    """``python <script> <args>`` as run from the repository root (``argv``: the script's arguments; None:
    this process's own)."""
    args = sys.argv[1:] if argv is None else list(argv)
    return " ".join(["python", script, *args])


def result_of(kind: str, topic: str, figures: list[dict], device: str, command: list[str],
              settings: dict | None = None, notes: str = "", files: dict | None = None) -> dict:  # fmt: skip
    """A complete, validated result dict for ``figures`` measured on ``device`` (torch device string)."""
    date, clock = R.now()
    result = {
        "schema": R.SCHEMA,
        "kind": kind,
        "topic": topic,
        "date": date,
        "time": clock,
        "commit": R.git_commit(ROOT),
        "device": R.device_info(device),
        "versions": R.versions(),
        "command": list(command),
        "settings": dict(settings or {}),
        "figures": R.finite(figures),
    }
    if notes:
        result["notes"] = notes
    if files:
        result["files"] = dict(files)
    return R.validate(result)


def write_result(folder: str | os.PathLike, *args, **kw) -> Path:
    """``result_of(*args, **kw)`` written atomically to ``folder/result.json``; its path."""
    return R.write(folder, result_of(*args, **kw))

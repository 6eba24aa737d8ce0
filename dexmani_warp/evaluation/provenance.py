"""Where an evaluation's numbers come from: the git commit, device, library versions and command line."""

from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import platform
import subprocess
from pathlib import Path

import torch

#: git runs here: the checkout the package is imported from (an installed copy has none: commit None)
HERE = Path(__file__).resolve().parent

LIBRARIES = ("torch", "warp-lang", "newton", "mujoco-warp", "rsl-rl-lib", "numpy", "monalysa", "dexmani_warp")


def file_sha256(path: str) -> str | None:
    """The SHA-256 hex digest of the file at ``path`` (None when it cannot be read)."""
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def _git(*args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(HERE), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def provenance(device: str, command: list[str] | None = None) -> dict:
    """Git commit (and whether tracked files differ from it), device, library versions, time of the run and
    ``command``, the command line of a CLI run (None when called from Python)."""
    versions = {}
    for lib in LIBRARIES:
        try:
            versions[lib] = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            versions[lib] = None
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    name = (
        torch.cuda.get_device_name(torch.device(device))
        if device.startswith("cuda")
        else platform.processor()
    )
    return {
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": None if dirty is None else bool(dirty),
        "device": device,
        "device_name": name or platform.machine(),
        "python": platform.python_version(),
        "versions": versions,
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": command,
    }

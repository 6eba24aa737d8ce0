"""Import the project's scripts (``bench/*.py``, ``docs/*.py``) in tests.

The scripts are not a package: each is run as ``python bench/suite.py``. (What the commands of ``train/``
and ``bench/`` do is in ``dexmani_warp.commands`` and ``dexmani_warp.benchmarks``: tests import those.) A
test that runs a script's own ``main`` imports it by path, under a name of its own, registered in
``sys.modules`` (dataclasses look their module up by name). Each call returns a fresh module, so one test's
changes to module state do not leak into another's.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: str | Path, name: str | None = None) -> ModuleType:
    """Load the script at ``path`` (absolute, or relative to the repository root) as a new module.

    ``name`` defaults to ``script_<folder>_<stem>``, e.g. ``script_bench_suite`` for ``bench/suite.py``.
    """
    path = Path(path)
    if not path.is_absolute():
        path = ROOT / path
    if not path.is_file():
        raise FileNotFoundError(f"no script at {path}")
    name = name or f"script_{path.parent.name}_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod

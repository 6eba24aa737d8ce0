"""The package layout: kernels/ and tasks/ install inside dexmani_warp, and every package is listed."""

import importlib
import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _listed_packages() -> set[str]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return set(cfg["tool"]["setuptools"]["packages"])


def test_remapped_packages_import_inside_dexmani_warp():
    kernels = importlib.import_module("dexmani_warp.kernels")
    tasks = importlib.import_module("dexmani_warp.tasks")
    assert pathlib.Path(kernels.__file__).parent == ROOT / "kernels"
    assert pathlib.Path(tasks.__file__).parent == ROOT / "tasks"


DATA_FOLDERS = {"dexmani_warp.hands.urdf", "dexmani_warp.prior.pretrained"}  # package data, no __init__.py


def test_every_package_folder_is_listed_in_pyproject():
    found = {"dexmani_warp.kernels", "dexmani_warp.tasks", *DATA_FOLDERS}
    for init in (ROOT / "dexmani_warp").rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT)
        found.add(".".join(rel.parts))
    for sub in ("kernels", "tasks"):
        for init in (ROOT / sub).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / sub)
            if rel.parts:
                found.add(".".join(("dexmani_warp", sub, *rel.parts)))
    assert found == _listed_packages(), f"pyproject packages differ: {found ^ _listed_packages()}"

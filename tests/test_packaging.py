"""The package layout: kernels/ and tasks/ install inside dexmani_warp, every package and every folder of
package data is listed, and the package data globs match files."""

import importlib
import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
CFG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _folder(package: str) -> pathlib.Path:
    """The source folder of a listed package (package-dir maps kernels/ and tasks/)."""
    parts = package.split(".")
    for n in range(len(parts), 0, -1):
        mapped = CFG["package-dir"].get(".".join(parts[:n]))
        if mapped is not None:
            return ROOT.joinpath(mapped, *parts[n:])
    raise AssertionError(f"pyproject.toml: package {package!r} has no package-dir entry")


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
    # folders that hold package data but no code are listed too (setuptools warns about unlisted ones)
    found |= set(CFG["package-data"])
    listed = set(CFG["packages"])
    assert found == listed, f"pyproject packages differ: {found ^ listed}"


def test_package_data_globs_match_files_and_every_data_folder_is_covered():
    for package, globs in CFG["package-data"].items():
        folder = _folder(package)
        for glob in globs:
            assert list(folder.glob(glob)), f"pyproject.toml: {package} {glob!r} matches no file in {folder}"
    for package in CFG["packages"]:
        folder = _folder(package)
        assert folder.is_dir(), f"pyproject.toml: package {package!r} has no folder {folder}"
        data = [p for p in folder.iterdir() if p.is_file() and p.suffix in (".urdf", ".pt", ".json", ".usda")]
        if data:
            assert package in CFG["package-data"], f"{folder} holds {data[0].name} but no package-data entry"


def test_console_commands_point_at_the_commands_main():
    """Every ``[project.scripts]`` entry names a callable; each train/ script's command is installed."""
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    for name, target in scripts.items():
        module, _, attr = target.partition(":")
        assert callable(getattr(importlib.import_module(module), attr)), f"{name} = {target}"
    commands = {t.partition(":")[0] for t in scripts.values()}
    for script in sorted((ROOT / "train").glob("*.py")):
        command = "train" if script.stem == "run" else script.stem
        assert f"dexmani_warp.commands.{command}" in commands, f"{script.name}: no console command"

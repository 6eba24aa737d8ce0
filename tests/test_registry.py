"""dexmani_warp/registry.py: tasks and methods are registered once, and every command reads the registry.

A task registered at run time (a new name over an existing env class) shows up in train/run.py's choices,
train/experiments.py's grids and budgets and train/report.py's labels; the source tree holds no other list of
the tasks, the methods, the guided methods or the hands.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import pathlib
import subprocess
import sys

import pytest

from dexmani_warp import registry
from dexmani_warp.hands.registry import BUILTIN, TRANSFER_HANDS
from dexmani_warp.registry import (
    MethodSpec,
    TaskSpec,
    guided_methods,
    method_names,
    method_spec,
    object_keys,
    task_names,
    task_spec,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCES = ("dexmani_warp", "kernels", "tasks", "train", "bench")


def _choices(parser, flag: str):
    return next(a for a in parser._actions if flag in a.option_strings).choices


# ---- the built-in entries --------------------------------------------------------------------------------
def test_builtin_tasks_and_methods():
    assert task_names() == ("cap", "rotate", "faucet")
    assert [task_spec(t).label for t in task_names()] == ["Unscrew Cap", "Rotate Object", "Turn Faucet"]
    assert object_keys() == task_names()
    assert method_names() == ("ppo", "vt", "vtm", "vta", "vta-e", "dexmani")
    assert guided_methods() == ("vta-e", "dexmani")
    assert method_names(table="table2") == ("ppo", "vtm", "vta-e", "dexmani")
    assert task_names(table="table3") == ("cap", "faucet")
    assert [BUILTIN[h].label for h in TRANSFER_HANDS] == ["Shadow Hand", "Allegro Hand", "XHand"]


def test_unknown_names_list_the_choices():
    with pytest.raises(ValueError, match=r"task 'nope': expected one of cap, rotate, faucet"):
        task_spec("nope")
    with pytest.raises(ValueError, match=r"method 'nope': expected one of ppo, vt, .*, dexmani"):
        method_spec("nope")
    with pytest.raises(ValueError, match="already registered"):
        registry.register_task(task_spec("cap"))
    with pytest.raises(ValueError, match="tables"):
        MethodSpec("m", "M", prior="vt", tables=("table9",))
    with pytest.raises(ValueError, match="give a prior"):
        MethodSpec("m", "M", prior=None, guided=True)


def test_task_entries_resolve():
    """Each task's env class, default config and reward config import, and agree with each other."""
    from dexmani_warp.tasks import DexRotationEnv, task_cfg

    for t in task_names():
        spec = task_spec(t)
        assert issubclass(registry.load(spec.env), DexRotationEnv)
        cfg = task_cfg(t)
        assert cfg.task == t and isinstance(cfg.reward, registry.load(spec.reward))


def test_methods_name_prior_variants_that_exist():
    from dexmani_warp.prior.config import VARIANTS, make_config

    for m in registry.methods():
        if m.prior is not None:
            assert m.prior in VARIANTS
            # a guided method scores candidates with the prior's energy; a human-pose method's prior learns it
            assert make_config("default", m.prior).has_energy == m.guided
            assert make_config("default", m.prior).uses_action == (m.manip == "human")


def test_the_registry_imports_nothing_heavy():
    code = "import sys, dexmani_warp.registry; print(sorted({m.split('.')[0] for m in sys.modules}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert not {"torch", "warp", "newton"} & set(eval(out))


# ---- a task and a method added at run time ---------------------------------------------------------------
@pytest.fixture
def toy():
    """A task 'toy' (Unscrew Cap's env and objects under a new name, in Table 1) and a guided method 'toy-m';
    both removed afterwards."""
    task = registry.register_task(
        TaskSpec(
            "toy",
            "Toy Task",
            "dexmani_warp.tasks.unscrew_cap:UnscrewCapEnv",
            "dexmani_warp.tasks.unscrew_cap:default_cfg",
            "dexmani_warp.tasks.cfg:CapRewardCfg",
            objects="cap",
            budget=1_000,
            tables=("table1",),
        )
    )
    method = registry.register_method(
        MethodSpec("toy-m", "Toy Method", prior="dexmani", guided=True, manip="m_t", tables=("table1",))
    )
    yield task, method
    registry.unregister_task("toy")
    registry.unregister_method("toy-m")


def _fresh(name: str):
    """A new copy of the module ``name``, outside ``sys.modules``: its tables are read from the registries
    now (with the toy entries), and the imported module keeps its own."""
    spec = importlib.util.find_spec(name)
    mod = importlib.util.module_from_spec(spec)
    imported = sys.modules.get(name)
    sys.modules[name] = mod  # while it runs: its dataclasses look their module up by name
    try:
        spec.loader.exec_module(mod)
    finally:
        if imported is None:
            del sys.modules[name]
        else:
            sys.modules[name] = imported
    return mod


def test_a_registered_task_reaches_every_command(toy):
    from dexmani_warp.tasks import task_cfg

    cfg = task_cfg("toy")
    assert cfg.task == "toy" and cfg.episode_length == 500  # Unscrew Cap's settings under the new name

    from dexmani_warp.commands import train as run  # its parser reads the registries when built

    p = run._parser()
    assert "toy" in _choices(p, "--task") and "toy-m" in _choices(p, "--method")
    args = run.parse_args(["--task", "toy", "--method", "toy-m", "--guidance", "zero", "--prior", __file__])
    assert run.resolve_method(args) == ("toy-m", "zero", __file__)  # guided: --guidance is accepted
    assert run.run_tag("toy-m", "zero") == "toy-m-zero"

    exp = _fresh("dexmani_warp.commands.experiments")
    runs = exp.grid_runs("table1", 1)
    assert {(r.task, r.method, r.guidance) for r in runs} >= {
        ("toy", "ppo", None),
        ("cap", "toy-m", "energy"),
    }
    assert exp.budgets()["toy"] == 1_000

    rep = _fresh("dexmani_warp.commands.report_runs")
    assert rep.TASK_NAMES["toy"] == "Toy Task"
    assert rep.METHOD_NAMES[("toy-m", "energy")] == "Toy Method"
    assert ("toy-m", "energy") in rep.T1_ROWS


def test_unregistered_after_the_fixture():
    assert "toy" not in task_names() and "toy-m" not in method_names()


def test_task_spec_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        task_spec("cap").budget = 1


# ---- no other copy of the lists --------------------------------------------------------------------------
# literal tuples / lists / sets of strings that retype a registry: any that holds all of one of these
COPIES = {
    "the tasks": {"cap", "rotate", "faucet"},
    "the guided methods": {"dexmani", "vta-e"},
    "the hands": {"allegro", "shadow", "xhand"},
}
# files that may hold such a literal, and why
ALLOWED = {
    "dexmani_warp/registry.py": "the registry itself",
    "dexmani_warp/hands/registry.py": "the hand registry itself",
    # pretraining's own table: the prior variants and their loss weights (checked against the methods above)
    "dexmani_warp/prior/config.py": "prior variants",
}


def _literal_copies(path: pathlib.Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            words = {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
            found += [f"{path}:{node.lineno}: {what}" for what, s in COPIES.items() if s <= words]
    return found


def test_the_checker_finds_a_copy(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('TASKS = ("cap", "rotate", "faucet")\nif m in ["dexmani", "vta-e"]:\n    pass\n')
    assert [c.split(": ")[-1] for c in _literal_copies(f)] == ["the tasks", "the guided methods"]


def test_no_hard_coded_copy_outside_the_registries():
    # (a link inside the tree, such as dexmani_warp/tasks -> ../tasks, would list a file twice)
    files = [f for d in SOURCES for f in sorted((ROOT / d).rglob("*.py")) if f.resolve() == f]
    rel = {f: f.relative_to(ROOT).as_posix() for f in files}
    copies = [c for f in files if rel[f] not in ALLOWED for c in _literal_copies(f)]
    assert not copies, "read dexmani_warp.registry / dexmani_warp.hands.registry instead:\n" + "\n".join(
        copies
    )

"""The registries of tasks and methods: one entry per task and per method, read by every loop over them.

A task is a :class:`TaskSpec` (name, report label, env class, default config, reward config, object
catalogue, experiment budget); a method is a :class:`MethodSpec` (name, report label, prior variant, whether
it takes a guidance bias, its manipulation input). CLI ``choices=``, the experiment grids, the benchmark
loops, the report's labels and the config checks read these registries; nothing else lists the names.
Hands have their own registry, ``dexmani_warp.hands.registry.BUILTIN``.

This module sits in the package core and imports nothing heavy (no torch, Warp or Newton): the object
catalogue and the commands read task and method names from it without starting a simulator. Classes and
functions of higher layers are named by import path (``"module:attr"``) and imported on first use
(:func:`load`).

Adding a task: write ``tasks/<name>.py`` (a ``DexRotationEnv`` subclass and a ``default_cfg(task, **kw)``)
and add one ``register_task(TaskSpec(...))`` line below; docs/architecture.md, "Adding a task".
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

#: a class or function, or its import path "package.module:attr" (imported by :func:`load` on first use,
#: so this module never imports the layers above it)
Ref = str | type | Callable


def load(ref: Ref):
    """The object a :data:`Ref` names: ``"pkg.mod:attr"`` is imported, anything else is returned as is."""
    if not isinstance(ref, str):
        return ref
    module, sep, attr = ref.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"import path {ref!r}: expected 'package.module:attr'")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


#: the paper's tables, which the ``tables`` fields of tasks and methods name
PAPER_TABLES = ("table1", "table2", "table3", "table4")


def _check_tables(what: str, tables: tuple[str, ...]) -> None:
    bad = [t for t in tables if t not in PAPER_TABLES]
    if bad:
        raise ValueError(f"{what}: tables {bad} are not among the paper's {PAPER_TABLES}")


# ---- tasks -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskSpec:
    """One task: what every command needs to build, queue, label and check it.

    ``budget`` is in env-steps (summed over all worlds) per training run.
    """

    # the key everywhere: --task NAME, TaskCfg.task, run folders <task>_<hand>_<method>...
    name: str
    # the task's name in reports and tables ("Unscrew Cap")
    label: str
    # the DexRotationEnv subclass that make_env builds; a path, because the env imports Newton
    env: Ref
    # default_cfg(task: str, **overrides) -> TaskCfg with the task's own settings (episode length, reward);
    # it takes the name so that one module can serve several registered tasks
    default_cfg: Ref
    # the reward config class a TaskCfg of this task must hold (TaskCfg checks it)
    reward: Ref
    # object catalogue key: assets_usd/objects/<objects>/{seen,unseen}/ and its generator in
    # dexmani_warp.objects; tasks may share one
    objects: str
    # env-steps per run in train/experiments.py (VTDexManip's PPO budgets for the paper's tasks)
    budget: int
    # the paper's tables that report the task ("table1".."table4"): train/experiments.py's grids and
    # train/report.py's columns of a table are the tasks that name it (the paper's numbers exist for no other)
    tables: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("TaskSpec.name: must not be empty (it names run folders)")
        if not self.budget > 0:
            raise ValueError(f"TaskSpec.budget: must be > 0 env-steps, got {self.budget}")
        _check_tables(f"TaskSpec {self.name!r}", self.tables)


_TASKS: dict[str, TaskSpec] = {}


def register_task(spec: TaskSpec) -> TaskSpec:
    """Add ``spec`` to the task registry (after the existing tasks); a name can be registered once."""
    if spec.name in _TASKS:
        raise ValueError(f"register_task: task {spec.name!r} is already registered")
    _TASKS[spec.name] = spec
    return spec


def unregister_task(name: str) -> None:
    """Remove a task from the registry (tests that register one of their own)."""
    task_spec(name)
    del _TASKS[name]


def task_spec(name: str) -> TaskSpec:
    """The :class:`TaskSpec` of ``name``; a ValueError that lists the registered tasks otherwise."""
    try:
        return _TASKS[name]
    except (KeyError, TypeError):
        raise ValueError(f"task {name!r}: expected one of {', '.join(_TASKS)}") from None


def tasks() -> tuple[TaskSpec, ...]:
    """Every registered task, in registration order (the order of CLI choices, grids and tables)."""
    return tuple(_TASKS.values())


def task_names(*, table: str | None = None) -> tuple[str, ...]:
    """Names of the registered tasks; with ``table`` ("table1".."table4") only those that table reports."""
    return tuple(s.name for s in _TASKS.values() if table is None or table in s.tables)


def object_keys() -> tuple[str, ...]:
    """The object catalogues the registered tasks use, each once, in registration order."""
    return tuple(dict.fromkeys(s.objects for s in _TASKS.values()))


register_task(TaskSpec(
    "cap", "Unscrew Cap", "dexmani_warp.tasks.unscrew_cap:UnscrewCapEnv",
    "dexmani_warp.tasks.unscrew_cap:default_cfg", "dexmani_warp.tasks.cfg:CapRewardCfg",
    objects="cap", budget=16_000_000, tables=("table1", "table2", "table3", "table4"),
))  # fmt: skip
register_task(TaskSpec(
    "rotate", "Rotate Object", "dexmani_warp.tasks.rotate_object:RotateObjectEnv",
    "dexmani_warp.tasks.rotate_object:default_cfg", "dexmani_warp.tasks.cfg:RotateRewardCfg",
    objects="rotate", budget=16_000_000, tables=("table1", "table4"),
))  # fmt: skip
register_task(TaskSpec(
    "faucet", "Turn Faucet", "dexmani_warp.tasks.turn_faucet:TurnFaucetEnv",
    "dexmani_warp.tasks.turn_faucet:default_cfg", "dexmani_warp.tasks.cfg:CapRewardCfg",
    objects="faucet", budget=13_440_000, tables=("table1", "table3", "table4"),
))  # fmt: skip


# ---- methods -----------------------------------------------------------------------------------------------
#: what a method feeds its policy besides the task observation and z (MethodEnv's ``manip`` group)
MANIP_INPUTS = ("m_t", "human")


@dataclass(frozen=True)
class MethodSpec:
    """One training method (paper §5 baselines and DexMani); ``dexmani_warp.rl.methods`` builds it."""

    # the key everywhere: --method NAME, BuildCfg.method, run folders
    name: str
    # the method's name in reports and tables ("DexMani")
    label: str
    # the frozen prior variant it needs (dexmani_warp.prior.config.VARIANTS); None = no prior, no encoder
    prior: str | None
    # a residual policy over a guidance bias b: takes --guidance (energy | zero | shuffled | greedy-m) and
    # its mode is part of the run's identity
    guided: bool = False
    # the policy's manipulation input: "m_t" (the contact manipulability), "human" (retargeted human pose,
    # also the guidance's descriptor) or None (none; VTM's m is a pretraining target only)
    manip: str | None = None
    # the paper's tables with a row of the method ("table1".."table4"; Table 3 ablates DexMani's guidance)
    tables: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.manip not in (None, *MANIP_INPUTS):
            raise ValueError(f"MethodSpec.manip: expected None or one of {MANIP_INPUTS}, got {self.manip!r}")
        if self.guided and self.prior is None:
            raise ValueError(f"MethodSpec {self.name!r}: guidance scores with a prior's energy; give a prior")
        _check_tables(f"MethodSpec {self.name!r}", self.tables)


_METHODS: dict[str, MethodSpec] = {}


def register_method(spec: MethodSpec) -> MethodSpec:
    """Add ``spec`` to the method registry (after the existing methods); a name can be registered once."""
    if spec.name in _METHODS:
        raise ValueError(f"register_method: method {spec.name!r} is already registered")
    _METHODS[spec.name] = spec
    return spec


def unregister_method(name: str) -> None:
    """Remove a method from the registry (tests that register one of their own)."""
    method_spec(name)
    del _METHODS[name]


def method_spec(name: str) -> MethodSpec:
    """The :class:`MethodSpec` of ``name``; a ValueError that lists the registered methods otherwise."""
    try:
        return _METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"method {name!r}: expected one of {', '.join(_METHODS)}") from None


def methods() -> tuple[MethodSpec, ...]:
    """Every registered method, in registration order (the order of CLI choices, grids and tables)."""
    return tuple(_METHODS.values())


def method_names(*, table: str | None = None) -> tuple[str, ...]:
    """Names of the registered methods; with ``table`` ("table1".."table4") only those that table reports."""
    return tuple(m.name for m in _METHODS.values() if table is None or table in m.tables)


def guided_methods() -> tuple[str, ...]:
    """The residual methods, whose guidance mode applies (``--guidance``)."""
    return tuple(m.name for m in _METHODS.values() if m.guided)


# Tables 1 (tasks), 2 (hands) and 4 (execution quality) have a row of each baseline they compare
_T124 = ("table1", "table2", "table4")
register_method(MethodSpec("ppo", "PPO", prior=None, tables=_T124))
register_method(MethodSpec("vt", "VT Pretraining", prior="vt", tables=("table1", "table4")))
register_method(MethodSpec("vtm", "VTM", prior="vtm", tables=_T124))
register_method(MethodSpec("vta", "VTA", prior="vta", manip="human", tables=("table1", "table4")))
register_method(MethodSpec("vta-e", "VTA-E", prior="vta-e", guided=True, manip="human", tables=_T124))
register_method(
    MethodSpec("dexmani", "DexMani", prior="dexmani", guided=True, manip="m_t", tables=(*_T124, "table3"))
)

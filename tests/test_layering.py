"""The import graph points one way: no cycles, and no module imports a layer above its own.

Layers, low to high (docs/architecture.md): ``kernels`` < dexmani_warp core (``interop``, ``hands``,
``objects``, ``human``, ``prior``, ...) < ``tasks`` < ``rl`` < the package's applications (``results``, and
what the commands run: ``APPS``) < the command folders ``train/`` and ``bench/``.
Every import counts, also those inside functions (a lazy import still ties the modules together); only
``if TYPE_CHECKING:`` blocks are left out. Imports are read with ``ast`` (nothing is executed).
"""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: source folder -> the package it installs as (pyproject.toml's package-dir)
PACKAGES = {"dexmani_warp": "dexmani_warp", "kernels": "dexmani_warp.kernels", "tasks": "dexmani_warp.tasks"}
SCRIPTS = ("train", "bench")  # command folders: plain scripts, top of the stack
#: modules and subpackages of dexmani_warp that assemble tasks, methods and runners into what a command does
APPS = ("results", "evaluation", "benchmarks", "commands")
LAYERS = {"kernels": 0, "core": 1, "tasks": 2, "rl": 3, "apps": 4, "scripts": 5}


def module_files() -> dict[str, pathlib.Path]:
    """Module name -> file, for the installed packages and the command folders."""
    mods = {}
    for folder, pkg in PACKAGES.items():
        for f in sorted((ROOT / folder).rglob("*.py")):
            rel = f.relative_to(ROOT / folder).with_suffix("").parts
            if rel[-1] == "__init__":
                rel = rel[:-1]
            mods[".".join((pkg, *rel))] = f
    for folder in SCRIPTS:
        for f in sorted((ROOT / folder).glob("*.py")):
            mods[f"{folder}.{f.stem}"] = f
    return mods


def layer(mod: str) -> int:
    parts = mod.split(".")
    if parts[0] in SCRIPTS:
        return LAYERS["scripts"]
    sub = parts[1] if len(parts) > 1 else ""
    if sub in APPS:
        return LAYERS["apps"]
    return LAYERS.get(sub, LAYERS["core"])


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for n in ast.walk(node))
    return skip


def imports_of(mod: str, path: pathlib.Path, known: set[str]) -> set[str]:
    """Project modules that ``mod`` imports (``from pkg import sub`` counts as ``pkg.sub`` when it is one)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    skip = _type_checking_nodes(tree)
    is_pkg = path.name == "__init__.py"
    package = mod if is_pkg else mod.rpartition(".")[0]
    if mod.split(".")[0] in SCRIPTS:
        package = mod.split(".")[0]  # a script may import a sibling by plain name (its folder on sys.path)
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = [f"{target}.{a.name}" for a in node.names] + [target]
        for n in names:
            if package in SCRIPTS and f"{package}.{n}" in known:
                n = f"{package}.{n}"  # a sibling script of the same command folder
            while n and n not in known:
                n = n.rpartition(".")[0]
            if n and n != mod:
                out.add(n)
    return out


def import_graph() -> dict[str, set[str]]:
    files = module_files()
    known = set(files)
    graph = {m: imports_of(m, f, known) for m, f in files.items()}
    # ``from pkg.sub import x`` also names pkg; drop the edge to one's own package __init__ (Python runs it
    # first anyway, and the package re-exporting its parts is not a cycle of meaning)
    for m, deps in graph.items():
        deps -= {p for p in deps if m.startswith(p + ".")}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None (iterative DFS)."""
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done
    for start in sorted(graph):
        if state.get(start):
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        state[start] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                stack.append((nxt, iter(sorted(graph.get(nxt, ())))))
                path.append(nxt)
    return None


def upward_edges(graph: dict[str, set[str]]) -> list[str]:
    return sorted(f"{m} -> {d}" for m, deps in graph.items() for d in deps if layer(d) > layer(m))


def test_the_graph_is_read():
    g = import_graph()
    assert "dexmani_warp.tasks.make_env" not in g  # names resolve to modules
    assert "dexmani_warp.tasks.base" in g["dexmani_warp.tasks"]
    assert "dexmani_warp.rl.guidance" in g["dexmani_warp.rl.methods"]  # relative import
    assert "dexmani_warp.objects.loader" in g["dexmani_warp.commands.train_plan"]  # a lazy import counts
    assert "dexmani_warp.commands.train" in g["train.run"]  # a thin wrapper imports its command


def test_the_checker_finds_cycles_and_upward_edges():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    g = {"dexmani_warp.objects.grip": {"dexmani_warp.tasks.base"}, "dexmani_warp.tasks.base": set()}
    assert upward_edges(g) == ["dexmani_warp.objects.grip -> dexmani_warp.tasks.base"]


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_upward_import():
    up = upward_edges(import_graph())
    assert not up, "imports of a higher layer (kernels < core < tasks < rl < train/bench):\n" + "\n".join(up)


def test_bench_commands_import_no_sibling_and_leave_sys_path_alone():
    """``bench/*.py`` are commands over ``dexmani_warp.benchmarks``: what they share lives in the package."""
    g = import_graph()
    siblings = sorted(f"{m} -> {d}" for m, deps in g.items() if m.startswith("bench.") for d in deps
                      if d.startswith("bench."))  # fmt: skip
    assert not siblings, "bench scripts importing each other:\n" + "\n".join(siblings)
    edits = [f.name for f in sorted((ROOT / "bench").glob("*.py")) if "sys.path" in f.read_text()]
    assert not edits, f"bench scripts editing sys.path: {edits}"


#: every command script: train/ (wrappers of dexmani_warp.commands) and bench/ (of dexmani_warp.benchmarks)
NO_PATH_LOADING = (*sorted((ROOT / "train").glob("*.py")), *sorted((ROOT / "bench").glob("*.py")))


def test_scripts_load_no_module_by_path():
    """No script loads another by file path (importlib's spec_from_file_location) or edits sys.path."""
    found = []
    for f in NO_PATH_LOADING:
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), str(f))):
            text = ast.unparse(node) if isinstance(node, (ast.Attribute, ast.Name)) else ""
            if text.endswith("spec_from_file_location") or text.startswith("sys.path"):
                found.append(f"{f.relative_to(ROOT)}:{node.lineno}: {text}")
    assert not found, "\n".join(sorted(set(found)))

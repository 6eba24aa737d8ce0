"""Every module, file, test, command and flag that README.md and docs/*.md name exists in this checkout.

The names come from the pages' code spans (inline and fenced):

- dotted module paths ``dexmani_warp.a.b[.Name[.attr]]``: the module file exists (resolved through
  pyproject's ``package-dir``, so ``dexmani_warp.tasks`` is ``tasks/``) and defines ``Name`` (and ``attr`` in
  it, for a class);
- file paths (``train/run.py``, ``rl/build.py`` inside the package, ``tests/x.py::test_y``, ``docs/x.md``,
  ``results/...``);
- commands ``python SCRIPT.py --flag`` / ``python -m MODULE --flag`` / ``SCRIPT.py --flag``: the script or
  module exists (a ``-m`` module has a ``__main__`` guard) and declares every ``--flag`` after it;
- lone ``--flag`` spans: some script or package module declares the flag.

A flag counts as declared when its string literal is in the script or in a package module the script
imports (shared parsers), or, failing that, in the parser the script builds (``parse_args`` /
``build_parser`` called in a subprocess with argparse stopped before parsing: parsers generated from
config dataclasses). Nothing is imported in this process, so the test takes about a second.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import json
import pathlib
import re
import subprocess
import sys
import tomllib

REPO = pathlib.Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
# flags of other programs that appear in the same command lines
FOREIGN_FLAGS = {"--standalone", "--nproc_per_node", "--nnodes", "--node_rank", "--master_addr", "--help"}
# top-level entries a checked path may start with (anything else, e.g. runs/..., is an output, not a source)
SOURCE_ROOTS = tuple("dexmani_warp kernels tasks train bench tests docs results assets_usd".split())
# ``rl/build.py`` means dexmani_warp/rl/build.py
PACKAGE_SUBDIRS = ("rl", "prior", "hands", "human", "objects")


# ---- reading the pages ------------------------------------------------------------------------------------
@functools.cache
def spans() -> list[tuple[str, str]]:
    """(page name, code) for every inline code span and every logical line of a fenced block."""
    out: list[tuple[str, str]] = []
    for page in PAGES:
        text = page.read_text()
        for block in re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.S | re.M):
            for line in re.sub(r"\\\n", " ", block).splitlines():
                out.append((page.name, line))
        prose = re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.S | re.M)
        out += [(page.name, m.group(1)) for m in re.finditer(r"`([^`\n]+)`", prose)]
    return out


def _no_comment(code: str) -> str:
    """``code`` without a shell comment (`` # ...``) and with table-escaped pipes restored."""
    code = code.replace("\\|", "|")
    return re.split(r"\s#\s", " " + code, maxsplit=1)[0][1:]


def _expand(path: str) -> list[str]:
    """Shell brace expansion of one ``{a,b}`` group (``bench/{x,y}.py``)."""
    m = re.search(r"\{([^{}]*)\}", path)
    if not m:
        return [path]
    return [e for alt in m.group(1).split(",") for e in _expand(path[: m.start()] + alt + path[m.end() :])]


# ---- the checkout -----------------------------------------------------------------------------------------
@functools.cache
def package_dirs() -> dict[str, pathlib.Path]:
    tool = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    return {name: REPO / folder for name, folder in tool.get("package-dir", {}).items()}


def module_file(dotted: str) -> tuple[pathlib.Path | None, list[str]]:
    """(source file, the remaining attribute names) of the longest module prefix of ``dotted``."""
    parts = dotted.split(".")
    roots = package_dirs()
    best: tuple[pathlib.Path | None, list[str]] = (None, parts)
    for i in range(1, len(parts) + 1):
        head = ".".join(parts[:i])
        root = next((roots[p] for p in sorted(roots, key=len, reverse=True) if head == p), None)
        if root is None:
            parent = next((p for p in sorted(roots, key=len, reverse=True) if head.startswith(p + ".")), None)
            if parent is None:
                continue
            root = roots[parent].joinpath(*head[len(parent) + 1 :].split("."))
        if (root / "__init__.py").is_file():
            best = (root / "__init__.py", parts[i:])
        elif root.with_suffix(".py").is_file():
            best = (root.with_suffix(".py"), parts[i:])
        else:
            break
    return best


@functools.cache
def tree(path: pathlib.Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _names(body: list[ast.stmt]) -> set[str]:
    """Names a module or class body binds (defs, classes, assignments, imports), ``if`` / ``try`` included."""
    out: set[str] = set()
    for node in body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            out.add(node.name)
        elif isinstance(node, ast.Assign):
            out |= {n.id for t in node.targets for n in ast.walk(t) if isinstance(n, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            out |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.If | ast.Try | ast.With):
            out |= _names(node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", []))
            for h in getattr(node, "handlers", []):
                out |= _names(h.body)
    return out


def defines(path: pathlib.Path, attrs: list[str]) -> bool:
    """Whether the module at ``path`` binds ``attrs[0]`` (and, for a class, ``attrs[1]`` in its body)."""
    if not attrs:
        return True
    mod = tree(path)
    if attrs[0] not in _names(mod.body):
        sub = path.parent / attrs[0]
        return path.name == "__init__.py" and (sub.with_suffix(".py").is_file() or sub.is_dir())
    if len(attrs) == 1:
        return True
    cls = next((n for n in mod.body if isinstance(n, ast.ClassDef) and n.name == attrs[0]), None)
    if cls is None:  # a function or a value: its attributes are not checked
        return True
    inherited = any(not (isinstance(b, ast.Name) and b.id == "object") for b in cls.bases)
    return attrs[1] in _names(cls.body) or inherited


def resolve_path(path: str) -> pathlib.Path | None:
    """The file or folder ``path`` names: from the repo root, or inside the package (``rl/build.py``)."""
    candidates = [REPO / path]
    if path.split("/")[0] in PACKAGE_SUBDIRS:
        candidates.append(REPO / "dexmani_warp" / path)
    return next((c for c in candidates if c.exists()), None)


@functools.cache
def _string_flags(path: pathlib.Path) -> frozenset[str]:
    """``--flag`` string literals of ``path``, and ``--no-flag`` of ``BooleanOptionalAction`` arguments."""
    out = set()
    for n in ast.walk(tree(path)):
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and re.fullmatch(r"--\w[\w-]*", n.value):
            out.add(n.value)
        elif isinstance(n, ast.Call) and any(
            k.arg == "action" and "BooleanOptionalAction" in ast.unparse(k.value) for k in n.keywords
        ):
            names = [a.value for a in n.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
            out |= {"--no-" + a[2:] for a in names if a.startswith("--")}
    return frozenset(out)


@functools.cache
def _package_imports(path: pathlib.Path) -> frozenset[pathlib.Path]:
    """Package module files ``path`` imports (absolute ``dexmani_warp.*`` and relative imports)."""
    out = set()
    for n in ast.walk(tree(path)):
        names: list[str] = []
        if isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = path.parent
                for _ in range(n.level - 1):
                    base = base.parent
                for stem in [n.module] if n.module else [a.name for a in n.names]:
                    f = base.joinpath(*stem.split("."))
                    for c in (f.with_suffix(".py"), f / "__init__.py"):
                        if c.is_file():
                            out.add(c)
                continue
            names = [n.module or ""] + [f"{n.module}.{a.name}" for a in n.names]
        for name in names:
            if name.startswith("dexmani_warp"):
                f, _ = module_file(name)
                if f is not None:
                    out.add(f)
    return frozenset(out)


@functools.cache
def declared_flags(path: pathlib.Path) -> frozenset[str]:
    """``--flag`` literals of ``path`` and of the package modules it imports, transitively."""
    seen, todo, flags = set(), [path], set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        flags |= _string_flags(f)
        todo += _package_imports(f) - seen
    return frozenset(flags)


_PARSER_PROBE = r"""
import argparse, importlib.util, json, sys
class Got(Exception):
    pass
def stop(self, *a, **k):
    raise Got(self)
argparse.ArgumentParser.parse_args = argparse.ArgumentParser.parse_known_args = stop
path = sys.argv[1]
spec = importlib.util.spec_from_file_location("_doc_probe", path)
mod = importlib.util.module_from_spec(spec)
sys.path.insert(0, str(__import__("pathlib").Path(path).parent))
spec.loader.exec_module(mod)
flags = set()
for name in ("build_parser", "make_parser", "get_parser", "parser", "parse_args"):
    fn = getattr(mod, name, None)
    if not callable(fn):
        continue
    try:
        p = fn() if name != "parse_args" else fn([])
    except Got as g:
        p = g.args[0]
    except (SystemExit, TypeError):
        continue
    if isinstance(p, argparse.ArgumentParser):
        todo = [p]
        while todo:
            q = todo.pop()
            flags |= {s for s in q._option_string_actions if s.startswith("--")}
            for a in q._actions:
                if isinstance(a, argparse._SubParsersAction):
                    todo += list(a.choices.values())
        break
print(json.dumps(sorted(flags)))
"""


@functools.cache
def built_flags(path: pathlib.Path) -> frozenset[str]:
    """The option strings of the parser ``path`` builds (a subprocess; only for flags not found as text)."""
    cmd = [sys.executable, "-c", _PARSER_PROBE, str(path)]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=120)
    if r.returncode != 0:
        return frozenset()
    return frozenset(json.loads(r.stdout.strip().splitlines()[-1]))


def has_flag(path: pathlib.Path, flag: str) -> bool:
    if flag in declared_flags(path) or flag in FOREIGN_FLAGS:
        return True
    return flag in built_flags(path)


@functools.cache
def all_flags() -> frozenset[str]:
    out = set()
    for folder in ("train", "bench", "docs", "dexmani_warp", "tasks"):
        for p in (REPO / folder).rglob("*.py"):
            out |= _string_flags(p)
    return frozenset(out)


# ---- what the pages name ----------------------------------------------------------------------------------
MODULE = re.compile(r"dexmani_warp(?:\.[A-Za-z_]\w*)+")
PATH = re.compile(r"(?<![\w./-])((?:[\w.{},-]+/)+[\w{},-]+\.(?:py|md|json|toml|png|gif))(?:(::|: )(\w+))?")
COMMAND = re.compile(
    r"(?:python3?\s+-m\s+(?P<mod>[\w.]+)|(?P<script>(?:train|bench|docs)/[\w{},]+\.py))(?P<rest>.*)"
)
FLAG = re.compile(r"(?<![\w-])--[a-z][\w-]*")


def module_names() -> list[tuple[str, str]]:
    out = []
    for page, code in spans():
        for m in MODULE.finditer(code):
            if code[m.end() : m.end() + 1] != "/" and code[max(0, m.start() - 1) : m.start()] not in "/.":
                out.append((page, m.group(0)))
    return out


def bad_modules() -> list[str]:
    bad = []
    for page, name in module_names():
        path, rest = module_file(name)
        if path is None or not defines(path, rest):
            bad.append(f"{page}: {name}")
    return bad


def bad_paths() -> list[str]:
    bad = []
    for page, code in spans():
        for m in PATH.finditer(code):
            for path in _expand(m.group(1)):
                if "<" in path or "..." in path:
                    continue
                head = path.split("/")[0]
                if head not in SOURCE_ROOTS and head not in PACKAGE_SUBDIRS:
                    continue  # an output (runs/x/checkpoint.pt) or an example's own file
                found = resolve_path(path)
                if found is None:
                    bad.append(f"{page}: {path} does not exist")
                elif m.group(3) and found.suffix == ".py" and not defines(found, [m.group(3)]):
                    bad.append(f"{page}: {path} does not define {m.group(3)}")
    return bad


def commands() -> list[tuple[str, str, str, list[str]]]:
    """(page, 'module' | 'script', name, flags after it) of every command the pages give."""
    out = []
    for page, code in spans():
        code = _no_comment(code)
        for cmd in re.split(r"\s(?:&&|;|\|)\s", code):
            m = COMMAND.search(cmd)
            if not m:
                continue
            rest = re.split(r"\s(?:python3?|torchrun)\s", m.group("rest"))[0]
            # a quoted value (--extra='--flag ...') holds another command's flags
            flags = FLAG.findall(re.sub(r"'[^']*'|\"[^\"]*\"", "", rest))
            if m.group("mod"):
                out.append((page, "module", m.group("mod"), flags))
            else:
                out += [(page, "script", s, flags) for s in _expand(m.group("script"))]
    return out


def bad_commands() -> list[str]:
    bad = []
    for page, kind, name, flags in commands():
        if kind == "module":
            if not name.startswith("dexmani_warp"):
                if importlib.util.find_spec(name.split(".")[0]) is None:
                    bad.append(f"{page}: python -m {name}: no such module")
                continue
            path, rest = module_file(name)
            if path is None or rest:
                bad.append(f"{page}: python -m {name}: no such module")
                continue
            main = path.parent / "__main__.py" if path.name == "__init__.py" else None
            if not (main and main.is_file()) and "__main__" not in path.read_text():
                bad.append(f"{page}: python -m {name}: {path.relative_to(REPO)} has no __main__ entry")
                continue
            path = main if main and main.is_file() else path
        else:
            path = REPO / name
            if not path.is_file():
                bad.append(f"{page}: {name} does not exist")
                continue
        bad += [f"{page}: {name} has no {f}" for f in flags if not has_flag(path, f)]
    return bad


def bad_lone_flags() -> list[str]:
    bad = []
    for page, code in spans():
        if not code.startswith("--"):
            continue
        head = code.split()[0].split("=")[0].replace("[no-]", "")
        for flag in FLAG.findall(head):
            if flag not in all_flags() and flag not in FOREIGN_FLAGS:
                bad.append(f"{page}: {flag} is no flag of any script")
    return bad


# ---- the tests --------------------------------------------------------------------------------------------
def test_the_pages_name_code_spans_to_check():
    """The parser finds the names (a broken regex would pass every check below vacuously)."""
    assert len(module_names()) >= 10
    assert sum(kind == "script" for _, kind, _, _ in commands()) >= 50
    assert sum(kind == "module" for _, kind, _, _ in commands()) >= 10
    assert sum(len(flags) for *_, flags in commands()) >= 100


def test_named_modules_and_their_names_exist():
    assert not bad_modules(), "\n".join(bad_modules())


def test_named_files_and_tests_exist():
    assert not bad_paths(), "\n".join(bad_paths())


def test_named_commands_and_their_flags_exist():
    assert not bad_commands(), "\n".join(bad_commands())


def test_lone_flags_belong_to_some_script():
    assert not bad_lone_flags(), "\n".join(bad_lone_flags())


def test_the_checker_catches_a_wrong_name(tmp_path):
    """A module, attribute, file, script and flag that do not exist are reported."""
    assert module_file("dexmani_warp.rl.no_such_module")[1] == ["no_such_module"]
    path, rest = module_file("dexmani_warp.rl.build.no_such_function")
    assert path == REPO / "dexmani_warp" / "rl" / "build.py" and not defines(path, rest)
    assert module_file("dexmani_warp.tasks.cfg.ObsCfg")[0] == REPO / "tasks" / "cfg.py"
    assert defines(REPO / "tasks" / "cfg.py", ["ObsCfg", "tactile_model"])
    assert not defines(REPO / "tasks" / "cfg.py", ["ObsCfg", "no_such_field"])
    assert resolve_path("rl/build.py") and resolve_path("train/no_such.py") is None
    script = tmp_path / "s.py"
    script.write_text('import argparse\np = argparse.ArgumentParser()\np.add_argument("--real")\n')
    assert has_flag(script, "--real") and not has_flag(script, "--made-up")

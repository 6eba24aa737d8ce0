"""docs/config.md: every configuration default of the project, generated from the dataclasses themselves.

    python docs/gen_config_tables.py            # rewrite docs/config.md
    python docs/gen_config_tables.py --check    # exit 1 when docs/config.md is out of date (the tests run it)

For each config dataclass it reads ``dataclasses.fields`` (name, type, default) and, from the class source,
the comment beside each field: the comment on the field's line and the comment lines right above it. A
leading unit (``[s]``, ``[rad]``, ``m, wrist frame``) goes to the unit column, the rest is the reason. So a
default and its reason have one home, the code, and the table cannot drift from it: edit the comment, then
rerun this script.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import inspect
import io
import re
import sys
import textwrap
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "config.md"

# (module, class, what it configures) in the order of the page
CLASSES = (
    (
        "dexmani_warp.tasks.cfg",
        "TaskCfg",
        "one task on one hand (`make_env(task, hand, num_envs, device, **fields)`)",
    ),
    (
        "dexmani_warp.tasks.cfg",
        "SimCfg",
        "physics: SolverMuJoCo (MuJoCo-Warp) and Newton's collision pipeline",
    ),
    ("dexmani_warp.tasks.cfg", "ObsCfg", "observation noise and the policy's tactile binarisation"),
    ("dexmani_warp.tasks.cfg", "ResetCfg", "per-episode randomisation of the initial state"),
    ("dexmani_warp.tasks.cfg", "CapRewardCfg", "Unscrew Cap and Turn Faucet rewards"),
    ("dexmani_warp.tasks.cfg", "RotateRewardCfg", "Rotate Object rewards"),
    ("dexmani_warp.rl.ppo", "PPOCfg", "PPO (rsl_rl names); the presets below override it"),
    ("dexmani_warp.rl.methods", "MethodConfig", "one training method (`build_method`)"),
    ("dexmani_warp.rl.guidance", "GuidanceConfig", "the guidance (Algorithm 1) and its ablations"),
    (
        "dexmani_warp.rl.wrappers",
        "WrapperConfig",
        "the method wrapper's observation groups and executed action",
    ),
    ("dexmani_warp.rl.vision", "CameraConfig", "the robot camera and its visual domain randomisation"),
    (
        "dexmani_warp.prior.config",
        "PriorConfig",
        "the visual-tactile encoder and energy prior (the `default` preset)",
    ),
    ("dexmani_warp.prior.config", "NegativeMix", "the K structured negatives of the energy loss"),
    (
        "dexmani_warp.prior.config",
        "LossWeights",
        "the pretraining loss weights (per variant: `variant_weights`)",
    ),
    ("dexmani_warp.human.labels", "LabelConfig", "manipulability labels of the human recordings"),
    ("dexmani_warp.human.synth", "SynthConfig", "the synthetic human-demonstration generator"),
)
#: the ``--env`` path of each class the command line sets (tasks.cfg.task_overrides, rl.ppo.ppo_overrides,
#: rl.guidance.guidance_overrides); tests/test_config_tables.py sets every field this way
ENV_PATHS = {
    "TaskCfg": "",
    "SimCfg": "sim.",
    "ObsCfg": "obs.",
    "ResetCfg": "reset.",
    "CapRewardCfg": "reward.",
    "RotateRewardCfg": "reward.",
    "PPOCfg": "ppo.",
    "GuidanceConfig": "guidance.",
}
UNIT_WORDS = ("m", "rad", "s", "Hz", "N", "kg", "rad/s", "m/s", "pixels", "pixel units", "counts", "frames")
UNIT = re.compile(r"\[([^\],]*[^\],\d\s.][^\],]*)\]")  # "[rad/s]", "[1/m]"; not "[1024, 1024, 512]", "[5]"


@dataclasses.dataclass
class Field:
    name: str
    type: str
    default: str
    unit: str
    why: str


def comments(source: str) -> dict[int, str]:
    """{line number: comment text} of a source snippet (1-based, as ast numbers lines)."""
    out = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            out[tok.start[0]] = tok.string.lstrip("#").strip()
    return out


def split_unit(text: str) -> tuple[str, str]:
    """(unit, reason) of a field comment: a bracketed unit anywhere, or a unit word leading the comment."""
    m = UNIT.search(text)
    if m:
        rest = (text[: m.start()].rstrip() + text[m.end() :]).strip()
        return m.group(1), re.sub(r"\s+([;,.)])", r"\1", rest).strip(" ;,")
    for word in sorted(UNIT_WORDS, key=len, reverse=True):
        if text == word or text.startswith((f"{word}, ", f"{word}; ")):
            return word, text[len(word) + 1 :].strip(" ;,")
    return "", text


def default_text(node: ast.expr | None, source: str, f: dataclasses.Field) -> str:
    """The default as written (``1.0 / 240.0 = 0.004167``; a factory as the call it makes)."""
    if node is None:
        return "required"
    if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "field":
        for kw in node.keywords:
            if kw.arg == "default_factory":
                fac = kw.value
                body = fac.body if isinstance(fac, ast.Lambda) else None
                return ast.get_source_segment(source, body) if body is not None else f"{ast.unparse(fac)}()"
            if kw.arg == "default":
                node = kw.value
    text = ast.get_source_segment(source, node) or ast.unparse(node)
    try:
        literal = ast.literal_eval(node)
    except ValueError:
        literal = None
    if literal is None and f.default is not dataclasses.MISSING and isinstance(f.default, float):
        return f"{text} = {f.default:.6g}"
    return text


def table_of(cls) -> list[Field]:
    """The fields of dataclass ``cls`` with the comments beside them in its source."""
    source = textwrap.dedent(inspect.getsource(cls))
    notes = comments(source)
    lines = source.splitlines()
    tree = ast.parse(source).body[0]
    nodes = {}
    for stmt in tree.body:
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            nodes[stmt.target.id] = stmt
    out = []
    for f in dataclasses.fields(cls):
        stmt = nodes[f.name]
        above, n = [], stmt.lineno - 1
        while n >= 1 and lines[n - 1].strip().startswith("#"):
            text = notes.get(n, "")
            if text.startswith("---"):  # a section header of the class body, not this field's note
                break
            above.insert(0, text)
            n -= 1
        beside = notes.get(stmt.end_lineno) if stmt.end_lineno in notes else notes.get(stmt.lineno)
        text = " ".join([*above, *([beside] if beside else [])]).strip()
        unit, why = split_unit(text)
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        out.append(Field(f.name, kind, default_text(stmt.value, source, f), unit, why))
    return out


def md(cell: str) -> str:
    return cell.replace("|", "\\|")


def render_table(fields: list[Field]) -> list[str]:
    out = ["| key | type | default | unit | why |", "|---|---|---|---|---|"]
    for f in fields:
        out.append(f"| `{f.name}` | `{md(f.type)}` | `{md(f.default)}` | {md(f.unit)} | {md(f.why) or '—'} |")
    return out


def presets_table(base, presets: dict[str, object]) -> list[str]:
    """The fields in which ``presets`` (name -> config) differ from ``base``."""
    names = list(presets)
    rows = []
    for f in dataclasses.fields(base):
        vals = [getattr(p, f.name) for p in presets.values()]
        if any(v != getattr(base, f.name) for v in vals):
            rows.append(f"| `{f.name}` | " + " | ".join(f"`{v}`" for v in vals) + " |")
    return [f"| field | {' | '.join(names)} |", "|---" * (len(names) + 1) + "|", *rows]


def env_fields(cls) -> list[str]:
    """The fields of ``cls`` that ``--env`` sets: the scalar ones (guidance: ``OVERRIDABLE``)."""
    if cls.__name__ == "GuidanceConfig":
        from dexmani_warp.rl.guidance import OVERRIDABLE

        return list(OVERRIDABLE)
    from dexmani_warp.tasks import cfg

    from dexmani_warp.rl import ppo

    own = {"TaskCfg": cfg.COMMAND_FIELDS, "PPOCfg": ("num_envs",)}.get(cls.__name__, ())
    kinds = ppo.ENV_TYPES if cls.__name__ == "PPOCfg" else cfg.ENV_TYPES
    return [f.name for f in dataclasses.fields(cls) if f.type in kinds and f.name not in own]


def env_line(cls) -> list[str]:
    """How the command line sets ``cls``'s fields, or nothing for a class it does not set."""
    if cls.__name__ not in ENV_PATHS:
        return []
    path = ENV_PATHS[cls.__name__]
    names = ", ".join(f"`{n}`" for n in env_fields(cls))
    where = "`train/run.py`" + ("; the physics benchmarks take `sim.*` only" if path == "sim." else "")
    if path == "reward.":
        where += "; a field the run's task config lacks is refused"
    return [f"Command line: `--env {path}FIELD=VALUE` ({where}) for {names}.", ""]


def page() -> str:
    out = [
        "# Configuration defaults",
        "",
        "Generated by `python docs/gen_config_tables.py` from the config dataclasses and the comment beside "
        "each field — do not edit; change the comment in the code and rerun. The reason for a default is the "
        "comment; the measurements behind the numeric ones are in `docs/benchmarks.md` (one folder of "
        "`results/` each) and the history of their changes in `CHANGELOG.md`.",
        "",
        "Every setting a run can change is one vocabulary: `--env PATH=VALUE`, a dotted path into these "
        "classes (`privileged_critic=false`, `sim.dt=1/120`, `reset.joint_noise=0.3`, `reward.w_vel=2`, "
        "`ppo.gamma=0.96`, `guidance.min_gap=0.14`), applied over the protocol's settings, later entries "
        "winning; `1/120`-style fractions are floats, `256,128` a list of ints (`ppo.actor_hidden=256,128`). "
        "Each class below says which fields it takes.",
        "",
    ]
    for mod_name, cls_name, what in CLASSES:
        mod = importlib.import_module(mod_name)
        cls = getattr(mod, cls_name)
        file = Path(inspect.getsourcefile(cls)).resolve().relative_to(ROOT).as_posix()
        doc = cls.__doc__ or ""
        doc = "" if doc.startswith(f"{cls_name}(") else inspect.cleandoc(doc)  # dataclass's made-up docstring
        out += [f"## `{cls_name}` — {what}", "", f"`{file}`. {doc}".strip(), ""]
        out += env_line(cls)
        out += render_table(table_of(cls))
        out.append("")
        if cls_name == "PPOCfg":
            out += [
                "Presets (`ppo_preset(name)`, `train/run.py --preset`): the fields that differ from "
                "`PPOCfg()`.",
                "",
            ]
            out += presets_table(cls(), mod.PRESETS) + [""]
        if cls_name == "PriorConfig":
            out += [
                "Presets (`make_config(preset)`, `train/pretrain.py --preset`): the fields that differ "
                "from the `default` preset (`PriorConfig()`).",
                "",
            ]
            out += presets_table(cls(), {p: mod.make_config(p) for p in mod.PRESETS}) + [""]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=str(OUT), help="the page to write (default: docs/config.md)")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 when the page is out of date")
    a = p.parse_args(argv)
    text, out = page(), Path(a.out)
    if a.check:
        if not out.exists() or out.read_text() != text:
            print(f"out of date: {out} (run python docs/gen_config_tables.py)", file=sys.stderr)
            return 1
        print(f"up to date: {out}")
        return 0
    from dexmani_warp.atomic import atomic_write_text

    atomic_write_text(out, text)
    print(f"wrote {out} ({len(CLASSES)} config classes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

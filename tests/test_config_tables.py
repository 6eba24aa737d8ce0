"""docs/gen_config_tables.py: the defaults tables come from the dataclasses and the comments beside them."""

import dataclasses
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("gen_config_tables", ROOT / "docs" / "gen_config_tables.py")
GEN = importlib.util.module_from_spec(spec)
sys.modules["gen_config_tables"] = GEN  # its dataclass resolves its annotations through sys.modules
spec.loader.exec_module(GEN)


def _module(tmp_path, source: str):
    path = tmp_path / "fixture_cfg.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("fixture_cfg", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["fixture_cfg"] = mod  # dataclasses resolve string annotations through sys.modules
    spec.loader.exec_module(mod)
    return mod


def test_fields_comments_units_and_defaults(tmp_path):
    mod = _module(
        tmp_path,
        '''
import math
from dataclasses import dataclass, field


@dataclass
class Demo:
    """A fixture."""

    # --- a section header, not a note of the next field
    dt: float = 1.0 / 240.0  # physics step [s]; 12 substeps
    # a reason written above the field,
    # over two lines
    njmax: int = 180
    eye: tuple[float, float] = (0.1, 0.2)  # m, wrist frame
    hidden: list[int] = field(default_factory=lambda: [64, 64])  # [64, 64] is a shape, not a unit
    angle: float = math.pi
    bare: bool = True
''',
    )
    rows = {f.name: f for f in GEN.table_of(mod.Demo)}
    assert list(rows) == [f.name for f in dataclasses.fields(mod.Demo)]
    assert (rows["dt"].unit, rows["dt"].why) == ("s", "physics step; 12 substeps")
    assert rows["dt"].default == "1.0 / 240.0 = 0.00416667" and rows["dt"].type == "float"
    assert (rows["njmax"].unit, rows["njmax"].why) == ("", "a reason written above the field, over two lines")
    assert (rows["eye"].unit, rows["eye"].why) == ("m", "wrist frame")
    assert rows["hidden"].default == "[64, 64]" and rows["hidden"].unit == ""
    assert rows["angle"].default == "math.pi = 3.14159" and rows["bare"].why == ""
    table = "\n".join(GEN.render_table(GEN.table_of(mod.Demo)))
    assert "| `bare` | `bool` | `True` |  | — |" in table


def test_committed_config_page_is_up_to_date():
    assert GEN.main(["--check"]) == 0, "docs/config.md is stale: run python docs/gen_config_tables.py"


def test_every_field_the_page_names_for_the_command_line_is_set_by_env():
    """The page's "Command line: --env PATH.FIELD=VALUE" lists are what the parsers take: each field, set
    to a value other than its default (a valid one: half or 1.5 times a number), lands in the config a run
    builds."""
    from dexmani_warp.tasks import task_cfg

    from dexmani_warp.rl.build import BuildCfg

    def others(value) -> list:
        if value is None:  # float | None: None = derived from other fields
            return [0.001]
        if isinstance(value, bool):
            return [not value]
        if isinstance(value, int):
            return [value + 1]
        if isinstance(value, float):
            return [value / 2, value * 1.5] if value else [0.5]
        if isinstance(value, list):  # list[int]: network sizes
            return [[max(1, v // 2) for v in value]]
        return [value]  # a string with a fixed set of choices: its default, set explicitly

    def landed(task: str, path: str, field: str, value):
        text = str(value).lower() if isinstance(value, bool) else str(value)
        text = ",".join(map(str, value)) if isinstance(value, list) else text
        cfg = BuildCfg(task=task, method="dexmani", prior="p.pt", env=[f"{path}{field}={text}"])
        if path in ("ppo.", "guidance."):
            return getattr(cfg.ppo() if path == "ppo." else cfg.guidance_cfg(), field)
        built = task_cfg(task, **cfg.env_overrides())
        holder = {"": built, "sim.": built.sim, "obs.": built.obs, "reset.": built.reset}
        return getattr(holder.get(path, built.reward), field)

    for module, name, _ in GEN.CLASSES:
        path = GEN.ENV_PATHS.get(name)
        if path is None:
            continue
        cls = getattr(importlib.import_module(module), name)
        task = "rotate" if name == "RotateRewardCfg" else "cap"
        for field in GEN.env_fields(cls):
            f = next(f for f in dataclasses.fields(cls) if f.name == field)
            default = f.default_factory() if f.default is dataclasses.MISSING else f.default
            errors = []
            for value in others(default):
                try:
                    got = landed(task, path, field, value)
                except ValueError as err:  # out of the field's range: the next value
                    errors.append(str(err))
                    continue
                assert got == value or abs(got - value) < 1e-12, (path, field, got, value)
                break
            else:
                raise AssertionError(f"--env {path}{field}: no value was taken ({errors})")

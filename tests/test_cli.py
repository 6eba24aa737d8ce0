"""dexmani_warp.cli: one-line errors, --debug for the traceback, SystemExit and Ctrl-C pass as they should;
the common flags (--device, --num-envs, --seed, --out, --env) have one name, help and default in every
command."""

import argparse
import ast
import importlib
import pathlib
from unittest import mock

import pytest
from script_loader import load_script

from dexmani_warp.cli import (
    DEVICE_HELP,
    ENV_HELP,
    NUM_ENVS_HELP,
    add_device,
    add_env_overrides,
    add_num_envs,
    add_out,
    add_seed,
    cuda_when_available,
    one_line,
    run_main,
    sim_fields,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _fails(exc):
    def main(argv):
        raise exc

    return main


def test_errors_become_one_line_naming_the_value(capsys):
    assert run_main(_fails(ValueError("data/x.h5: field 'keypoints': frame 3: NaN\nmore")), []) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "data/x.h5: field 'keypoints': frame 3: NaN" in err
    assert "Traceback" not in err and "--debug" in err
    assert run_main(_fails(KeyError("actor")), []) == 1
    assert "KeyError: 'actor'" in capsys.readouterr().err


def test_debug_shows_the_traceback_and_is_not_passed_on():
    seen = []

    def main(argv):
        seen.append(argv)
        raise ValueError("bad")

    with pytest.raises(ValueError, match="bad"):
        run_main(main, ["--x", "--debug"])
    assert seen == [["--x"]]


def test_exit_status_systemexit_and_interrupt(capsys):
    assert run_main(lambda argv: None, []) == 0
    assert run_main(lambda argv: 3, []) == 3
    with pytest.raises(SystemExit, match="--out: refused"):
        run_main(_fails(SystemExit("--out: refused")), [])
    assert run_main(_fails(KeyboardInterrupt()), []) == 130
    assert "interrupted" in capsys.readouterr().err
    assert one_line(OSError(28, "No space left on device")) == "[Errno 28] No space left on device"


def test_usd_errors_become_their_messages():
    """pxr's multi-line 'Error in <C++ function> ... : <message>' text: the messages, naming file and line."""
    msg = (
        "\n\tError in 'pxr::Sdf_TextFileFormatParser::_RaiseErrorPEGTL' at line 48 in file /opt/x.h : "
        "'/data/hand.usda:3:3: Expected ) at 'garbage' in </>\n'\n"
        "\tError in 'pxr::UsdStage::Open' at line 1276 in file /opt/stage.cpp : "
        "'Failed to open layer @/data/hand.usda@'\n"
    )
    assert one_line(RuntimeError(msg)) == (
        "/data/hand.usda:3:3: Expected ) at 'garbage' in </>; Failed to open layer @/data/hand.usda@"
    )


#: commands whose owners switch them to run_main separately (remove an entry once it is switched)
PENDING: set[str] = set()


def test_every_command_reports_errors_through_run_main():
    """Each ``if __name__ == "__main__":`` block of the project ends in ``run_main(main)``."""
    import ast
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    missing = []
    for folder in ("dexmani_warp", "kernels", "tasks", "train", "bench"):
        for f in sorted((root / folder).rglob("*.py")):
            tree = ast.parse(f.read_text(encoding="utf-8"))
            for node in tree.body:
                if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test):
                    if "run_main(main" not in ast.unparse(node) and str(f.relative_to(root)) not in PENDING:
                        missing.append(str(f.relative_to(root)))
    assert not missing, f"commands without one-line errors (dexmani_warp.cli.run_main): {missing}"


def test_start_up_is_quiet_unless_verbose(tmp_path):
    """Warp's greeting, its kernel-cache lines and its C-level CUDA-driver warning stay off by default."""
    import subprocess
    import sys

    script = tmp_path / "k.py"  # Warp reads a kernel's source from its file
    script.write_text(
        "import sys\nfrom dexmani_warp.cli import quiet_startup\nquiet_startup(sys.argv[1] == 'v')\n"
        "import warp as wp\n\n\n@wp.kernel\ndef k(a: wp.array(dtype=float)):\n    a[wp.tid()] = 1.0\n\n\n"
        "wp.launch(k, dim=2, inputs=[wp.zeros(2, dtype=float, device='cpu')], device='cpu')\nprint('done')\n"
    )
    for mode in ("q", "v"):
        r = subprocess.run([sys.executable, str(script), mode], capture_output=True, text=True, timeout=300)
        text = r.stdout + r.stderr
        assert r.returncode == 0 and "done" in r.stdout, text
        if mode == "q":
            assert "Warp" not in text and "Module" not in text, text
        else:
            assert "Warp " in text and "initialized" in text, text


# ---- the common flags -------------------------------------------------------------------------------------
#: commands that take one world count: their older name of it, kept as an alias of --num-envs
WORLD_COUNT = {
    "dexmani_warp.commands.train": (),
    "dexmani_warp.commands.experiments": (),
    "dexmani_warp.commands.evaluate": (),
    "dexmani_warp.commands.record": ("--worlds",),
    "bench/guidance.py": ("--envs",),
    "bench/sim_profile.py": ("--envs",),
    "bench/prior.py": ("--envs",),
    "bench/contact_peaks.py": ("--envs",),
    "bench/residual_usage.py": ("--envs",),
    "bench/dt_accuracy.py": (),
}
#: every command with --device: its default when it is not "cuda when available"
DEVICE = {
    **dict.fromkeys(WORLD_COUNT, None),
    "bench/prior.py": "auto",
    "bench/residual_usage.py": "cpu",
    "bench/cap_grip.py": "cpu",
    "bench/manipulability_kernels.py": None,
    "bench/suite.py": None,
    "bench/guidance_signal.py": None,
    "bench/sim_throughput.py": None,
    "dexmani_warp.commands.evaluate_prior": "auto",
    "dexmani_warp.commands.pretrain": "auto",
    "dexmani_warp.human.dataset": None,
    "dexmani_warp.tasks.static_load": "cpu",
}
#: commands that take settings as dotted paths (--env): True where they build a whole task env, False where
#: they vary the physics only (sim.*)
ENV = {
    "dexmani_warp.commands.train": True,
    "dexmani_warp.benchmarks.suite": False,
    "bench/guidance.py": False,
    "bench/sim_profile.py": False,
    "bench/sim_throughput.py": False,
    "bench/contact_peaks.py": False,
    "dexmani_warp.tasks.static_load": False,
}
#: commands whose device default is already resolved to cuda / cpu when parsed
RESOLVED = {"bench/guidance.py", "bench/sim_profile.py", "bench/contact_peaks.py", "bench/guidance_signal.py"}
RESOLVED |= {"dexmani_warp.human.dataset"}


class _Parser(Exception):
    pass


def parser_of(target: str) -> argparse.ArgumentParser:
    """The parser a command builds: its ``parse_args`` (or ``main``) stopped where argparse would parse."""
    mod = load_script(target) if target.endswith(".py") else importlib.import_module(target)
    entry = next(getattr(mod, n) for n in ("parse_args", "main") if callable(getattr(mod, n, None)))

    def stop(self, *args, **kwargs):
        raise _Parser(self)

    with (
        mock.patch.object(argparse.ArgumentParser, "parse_args", stop),
        mock.patch.object(argparse.ArgumentParser, "parse_known_args", stop),
        pytest.raises(_Parser) as got,
    ):
        entry([])
    return got.value.args[0]


def _required(p: argparse.ArgumentParser) -> list[str]:
    """Arguments ``p`` requires: its positionals (the first choice, else a placeholder), its required flags
    and the first flag of each required group of alternatives."""

    def value(a: argparse.Action) -> list[str]:
        return [] if a.nargs == 0 else [str(a.choices[0]) if a.choices else "x"]

    out = [v for a in p._actions if not a.option_strings and a.nargs not in ("?", "*") for v in value(a)]
    for a in p._actions:
        if a.option_strings and a.required:
            out += [a.option_strings[0], *value(a)]
    for group in p._mutually_exclusive_groups:
        if group.required:
            first = group._group_actions[0]
            out += [first.option_strings[0], *value(first)]
    return out


@pytest.mark.parametrize("target", sorted(WORLD_COUNT))
def test_world_count_is_num_envs_and_the_older_name_an_alias(target):
    p = parser_of(target)
    opts = p._option_string_actions
    action = opts["--num-envs"]
    assert action.dest == "num_envs" and action.help.startswith(NUM_ENVS_HELP), action.help
    for old in WORLD_COUNT[target]:
        assert opts[old] is action
    for flag in ("--num-envs", *WORLD_COUNT[target]):
        assert p.parse_args([*_required(p), flag, "7"]).num_envs == 7
    default = p.parse_args(_required(p)).num_envs
    assert default == action.default and (default is None or f"(default {default})" in action.help)


@pytest.mark.parametrize("target", sorted(DEVICE))
def test_device_has_the_shared_help_and_its_default(target):
    p = parser_of(target)
    action = p._option_string_actions["--device"]
    assert action.help.startswith(DEVICE_HELP), action.help
    want = cuda_when_available() if target in RESOLVED else DEVICE[target]
    assert action.default == want and p.parse_args([*_required(p), "--device", "cuda:1"]).device == "cuda:1"
    if DEVICE[target] is None:
        assert "(default: cuda when available)" in action.help


@pytest.mark.parametrize("target", sorted(ENV))
def test_env_takes_dotted_paths_and_refuses_the_earlier_sim_flag(target, capsys):
    p = parser_of(target)
    action = p._option_string_actions["--env"]
    assert action.help.startswith(ENV_HELP) and ("TaskCfg" in action.help) == ENV[target], action.help
    req = _required(p)
    assert p.parse_args(req).env == []
    assert p.parse_args([*req, "--env", "sim.dt=1/120", "--env", "sim.njmax=9"]).env == [
        "sim.dt=1/120",
        "sim.njmax=9",
    ]  # repeated: both kept
    with pytest.raises(SystemExit):
        p.parse_args([*req, "--sim", "dt=1/120", "njmax=9"])
    err = capsys.readouterr().err
    assert "--sim is now --env sim.FIELD=VALUE: write --env sim.dt=1/120 sim.njmax=9" in err
    assert "--sim" not in p.format_help()


def test_sim_fields_are_the_sim_entries_without_their_prefix():
    assert sim_fields(["sim.dt=1/120", "sim.njmax=9"]) == ["dt=1/120", "njmax=9"]
    with pytest.raises(ValueError, match="--env reset.joint_noise=0.3: this command takes sim.. only"):
        sim_fields(["sim.dt=1/120", "reset.joint_noise=0.3"])
    p = argparse.ArgumentParser()
    add_env_overrides(p)
    assert p.parse_args(["--env", "a=1", "b=2", "--env", "c=3"]).env == ["a=1", "b=2", "c=3"]


def test_no_command_declares_the_common_flags_itself():
    """--device, --num-envs and the world count's older names, --seed, --out and --env come from
    dexmani_warp.cli only."""
    common = {"--device", "--num-envs", "--envs", "--worlds", "--seed", "--out", "--env", "--sim"}
    found = []
    for folder in ("dexmani_warp", "kernels", "tasks", "train", "bench"):
        for f in sorted((ROOT / folder).rglob("*.py")):
            if f.name == "cli.py" and f.parent.name == "dexmani_warp":
                continue
            for n in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
                if isinstance(n, ast.Call) and getattr(n.func, "attr", None) == "add_argument":
                    flags = {a.value for a in n.args if isinstance(a, ast.Constant)} & common
                    found += [f"{f.relative_to(ROOT)}: {flag}" for flag in sorted(flags)]
    # vendor.py's and synth.py's --seed are defaults of their own config (d.seed) or a download's
    allowed = {"dexmani_warp/hands/vendor.py: --seed", "dexmani_warp/human/synth.py: --seed"}
    assert set(found) <= allowed, sorted(set(found) - allowed)


def test_the_helpers_declare_one_name_help_and_default():
    p = argparse.ArgumentParser()
    add_device(p)
    add_num_envs(p, 64, "side by side", aliases=("--envs", "--worlds"))
    add_seed(p, 1000, "of the env")
    a = p.parse_args([])
    assert (a.device, a.num_envs, a.seed) == (None, 64, 1000)
    assert p.parse_args(["--worlds", "3"]).num_envs == 3 == p.parse_args(["--envs", "3"]).num_envs
    helps = {a.dest: a.help for a in p._actions}
    assert helps["device"] == "cpu | cuda | cuda:N (default: cuda when available)"
    assert helps["num_envs"] == "parallel worlds side by side (default 64)"
    assert helps["seed"] == "seed of the env (default 1000)"
    q = argparse.ArgumentParser()
    add_device(q, "auto", help_extra="torchrun: cuda:LOCAL_RANK")
    assert q.parse_args([]).device == "auto"
    assert q._option_string_actions["--device"].help == (
        "cpu | cuda | cuda:N | auto (default auto: cuda when available); torchrun: cuda:LOCAL_RANK"
    )
    r = argparse.ArgumentParser()
    add_device(r, resolve=True)
    assert r.parse_args([]).device == cuda_when_available()
    o = argparse.ArgumentParser()
    add_out(o, "the page", pathlib.Path("docs/x.md"), type=pathlib.Path)
    assert o.parse_args([]).out == pathlib.Path("docs/x.md") and o.parse_args(["--out", "y"]).out.name == "y"
    assert o._option_string_actions["--out"].help == "output: the page (default: docs/x.md)"
    w = argparse.ArgumentParser()
    add_out(w, "run folder", required=True)
    with pytest.raises(SystemExit):
        w.parse_args([])
    assert w._option_string_actions["--out"].help == "output: run folder"

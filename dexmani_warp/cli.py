"""What every command shares: one-line errors, quiet start-up and the common flags.

Every ``__main__`` of the project ends in ``sys.exit(run_main(main))``. An exception that escapes ``main``
is printed as ``<prog>: error: <first line of its message>`` on stderr and the exit status is 1;
``--debug`` anywhere on the command line (or ``DEXMANI_DEBUG=1``) shows the full traceback instead. The
project's errors already name the file, field or value (``RecordingFormatError``, manifest and prior
readers, ``read_checkpoint``), so the one line is enough to act on. ``SystemExit`` (argparse, explicit
refusals) passes through unchanged; Ctrl-C exits with 130 and the word "interrupted".

The flags several commands take are declared here, each with one name, one help text and one default:
``add_device`` (``--device``), ``add_num_envs`` (``--num-envs``, the world count; a command's older name
stays an alias), ``add_seed`` (``--seed``), ``add_out`` (``--out``, where the command writes) and
``add_env_overrides`` (``--env``, settings as dotted paths into the config dataclasses: ``sim.dt=1/120``,
``reset.joint_noise=0.3``, ``ppo.gamma=0.96``; the one override vocabulary of training, evaluation and the
benchmarks).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Callable, Sequence

DEBUG_FLAG = "--debug"
#: the start of every ``--device`` help text
DEVICE_HELP = "cpu | cuda | cuda:N"
#: the start of every ``--num-envs`` help text
NUM_ENVS_HELP = "parallel worlds"
#: the start of every ``--out`` help text
OUT_HELP = "output:"
#: the start of every ``--env`` help text
ENV_HELP = "settings as dotted paths PATH=VALUE"
#: what ``--env`` takes where a command builds a whole task env (tasks/cfg.py ``task_overrides``)
ALL_PATHS = (
    "TaskCfg fields, sim.* (SimCfg), reset.*, obs.*, reward.* (the task's reward config), ppo.* (PPOCfg), "
    "guidance.* (GuidanceConfig); later entries win"
)
SIM_PREFIX = "sim."


def _join(text: str, extra: str) -> str:
    return f"{text}; {extra}" if extra else text


def cuda_when_available() -> str:
    """``"cuda"`` when torch sees a GPU, else ``"cpu"``."""
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


def add_device(
    parser: argparse.ArgumentParser,
    default: str | None = None,
    *,
    resolve: bool = False,
    help_extra: str = "",
) -> None:
    """Declare ``--device`` (cpu | cuda | cuda:N).

    ``default=None``: the command picks CUDA when available (the parsed value is None, or with ``resolve``
    already ``"cuda"`` / ``"cpu"``); ``"auto"``: the value ``auto`` means the same; another string is the
    command's own default (e.g. ``"cpu"``). ``help_extra`` is appended to the shared help text.
    """
    if default is None:
        choices, when = DEVICE_HELP, "default: cuda when available"
        default = cuda_when_available() if resolve else None
    elif default == "auto":
        choices, when = f"{DEVICE_HELP} | auto", "default auto: cuda when available"
    else:
        choices, when = DEVICE_HELP, f"default: {default}"
    help_text = f"{choices} ({when})"
    parser.add_argument("--device", default=default, help=_join(help_text, help_extra))


def add_num_envs(
    parser: argparse.ArgumentParser,
    default: int | None,
    help_extra: str = "",
    aliases: Sequence[str] = (),
) -> None:
    """Declare ``--num-envs`` (dest ``num_envs``): the world count, with a command's older names as
    ``aliases`` (``("--envs",)``). ``help_extra`` follows "parallel worlds" in the help ("per process");
    an int ``default`` is shown after it, for ``None`` ``help_extra`` says what the command does then."""
    text = f"{NUM_ENVS_HELP} {help_extra}" if help_extra else NUM_ENVS_HELP
    if default is not None:
        text += f" (default {default})"
    parser.add_argument(
        "--num-envs", *aliases, dest="num_envs", type=int, default=default, metavar="N", help=text
    )


def add_seed(parser: argparse.ArgumentParser, default: int = 0, help_extra: str = "") -> None:
    """Declare ``--seed``: an int seed (default 0); ``help_extra`` says what it seeds."""
    text = f"seed {help_extra}" if help_extra else "seed"
    parser.add_argument("--seed", type=int, default=default, help=f"{text} (default {default})")


def add_out(
    parser: argparse.ArgumentParser, what: str, default=None, *, required: bool = False, type=str
) -> None:
    """Declare ``--out``: where the command writes (``what``: the file or folder and, where ``default`` is
    None, what the command does without it). A non-None ``default`` is shown after ``what``."""
    text = f"{OUT_HELP} {what}"
    if default is not None and not required:
        text += f" (default: {default})"
    parser.add_argument("--out", type=type, default=default, required=required, help=text)


class _RenamedToEnv(argparse.Action):
    """``--sim FIELD=VALUE`` (a flag CHANGELOG.md lists as renamed): an error that spells what was typed as
    ``--env sim.FIELD=VALUE``."""

    def __call__(self, parser, namespace, values, option_string=None):
        typed = " ".join(SIM_PREFIX + v for v in values) or "sim.FIELD=VALUE"
        parser.error(f"{option_string} is now --env {SIM_PREFIX}FIELD=VALUE: write --env {typed}")


def add_env_overrides(
    parser: argparse.ArgumentParser, paths: str = ALL_PATHS, example: str = "sim.dt=1/120"
) -> None:
    """Declare ``--env PATH=VALUE ...`` (dest ``env``, a list of strings): the command's settings as dotted
    paths into the config dataclasses. ``paths`` says which paths the command takes (``SIM_PATHS`` for a
    physics benchmark: ``sim_fields`` reads them). ``--sim`` is refused with the new spelling."""
    parser.add_argument(
        "--env",
        nargs="*",
        action="extend",  # --env a=1 --env b=2 keeps both
        default=[],
        metavar="PATH=VALUE",
        help=f"{ENV_HELP}: {paths}; e.g. --env {example}",
    )
    parser.add_argument(
        "--sim", nargs="*", action=_RenamedToEnv, default=argparse.SUPPRESS, help=argparse.SUPPRESS
    )


#: what ``--env`` takes in a command that varies the physics only
SIM_PATHS = "sim.* only (SimCfg fields)"


def sim_fields(entries: Sequence[str]) -> list[str]:
    """The SimCfg ``FIELD=VALUE`` strings of ``--env sim.FIELD=VALUE`` entries, in order; a ValueError
    naming an entry that is not a ``sim.*`` path (a physics benchmark varies nothing else)."""
    out = []
    for entry in entries:
        if not entry.startswith(SIM_PREFIX):
            raise ValueError(f"--env {entry}: this command takes {SIM_PATHS}, e.g. --env sim.njmax=200")
        out.append(entry[len(SIM_PREFIX) :])
    return out


def add_verbose_flag(parser: argparse.ArgumentParser) -> None:
    """Declare ``--verbose``: the start-up lines ``quiet_startup`` keeps off by default."""
    parser.add_argument(
        "--verbose",
        action="store_true",
        help="show Warp's start-up and kernel-cache lines, its CUDA-driver warning and the networks rsl_rl "
        "prints",
    )


def quiet_startup(verbose: bool = False) -> None:
    """Start Warp quietly unless ``verbose``: its greeting and kernel-cache ("Module ... load") lines are
    INFO logs (the level is raised to WARNING) and its "could not find the CUDA driver" warning comes from C
    during ``wp.init`` (stderr is muted for that call only). Call it first in a command's ``main``."""
    import warp as wp

    if verbose:
        return
    wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def add_debug_flag(parser: argparse.ArgumentParser) -> None:
    """Declare ``--debug`` so that ``--help`` lists it (``run_main`` reads and removes it)."""
    parser.add_argument(DEBUG_FLAG, action="store_true", help="show the full traceback of an error")


_PXR_ERROR = re.compile(r"Error in '[^']*' at line \d+ in file [^:]* : '(.*?)'\s*(?=Error in '|\Z)", re.S)


def one_line(err: BaseException) -> str:
    """The first line of ``err``'s message; the type name is kept unless it is a plain value/OS error.

    USD (pxr) errors, several ``Error in '<C++ function>' ... : '<message>'`` lines, become their messages
    joined by "; " (they name the file and the line of a malformed ``.usda``).
    """
    pxr = [" ".join(m.group(1).split()) for m in _PXR_ERROR.finditer(str(err))]
    if pxr:
        return "; ".join(pxr)
    lines = str(err).strip().splitlines()
    msg = lines[0] if lines else ""
    if isinstance(err, (ValueError, OSError)) and msg:
        return msg
    return f"{type(err).__name__}: {msg}" if msg else type(err).__name__


def run_main(main: Callable[[list[str]], int | None], argv: Sequence[str] | None = None) -> int:
    """``main(argv)`` with one-line errors; returns the exit status (``sys.exit(run_main(main))``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = DEBUG_FLAG in argv or os.environ.get("DEXMANI_DEBUG") == "1"
    argv = [a for a in argv if a != DEBUG_FLAG]
    prog = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "dexmani_warp"
    try:
        return int(main(argv) or 0)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # noqa: BLE001 - every error becomes one line; --debug re-raises it
        if debug:
            raise
        print(f"{prog}: error: {one_line(err)} (--debug shows the traceback)", file=sys.stderr)
        return 1

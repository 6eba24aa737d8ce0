"""Train a rotation policy with any method (PPO, VT, VTM, VTA, VTA-E, DexMani) and evaluate it.

    python train/run.py --task faucet --hand xhand                          # DexMani with the shipped prior
    python train/run.py --method dexmani --guidance zero                    # an ablation of the guidance
    python train/run.py --method vta --prior runs/prior/vta/frozen.pt       # a baseline with a given prior
    python train/run.py                                                      # no GPU: small CPU configuration
    python train/run.py --out runs/cap_leap --resume --max-minutes 8        # continue a run (same curve)
    torchrun --nproc_per_node=G train/run.py ...                            # G processes, --num-envs each

Flow (``main``): parse args -> plan (method, prior, preset, folder) -> preflight (output folder, resume
checkpoint, --sim, hand, object manifests and USD files of every split the run loads, frozen prior; each
failure one line) -> claim the run folder -> build env, method wrapper and runner
(``dexmani_warp.rl.build``) -> learn in chunks (checkpoint + curve after each) -> evaluate seen/unseen
through the same wrapper.

Outputs in --out: ``checkpoint.pt`` (latest, atomic, after every --save-every iterations; it records the
whole configuration, so ``train/export.py`` needs only the file), TensorBoard events,
``curve.csv``/``curve.json`` (env-steps over all ranks, success rate and mean angle reached over the
episodes that ended in each chunk, empty where none ended), ``eval.json``, ``rollout.mp4`` (--video). An
existing run folder is refused unless --resume (continue it; ``--iterations N`` then means N *more*
iterations) or --overwrite (replace it); a run that stops before its first checkpoint leaves no folder
behind. Under torchrun only rank 0 writes files; the checkpoint does not depend on the process count.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from dexmani_warp.atomic import atomic_write_bytes
from dexmani_warp.cli import (
    add_debug_flag,
    add_device,
    add_num_envs,
    add_seed,
    add_verbose_flag,
    quiet_startup,
    run_main,
)
from dexmani_warp.dist_info import DistInfo
from dexmani_warp.registry import guided_methods, method_names, method_spec, task_names, task_spec
from dexmani_warp.rl.build import BuildCfg, Built, build, make_task_env, wrap_eval_env
from dexmani_warp.runs import (
    QUEUE_FILES,
    OutputError,
    check_output,
    check_writable,
    claim_output,
    write_curve,
)

GUIDANCE_MODES = ("energy", "zero", "shuffled", "greedy-m")  # = dexmani_warp.rl.guidance.MODES
DEFAULT_METHOD = "dexmani"
#: what makes a run folder: the product worth keeping, and the files that mark one for --overwrite
# the experiment queue writes QUEUE_FILES into a run folder before it starts this command there
RUN_FILES = dict(
    product="checkpoint.pt",
    markers=("curve.json", "curve.csv", "eval.json", "events.out.tfevents.*"),
    keep=QUEUE_FILES,
)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", choices=task_names(), default="cap")
    p.add_argument("--hand", default="leap", help="leap | allegro | shadow | xhand | path to a hand .usda")
    p.add_argument(
        "--method",
        choices=method_names(),
        default=None,
        help=f"training method (default: {DEFAULT_METHOD}; without --method and without its shipped prior "
        "the run falls back to ppo and says so)",
    )
    p.add_argument(
        "--guidance",
        choices=GUIDANCE_MODES,
        default=None,
        help=f"bias of the residual methods {' / '.join(guided_methods())} (default: energy; an error for "
        "other methods)",
    )
    p.add_argument(
        "--prior",
        default=None,
        help="frozen prior .pt (default: dexmani_warp/prior/pretrained/<variant>.pt; not used by ppo)",
    )
    p.add_argument(
        "--preset",
        choices=("paper", "throughput", "cpu"),
        default=None,
        help="PPO preset (default: throughput on GPU, cpu without one)",
    )
    add_num_envs(p, None, "per process (default: the preset's)")
    p.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="PPO iterations to run (default: 3 on CPU, 2000 on GPU); with --resume: this many more",
    )
    add_device(p, help_extra="torchrun: per rank")
    p.add_argument(
        "--out", default=None, help="run folder (default: runs/<task>_<hand>_<method>[-<guidance>])"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue from <out>/checkpoint.pt; --iterations then counts the iterations to add",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing run in --out (default: refuse it)"
    )
    p.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop training at a checkpoint before this many minutes since start (build included, eval not)",
    )
    p.add_argument(
        "--save-every", type=int, default=None, help="iterations per checkpoint (default: preset's)"
    )
    p.add_argument("--eval-envs", type=int, default=None, help="worlds per split in the final evaluation")
    p.add_argument("--no-eval", action="store_true", help="skip the final evaluation")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="after the quick evaluation, train/evaluate.py's protocol with this many episodes "
        "per object and --eval-seeds seeds (eval_<N>x<S>.json; default: 100 on a GPU, 0 = off on the CPU)",
    )
    p.add_argument("--eval-seeds", type=int, default=3, help="evaluation seeds of --eval-episodes (3)")
    p.add_argument(
        "--eval-policy",
        choices=["mean", "sample", "both"],
        default="both",
        help="evaluate the policy's mean action, actions sampled as in training, or both (default; briefly "
        "trained policies can rely on their exploration noise: docs/policy.md)",
    )
    p.add_argument(
        "--episode-length", type=int, default=None, help="control steps per episode (default: task's)"
    )
    p.add_argument(
        "--protocol",
        default="default",
        help="experiment protocol (tasks.cfg.PROTOCOLS): default | paper (no privileged critic, action noise "
        "0.05, reset joint noise 0.3 rad; docs/experiments.md); also used by the evaluation envs",
    )
    p.add_argument(
        "--env",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="task overrides after the protocol (TaskCfg fields, reset.*, obs.*), e.g. --env "
        "privileged_critic=false reset.joint_noise=0.3 obs.tactile_model=literal",
    )
    add_seed(p, 0, "of rank 0; torchrun rank r uses seed + r")
    p.add_argument(
        "--encode-every",
        type=int,
        default=1,
        help="control steps between frozen-encoder passes, rounded up to whole frames of the 30 Hz history "
        "(default 1 = z of every new frame, as in the paper)",
    )
    p.add_argument(
        "--compile-encoder",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="run the frozen encoder through torch.compile (falls back to eager with a warning); default: on "
        "CUDA (1.96x faster at 8192 envs on an H100, docs/benchmarks.md), off on CPU",
    )
    p.add_argument("--objects-root", default="", help="objects folder (default: assets_usd/objects)")
    p.add_argument(
        "--video",
        action="store_true",
        help="after training, record <out>/rollout.mp4: 4 worlds of the seen split, one episode "
        "(train/record.py)",
    )
    p.add_argument(
        "--sim",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="physics overrides (tasks.cfg.SimCfg fields), e.g. --sim collide_every=2 dt=1/120; "
        "also used by the evaluation envs",
    )
    add_verbose_flag(p)
    add_debug_flag(p)
    return p


def parse_args(argv=None) -> argparse.Namespace:
    return _parser().parse_args(argv)


def pretrain_command(variant: str) -> str:
    return (
        f"python train/pretrain.py --variant {variant} --data data/human --out runs/prior/{variant} "
        "--install-default"
    )


def resolve_method(args: argparse.Namespace) -> tuple[str, str, str | None]:
    """-> (method, guidance mode, prior path or None for ppo); a clear SystemExit on inconsistent flags.

    Without ``--method`` (and ``--prior``) a missing shipped DexMani prior falls back to ppo with a message.
    """
    from dexmani_warp.prior.frozen import default_prior_path

    method = args.method or DEFAULT_METHOD
    if args.guidance is not None and method not in guided_methods():
        raise SystemExit(
            f"--guidance {args.guidance}: only the residual methods {', '.join(guided_methods())} use a "
            f"guidance bias (got --method {method})"
        )
    guidance = args.guidance or "energy"
    variant = method_spec(method).prior
    if variant is None:
        if args.prior is not None:
            raise SystemExit(f"--prior {args.prior}: --method {method} uses no prior")
        return method, guidance, None
    if args.prior is not None:
        if not os.path.isfile(args.prior):
            raise SystemExit(f"--prior {args.prior}: no such file (a frozen prior of variant {variant!r})")
        return method, guidance, args.prior
    path = str(default_prior_path(variant))
    if os.path.isfile(path):
        return method, guidance, path
    if args.method is None:
        print(
            f"[run] NOTE: the shipped {variant} prior {path} does not exist yet, so this run falls back to "
            f"--method ppo. Make the prior with: {pretrain_command(variant)} (or pass --method/--prior)"
        )
        return "ppo", guidance, None
    raise SystemExit(
        f"--method {method}: needs the shipped {variant!r} prior at {path}, which does not exist. "
        f"Make it with: {pretrain_command(variant)} (or pass --prior PATH)"
    )


#: the settings a run records (BuildCfg field, its flag): ``--resume`` takes each from the checkpoint, and a
#: flag given on the command line that disagrees with the checkpoint is refused (the protocol's recorded
#: settings, ``protocol_settings``, have no flag and always come from the checkpoint)
RECORDED = (
    ("task", "--task"),
    ("hand", "--hand"),
    ("objects_root", "--objects-root"),
    ("method", "--method"),
    ("guidance", "--guidance"),
    ("prior", "--prior"),
    ("protocol", "--protocol"),
    ("env", "--env"),
    ("sim", "--sim"),
    ("num_envs", "--num-envs"),
    ("seed", "--seed"),
    ("preset", "--preset"),
    ("episode_length", "--episode-length"),
    ("encode_every", "--encode-every"),
)
PATH_SETTINGS = ("hand", "objects_root", "prior")  # compared as files: two spellings of one path agree


def given_flags(argv) -> set[str]:
    """The destinations of the flags on the command line ``argv`` (what the user chose, not a default)."""
    import contextlib

    p = _parser()
    for action in p._actions:
        action.default = argparse.SUPPRESS
    with contextlib.redirect_stdout(io.StringIO()):
        return set(vars(p.parse_args(argv)))


def _same_setting(field: str, before, now) -> bool:
    if field in PATH_SETTINGS and before and now:
        return os.path.realpath(str(before)) == os.path.realpath(str(now))
    if isinstance(before, (list, tuple)) or isinstance(now, (list, tuple)):
        return list(before or []) == list(now or [])
    return before == now


def _fmt_setting(value) -> str:
    if isinstance(value, (list, tuple)):
        return " ".join(map(str, value)) if value else "(none)"
    return "(none)" if value in (None, "") else str(value)


def resumed_cfg(ckpt: str, args: argparse.Namespace, given: set[str], **changes) -> BuildCfg:
    """The BuildCfg recorded in ``ckpt`` (``infos["build"]``), ``changes`` applied (device, compile).

    Every recorded setting (``RECORDED``) comes from the checkpoint; a flag in ``given`` whose value
    disagrees with it is a one-line SystemExit naming the setting and both values. A ``--prior`` whose
    recorded file no longer exists replaces it (a moved prior).
    """
    from dexmani_warp.rl.build import checkpoint_build_cfg
    from dexmani_warp.rl.runner import read_checkpoint

    try:
        infos = read_checkpoint(ckpt).get("infos") or {}
        saved = checkpoint_build_cfg(ckpt, infos)
    except (OSError, ValueError) as err:
        raise SystemExit(f"--resume: {err}") from None
    rec = saved.to_dict()
    rec["num_envs"] = saved.envs  # None = the preset's: compare worlds, not how they were asked for
    for field, flag in RECORDED:
        if field not in given:
            continue
        now = getattr(args, field)
        if field == "prior" and rec["prior"] and not os.path.isfile(rec["prior"]) and now:
            rec["prior"] = now  # the recorded file moved: the given one stands in (its variant is checked)
            continue
        if field == "guidance" and rec["method"] not in guided_methods():
            raise SystemExit(
                f"--resume: {ckpt} was trained with --method {rec['method']}, which uses no guidance; "
                f"the command line gives --guidance {now}"
            )
        if not _same_setting(field, rec[field], now):
            raise SystemExit(
                f"--resume: {ckpt} was trained with {flag} {_fmt_setting(rec[field])}, the command line "
                f"gives {flag} {_fmt_setting(now)} (leave {flag} out to continue with the checkpoint's, or "
                "start a new --out)"
            )
    return BuildCfg.from_dict(rec, **changes)


def atomic_write(path: str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a temp file in the same folder and os.replace."""
    atomic_write_bytes(path, data.encode() if isinstance(data, str) else data)


def make_runner_class(verbose: bool = False):
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    class Runner(DexOnPolicyRunner):
        """DexOnPolicyRunner (atomic, rank-0 saves) that saves only when run.py asks (``save_now``).

        rsl_rl's own save at the end of every ``learn`` call is skipped: run.py learns in chunks and writes
        one ``checkpoint.pt`` (with the curve) after each chunk instead of a ~60 MB file per chunk.
        """

        save_now = False
        quiet_init = not verbose

        def save(self, path: str, infos: dict | None = None) -> None:
            if self.save_now:
                super().save(path, infos)

    return Runner


@dataclass
class RunPlan:
    """Everything ``main`` decided before building anything (rank 0 prints it)."""

    args: argparse.Namespace
    dist: DistInfo
    cfg: BuildCfg  # what the policy depends on; stored in the checkpoint (infos["build"])
    iterations: int  # iterations to run now (with --resume: this many more)
    out: str
    tag: str  # method[-guidance], the run's name part

    @property
    def ckpt(self) -> str:
        return os.path.join(self.out, "checkpoint.pt")

    @property
    def main_rank(self) -> bool:
        return self.dist.rank == 0


def hand_label(hand: str) -> str:
    """A hand's name in run folders: the built-in name, or the file stem of a hand given as a path."""
    return os.path.splitext(os.path.basename(os.path.normpath(hand)))[0]


def plan_run(args: argparse.Namespace, dist: DistInfo, given: set[str] | frozenset = frozenset()) -> RunPlan:
    """Method, prior, device, preset and folder of this run (one SystemExit line on inconsistent flags).

    ``given``: the flags on the command line (``given_flags``). With ``--resume`` every recorded setting
    comes from the checkpoint (``resumed_cfg``) and ``args`` is updated to it.
    """
    rank = dist.rank
    device = dist.device(args.device)
    iterations = args.iterations if args.iterations is not None else (3 if device == "cpu" else 2000)
    compiled = args.compile_encoder if args.compile_encoder is not None else device.startswith("cuda")
    if args.resume:
        return _plan_resume(args, dist, given, device, iterations, compiled)
    method, guidance, prior_path = resolve_method(args) if rank == 0 else _quiet(resolve_method, args)
    preset = args.preset or ("cpu" if device == "cpu" else "throughput")
    tag = run_tag(method, guidance)
    cfg = BuildCfg(
        task=args.task,
        hand=args.hand,
        method=method,
        guidance=guidance if method in guided_methods() else "energy",
        prior=prior_path,
        preset=preset,
        num_envs=args.num_envs,
        device=device,
        seed=args.seed,
        encode_every=args.encode_every,
        compile_encoder=compiled,
        objects_root=args.objects_root,
        sim=list(args.sim),
        episode_length=args.episode_length,
        protocol=args.protocol,
        env=list(args.env),
        run_name=f"{args.task}_{hand_label(args.hand)}_{tag}",
    )
    out = args.out or os.path.join("runs", cfg.run_name)
    if device == "cpu" and args.preset is None and rank == 0:
        print(
            f"[run] no GPU: small CPU configuration (preset 'cpu', {cfg.envs} envs, {iterations} iterations);"
            " on a GPU machine the throughput preset runs instead"
        )
    return RunPlan(args, dist, cfg, iterations, out, tag)


def run_tag(method: str, guidance: str) -> str:
    """method[-guidance]: the method part of a run's default folder name."""
    return f"{method}-{guidance}" if method in guided_methods() and guidance != "energy" else method


def _plan_resume(args, dist, given, device: str, iterations: int, compiled: bool) -> RunPlan:
    """The plan of ``--resume``: the folder's checkpoint decides every recorded setting."""
    if args.out:
        out = args.out
    else:  # the folder a run of these flags was given by default
        method, guidance, _ = resolve_method(args) if dist.rank == 0 else _quiet(resolve_method, args)
        out = os.path.join("runs", f"{args.task}_{hand_label(args.hand)}_{run_tag(method, guidance)}")
    try:
        check_output(out, resume=True, overwrite=args.overwrite, **RUN_FILES)
    except OutputError as err:
        raise SystemExit(f"[run] {err}") from None
    ckpt = os.path.join(out, "checkpoint.pt")
    cfg = resumed_cfg(ckpt, args, given, device=device, compile_encoder=compiled)
    for field, _ in RECORDED:  # the checkpoint's settings are what this run trains with (and records)
        value = getattr(cfg, field)
        setattr(args, field, list(value) if isinstance(value, list) else value)
    if cfg.method not in guided_methods():
        args.guidance = None
    return RunPlan(args, dist, cfg, iterations, out, run_tag(cfg.method, cfg.guidance))


def preflight(plan: RunPlan):
    """The cheap checks, before any env is built; each failure is one SystemExit line naming the flag and the
    file or value: --iterations, --sim, the output folder (refused if it holds a run and neither --resume
    nor --overwrite is given; writable; with --resume the checkpoint was read in ``plan_run``), the hand and
    the object manifests and USD files of every split the run loads, the frozen prior (returned, loaded).
    """
    args, cfg = plan.args, plan.cfg
    if args.iterations is not None and args.iterations < 0:
        raise SystemExit(f"--iterations {args.iterations}: must be >= 0")
    if plan.main_rank:  # first: the commonest mistake (a rerun without --resume), before Warp is imported
        try:
            check_output(plan.out, resume=args.resume, overwrite=args.overwrite, **RUN_FILES)
            check_writable(plan.out)
        except OutputError as err:
            raise SystemExit(f"[run] {err}") from None
    try:
        cfg.env_overrides()  # parses --sim
        if method_spec(cfg.method).guided:
            cfg.guidance_cfg()  # parses the guidance.* entries
    except ValueError as err:
        raise SystemExit(f"[run] {err}") from None
    check_assets(cfg, ("seen",) if args.no_eval else ("seen", "unseen"))  # the splits this run loads
    return load_prior(cfg)


def load_prior(cfg: BuildCfg):
    """The frozen prior of ``cfg`` on its device (None for ppo); a SystemExit line if it cannot be used."""
    if method_spec(cfg.method).prior is None:
        return None
    from dexmani_warp.prior.frozen import load_frozen_prior

    try:
        return load_frozen_prior(cfg.prior, expect_variant=method_spec(cfg.method).prior, device=cfg.device)
    except (OSError, ValueError) as err:
        raise SystemExit(f"[run] --prior: {err}") from None


def check_assets(cfg: BuildCfg, splits: tuple[str, ...]) -> None:
    """The hand and the objects of ``splits`` can be read: manifests, and every USD file they name.

    A SystemExit line names the flag, the file and what is wrong (a malformed ``.usda``: its line).
    """
    from pxr import Usd

    from dexmani_warp.cli import one_line
    from dexmani_warp.hands import load_hand
    from dexmani_warp.objects.loader import load_manifest

    try:
        load_hand(cfg.hand)
    except Exception as err:  # noqa: BLE001 - missing file, malformed USD (pxr), missing metadata
        raise SystemExit(f"[run] --hand {cfg.hand}: {one_line(err)}") from None
    root = cfg.objects_root or None
    where = f"--objects-root {root}" if root else "the shipped objects"
    for split in splits:
        try:
            entries = load_manifest(task_spec(cfg.task).objects, split, root)
        except (OSError, ValueError) as err:
            fix = (
                f"; write them with: python -m dexmani_warp.objects.build --out {root} --no-docs, or add "
                f"meshes with: python -m dexmani_warp.objects.add MESH --task {cfg.task} --split {split} "
                f"--objects-root {root}"
                if root and isinstance(err, FileNotFoundError)
                else ""
            )
            raise SystemExit(f"[run] {where}: {cfg.task}/{split}: {one_line(err)}{fix}") from None
        for e in entries:
            try:
                if Usd.Stage.Open(str(e.usd_path)) is None:
                    raise ValueError(f"{e.usd_path}: cannot open as USD")
            except Exception as err:  # noqa: BLE001 - pxr raises its own error type
                raise SystemExit(f"[run] {where}: object {e.name!r}: {one_line(err)}") from None


def resume_state(runner, plan: RunPlan) -> tuple[list[dict], int]:
    """(curve so far, next iteration) from ``plan.ckpt``, loaded into ``runner``."""
    try:
        infos = runner.load(plan.ckpt, map_location=plan.cfg.device) or {}
    except RuntimeError as err:  # networks of another shape: the checkpoint does not belong to this build
        first = (str(err).strip().splitlines() or [""])[0]
        msg = f"[run] --resume: {plan.ckpt}: its networks do not fit {plan.cfg.run_name} ({first})"
        raise SystemExit(msg) from None
    curve, next_it = infos.get("curve", []), int(infos.get("next_iter", 0))
    runner.current_learning_iteration = next_it
    if plan.main_rank:
        print(
            f"[run] resumed {plan.ckpt} at iteration {next_it} ({len(curve)} curve points, saved by "
            f"{infos.get('world_size', 1)} process(es), now {plan.dist.world_size}); "
            f"--iterations {plan.iterations} more"
        )
    return curve, next_it


def curve_row(prev: dict | None, iteration: int, steps: int, stats: dict, minutes: float) -> dict:
    """One curve.csv row for the chunk that ended at ``iteration`` (``stats``: the env's episode totals).

    Success rate and mean angle are over the episodes that ended in the chunk; None (an empty CSV cell, a
    gap in the plot) when none ended.
    """
    prev = prev or {"env_steps": 0, "minutes": 0.0}
    eps = stats["episodes"]
    return {
        "iteration": iteration,
        "env_steps": prev["env_steps"] + steps,
        "episodes": int(eps),
        "success_rate": stats["successes"] / eps if eps else None,
        "mean_angle": stats["angle"] / eps if eps else None,
        "exploded": int(stats["exploded"]),
        "row_overflow": int(stats["row_overflow"]),  # (world, control step) pairs past SimCfg.njmax
        "rows_peak": int(stats["rows_peak"]),  # most constraint rows of a world at a control step's end
        # most contacts per world of one collision pass (pooled), control steps past the contact buffer
        "contacts_peak": round(stats["contacts_peak"], 2),
        "contact_overflow": int(stats["contact_overflow"]),
        # sensed contacts on fingers with no true contact, per such finger-step (ObsCfg's sensor model)
        "phantom_rate": round(stats["tactile_phantom"] / max(stats["tactile_free"], 1.0), 5),
        # sensed contacts per state (world-step) and the share of states with >= 2 of them
        "contacts_per_state": _ratio(stats, "tactile_sum"),
        "two_contact_share": _ratio(stats, "tactile_two"),
        "minutes": prev["minutes"] + minutes,
    }


def _ratio(stats: dict, key: str) -> float | None:
    """``stats[key]`` per state of the chunk (None where the env does not count states)."""
    states = stats.get("states", 0.0)
    return round(stats[key] / states, 4) if states else None


def save_chunk(plan: RunPlan, runner, curve: list[dict], next_it: int) -> None:
    """TensorBoard curve scalars, curve.json/.csv and checkpoint.pt (rank 0; all atomic)."""
    row = curve[-1]
    w = runner.logger.writer
    if w is not None:
        stats = ("exploded", "row_overflow", "rows_peak", "contacts_peak", "contact_overflow")
        for k in ("success_rate", "mean_angle", *stats):
            if row[k] is not None:  # no point where no episode ended
                w.add_scalar(f"Curve/{k}", row[k], row["env_steps"])
    write_curve(plan.out, curve)
    cfg = plan.cfg
    infos = {"curve": curve, "next_iter": next_it, "args": vars(plan.args), "method": cfg.method}
    infos.update(guidance=cfg.guidance, world_size=plan.dist.world_size, build=cfg.to_dict())
    runner.save_now = True
    runner.save(plan.ckpt, infos)
    runner.save_now = False


def train(plan: RunPlan, built: Built, curve: list[dict], next_it: int, t_start: float) -> list[dict]:
    """Learn ``plan.iterations`` more iterations in chunks, checkpoint + curve after each."""
    from tqdm import tqdm

    args, dist, runner = plan.args, plan.dist, built.runner
    preset = plan.cfg.ppo()
    steps_per_it = dist.world_size * plan.cfg.envs * preset.num_steps_per_env  # env steps of all ranks
    chunk = args.save_every or preset.save_interval
    first_chunk = min(chunk, 5) if args.max_minutes is not None else chunk  # a quick first timing estimate
    t0, start_it, end_it = time.time(), next_it, next_it + plan.iterations
    bar = tqdm(total=plan.iterations, desc="train", unit="it", disable=not plan.main_rank)
    # rsl_rl's printout counts this command's iterations and every env-step of the run, as the bar does
    runner.set_span(start_it, end_it, curve[-1]["env_steps"] if curve else 0)
    first = not args.resume
    while next_it < end_it:
        n = min(first_chunk if next_it == start_it else chunk, end_it - next_it)
        if args.max_minutes is not None:
            left = args.max_minutes * 60 - (time.time() - t_start)
            if next_it > start_it:  # time per iteration known after the first chunk
                n = min(n, int(left / max((time.time() - t0) / (next_it - start_it), 1e-6)))
            n = 0 if left <= 0 else n
        n = _from_rank0(n, plan.cfg.device, dist.is_distributed)
        if n <= 0:
            if plan.main_rank:
                print(f"[run] --max-minutes {args.max_minutes} reached at iteration {next_it}")
            break
        t_chunk = time.time()
        runner.learn(n, init_at_random_ep_len=first)
        first = False
        next_it += n
        runner.current_learning_iteration = next_it
        stats = _all_sum(built.env.pop_episode_stats(), plan.cfg.device, dist.is_distributed)
        row = curve_row(
            curve[-1] if curve else None, next_it, n * steps_per_it, stats, (time.time() - t_chunk) / 60
        )
        curve.append(row)
        bar.update(n)
        bar.set_postfix(sr=_fmt(row["success_rate"]), angle=_fmt(row["mean_angle"]))
        if plan.main_rank:
            save_chunk(plan, runner, curve, next_it)
    bar.close()
    runner.close_logging()  # the run's one TensorBoard file, opened by the first chunk
    return curve


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


@torch.inference_mode()
def evaluate(policy, built: Built, split: str, num_envs: int, seed: int) -> dict:
    """Success rate and mean angle reached over the first episode of each of ``num_envs`` worlds.

    The split's env is stepped through the training env's method wrapper (encoder, manip, guidance).
    """
    from tqdm import tqdm

    env = make_task_env(built.cfg, num_envs, split=split, seed=seed)
    step_env = wrap_eval_env(built.train_env, env)
    device = built.cfg.device
    obs = step_env.get_observations()
    done_once = torch.zeros(num_envs, dtype=torch.bool, device=device)
    success = torch.zeros(num_envs, dtype=torch.bool, device=device)
    angle = torch.zeros(num_envs, device=device)
    for _ in tqdm(range(env.max_episode_length), desc=f"eval {split}", leave=False):
        obs, _, dones, _ = step_env.step(policy(obs))
        ended = dones.bool() & ~done_once
        success |= ended & env.last_success
        angle = torch.where(ended, env.last_episode_angle, angle)
        done_once |= ended
        if bool(done_once.all()):
            break
    per_obj = {}
    for k, name in enumerate(env.scene.object_names):
        sel = env.world_object == k
        per_obj[name] = float(success[sel].float().mean())
    return {
        "split": split,
        "episodes": int(done_once.sum()),
        "success_rate": float(success.float().mean()),
        "mean_angle": float(angle.mean()),
        "per_object": per_obj,
    }


#: fewer evaluation episodes per split than this and a success rate says little (one episode = 1/N)
FEW_EPISODES = 50


def evaluate_run(plan: RunPlan, built: Built) -> dict:
    """eval.json: seen / unseen with the mean action and / or sampled actions (``--eval-policy``)."""
    args = plan.args
    policy = built.runner.get_inference_policy(device=plan.cfg.device)
    n_eval = args.eval_envs or (4 if plan.cfg.device == "cpu" else 256)
    modes = ["mean", "sample"] if args.eval_policy == "both" else [args.eval_policy]
    results = {}
    for mode in modes:
        act = policy if mode == "mean" else (lambda o: policy(o, stochastic_output=True))
        for s in ("seen", "unseen"):
            key = s if mode == "mean" else f"{s}_sampled"
            results[key] = evaluate(act, built, s, n_eval, seed=args.seed + 1000)
            results[key]["policy"] = mode
    cfg = plan.cfg
    results["method"] = {
        "method": cfg.method,
        "guidance": cfg.guidance if cfg.method in guided_methods() else None,
        "prior": cfg.prior,
    }
    atomic_write(os.path.join(plan.out, "eval.json"), json.dumps(results, indent=1))
    for key, r in results.items():
        if key != "method":
            print(
                f"[eval] {r['split']} ({r['policy']} action): success rate {r['success_rate']:.3f} "
                f"mean angle {r['mean_angle']:.2f} rad over {r['episodes']} episodes"
            )
    if n_eval < FEW_EPISODES:
        print(
            f"[eval] NOTE: {n_eval} episodes per split: one episode moves a success rate by 1/{n_eval}, too "
            f"few to compare methods (a smoke test; --eval-envs {4 * FEW_EPISODES} on a GPU)"
        )
    return results


def protocol_evaluation(plan: RunPlan) -> dict | None:
    """train/evaluate.py on the run's checkpoint: exact episodes per object over several seeds, TCI / LDLJ /
    SPARC (``--eval-episodes``, ``--eval-seeds``); None when off."""
    args, device = plan.args, plan.cfg.device
    episodes = args.eval_episodes if args.eval_episodes is not None else (0 if device == "cpu" else 100)
    if episodes <= 0:
        return None
    import importlib.util

    here = Path(__file__).with_name("evaluate.py")
    spec = importlib.util.spec_from_file_location("dexmani_train_evaluate", here)
    ev = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = ev  # dataclasses resolve their module by name
    spec.loader.exec_module(ev)
    policy = {"both": "both", "mean": "mean", "sample": "sample"}[args.eval_policy]
    # the run folder was claimed for this run (new, --resume or --overwrite): its evaluation is replaced
    cfg = ev.EvalConfig(
        episodes_per_object=episodes, seeds=args.eval_seeds, policy=policy, device=device, overwrite=True
    )
    report = ev.evaluate_run(plan.out, cfg)
    for line in ev.summary_lines(report):
        print(line)
    return report


def _all_sum(stats: dict[str, float], device: str, distributed: bool) -> dict[str, float]:
    """Episode totals summed over all ranks, peaks (``*_peak``) their maximum (identity in one process)."""
    if not distributed:
        return stats
    out = {}
    for op, keys in (
        (torch.distributed.ReduceOp.SUM, [k for k in sorted(stats) if not k.endswith("_peak")]),
        (torch.distributed.ReduceOp.MAX, [k for k in sorted(stats) if k.endswith("_peak")]),
    ):
        if keys:
            t = torch.tensor([stats[k] for k in keys], dtype=torch.float64, device=device)
            torch.distributed.all_reduce(t, op=op)
            out.update(zip(keys, t.tolist(), strict=True))
    return out


def _from_rank0(n: int, device: str, distributed: bool) -> int:
    """Rank 0's chunk length on every rank (ranks must run the same number of iterations)."""
    if not distributed:
        return n
    t = torch.tensor([n], dtype=torch.int64, device=device)
    torch.distributed.broadcast(t, src=0)
    return int(t.item())


def main(argv=None) -> int:
    args = parse_args(argv)
    quiet_startup(args.verbose)
    t_start = time.time()  # --max-minutes counts from here (env build and kernel compile included)
    torch.set_num_threads(1)
    # torchrun: rank / world size; files from rank 0 only
    plan = plan_run(args, DistInfo.from_env(), given_flags(argv))
    prior = preflight(plan)
    rank, cfg = plan.dist.rank, plan.cfg
    claim = claim_output(
        plan.out, resume=args.resume, overwrite=args.overwrite, active=plan.main_rank, **RUN_FILES
    )
    try:
        with claim:
            if plan.main_rank:
                print(
                    f"[run] task={cfg.task} hand={cfg.hand} method={plan.tag} prior={cfg.prior} "
                    f"device={cfg.device} envs={cfg.envs} per process x {plan.dist.world_size} process(es) "
                    f"out={plan.out}"
                )
            torch.manual_seed(args.seed + rank)
            env = make_task_env(cfg, seed=args.seed + rank)
            log_dir = plan.out if plan.main_rank else None
            runner_cls = make_runner_class(args.verbose)
            built = build(cfg, env=env, prior=prior, log_dir=log_dir, runner_cls=runner_cls)
            curve, next_it = resume_state(built.runner, plan) if args.resume else ([], 0)
            train(plan, built, curve, next_it, t_start)
            if plan.dist.is_distributed:
                torch.distributed.destroy_process_group()  # rank 0 evaluates alone
            if plan.main_rank and args.video:
                record_video(plan, built)
            if plan.main_rank and not args.no_eval:
                evaluate_run(plan, built)
                protocol_evaluation(plan)
    except OutputError as err:
        raise SystemExit(f"[run] {err}") from None
    if plan.main_rank:
        kept = os.path.isdir(plan.out)
        print(f"[run] outputs in {plan.out}" if kept else "[run] no iteration ran: nothing written")
    return 0


def record_video(plan: RunPlan, built: Built) -> dict:
    """``--video``: <out>/rollout.mp4 of the trained policy (4 worlds of the seen split, one episode, the
    evaluation's seed), by train/record.py."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "dexmani_train_record", os.path.join(os.path.dirname(os.path.abspath(__file__)), "record.py")
    )
    record = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # (its dataclasses look it up)
    spec.loader.exec_module(record)
    policy = built.runner.get_inference_policy(device=plan.cfg.device)
    path = os.path.join(plan.out, "rollout.mp4")
    res = record.record_built(policy, built, path, seed=plan.args.seed + 1000)
    ok, n = sum(res["successes"]), len(res["successes"])
    print(f"[run] video: {res['path']} ({res['frames']} frames, {ok}/{n} worlds reached the goal)")
    return res


def _quiet(fn, *a):
    """Run ``fn`` with stdout silenced (ranks > 0 repeat rank 0's decisions without repeating its notes)."""
    import contextlib

    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*a)


if __name__ == "__main__":
    sys.exit(run_main(main))

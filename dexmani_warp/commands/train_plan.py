"""The plan of a training run, decided before anything is built: method, prior, preset, run folder.

``_parser`` (the flags of ``dexmani-train`` / ``train/run.py``), ``resolve_method`` (method, guidance and
prior, with the fallback to ppo where the shipped prior is missing), ``plan_run`` (a ``RunPlan``; with
``--resume`` every recorded setting comes from the checkpoint, ``resumed_cfg``) and ``preflight`` (the
cheap checks of every input, each failure one line, before any env is built).
"""

from __future__ import annotations

import argparse
import io
import os
from dataclasses import dataclass

from dexmani_warp.cli import (
    add_debug_flag,
    add_device,
    add_env_overrides,
    add_num_envs,
    add_out,
    add_seed,
    add_verbose_flag,
)
from dexmani_warp.dist_info import DistInfo
from dexmani_warp.evaluation import QUICK, EvalConfig
from dexmani_warp.registry import guided_methods, method_names, method_spec, task_names, task_spec
from dexmani_warp.rl.build import BuildCfg
from dexmani_warp.rl.ppo import PRESETS
from dexmani_warp.runs import QUEUE_FILES, OutputError, check_output, check_writable

GUIDANCE_MODES = ("energy", "zero", "shuffled", "greedy-m")  # = dexmani_warp.rl.guidance.MODES
DEFAULT_METHOD = "dexmani"
#: the final evaluation's quota on a GPU (on the CPU: the quick evaluation, ``EvalConfig.quick``)
GPU_EVAL = {"episodes_per_object": 100, "seeds": 3}
#: what makes a run folder: the product worth keeping, and the files that mark one for --overwrite
# the experiment queue writes QUEUE_FILES into a run folder before it starts this command there
RUN_FILES = dict(
    product="checkpoint.pt",
    markers=("curve.json", "curve.csv", "eval.json", "events.out.tfevents.*"),
    keep=QUEUE_FILES,
)


def _parser(description: str | None = None) -> argparse.ArgumentParser:
    """The training command's flags; ``description``: its ``--help`` text (the command's docstring)."""
    p = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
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
        choices=tuple(PRESETS),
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
    add_out(p, "run folder (default: runs/<task>_<hand>_<method>[-<guidance>])")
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
    p.add_argument(
        "--curve-every",
        type=int,
        default=None,
        help="iterations per learning-curve chunk (curve.csv row; default: --save-every): a queue that "
        "checkpoints only at the end still logs a curve",
    )
    p.add_argument(
        "--checkpoint-shard-mib",
        type=float,
        default=None,
        help="write checkpoint.pt's tensors into shard files of at most this many MiB beside it (for copying "
        "runs where files have a size limit; --resume and evaluation read either form; default: one file)",
    )
    p.add_argument(
        "--eval-envs",
        type=int,
        default=None,
        help="worlds per env of the final evaluation (default: train/evaluate.py's, 4096 CUDA, 4 CPU)",
    )
    p.add_argument("--no-eval", action="store_true", help="skip the final evaluation")
    p.add_argument(
        "--eval-episodes",
        type=int,
        default=None,
        help="the final evaluation (train/evaluate.py's protocol: eval_<N>x<S>.json, its figures in "
        f"eval.json): episodes per object and seed (default: {GPU_EVAL['episodes_per_object']} on a GPU; "
        f"on the CPU the quick evaluation, {QUICK['episodes_per_object']} per object and one seed without "
        "the quality metrics, eval_quick.json)",
    )
    p.add_argument(
        "--eval-seeds",
        type=int,
        default=None,
        help=f"evaluation seeds of the final evaluation (default: {GPU_EVAL['seeds']} on a GPU, "
        f"{QUICK['seeds']} on the CPU)",
    )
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
    # after the protocol; also the evaluation envs' (docs/config.md lists every path)
    add_env_overrides(p, example="sim.collide_every=2 reset.joint_noise=0.3 obs.tactile_model=literal")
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
    add_verbose_flag(p)
    add_debug_flag(p)
    return p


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
    file or value: --iterations, --checkpoint-shard-mib, --env, the output folder (refused if it holds a run
    and neither --resume nor --overwrite is given; writable; with --resume the checkpoint was read in
    ``plan_run``), the hand and the object manifests and USD files of every split the run loads, the frozen
    prior (returned, loaded).
    """
    args, cfg = plan.args, plan.cfg
    if args.iterations is not None and args.iterations < 0:
        raise SystemExit(f"--iterations {args.iterations}: must be >= 0")
    if args.checkpoint_shard_mib is not None and args.checkpoint_shard_mib < 0.1:
        raise SystemExit(f"--checkpoint-shard-mib {args.checkpoint_shard_mib}: must be >= 0.1 (MiB per file)")
    if plan.main_rank:  # first: the commonest mistake (a rerun without --resume), before Warp is imported
        try:
            check_output(plan.out, resume=args.resume, overwrite=args.overwrite, **RUN_FILES)
            check_writable(plan.out)
        except OutputError as err:
            raise SystemExit(f"[run] {err}") from None
    try:
        cfg.env_overrides()  # parses the --env entries
        if method_spec(cfg.method).guided:
            cfg.guidance_cfg()  # parses the guidance.* entries
    except ValueError as err:
        raise SystemExit(f"[run] {err}") from None
    if not args.no_eval:
        evaluation_config(args, cfg.device)  # refuses a bad --eval-* flag now, not after training
    check_assets(cfg, ("seen",) if args.no_eval else ("seen", "unseen"))  # the splits this run loads
    return load_prior(cfg)


def evaluation_config(args: argparse.Namespace, device: str) -> EvalConfig:
    """The final evaluation of a run (``dexmani_warp.evaluation``) for ``--eval-episodes`` (per object),
    ``--eval-seeds``, ``--eval-envs`` (worlds per env) and ``--eval-policy``.

    Without ``--eval-episodes`` and ``--eval-seeds``: ``GPU_EVAL`` on a GPU, the quick evaluation
    (``EvalConfig.quick``) on the CPU; a flag left out takes the number of that default. The evaluation
    replaces an earlier one of the same settings (the run folder was claimed for this run: new, ``--resume``
    or ``--overwrite``)."""
    common = dict(policy=args.eval_policy, num_envs=args.eval_envs, device=device, overwrite=True)
    try:
        if device == "cpu" and args.eval_episodes is None and args.eval_seeds is None:
            return EvalConfig.quick(**common)
        default = QUICK if device == "cpu" else GPU_EVAL
        episodes = args.eval_episodes if args.eval_episodes is not None else default["episodes_per_object"]
        seeds = args.eval_seeds if args.eval_seeds is not None else default["seeds"]
        return EvalConfig(episodes_per_object=episodes, seeds=seeds, **common)
    except ValueError as err:
        msg = str(err)
        for flag, own in (("--episodes-per-object", "--eval-episodes"), ("--seeds", "--eval-seeds")):
            msg = msg.replace(flag + ":", own + ":")
        raise SystemExit(f"[run] {msg.replace('--num-envs:', '--eval-envs:')}") from None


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


def _quiet(fn, *a):
    """Run ``fn`` with stdout silenced (ranks > 0 repeat rank 0's decisions without repeating its notes)."""
    import contextlib

    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*a)

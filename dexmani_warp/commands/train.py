"""Train a rotation policy with any method (PPO, VT, VTM, VTA, VTA-E, DexMani) and evaluate it.

    python train/run.py --task faucet --hand xhand                          # DexMani with the shipped prior
    python train/run.py --method dexmani --guidance zero                    # an ablation of the guidance
    python train/run.py --method vta --prior runs/prior/vta/frozen.pt       # a baseline with a given prior
    python train/run.py                                                      # no GPU: small CPU configuration
    python train/run.py --out runs/cap_leap --resume --max-minutes 8        # continue a run (same curve)
    torchrun --nproc_per_node=G train/run.py ...                            # G processes, --num-envs each

Flow (``main``): parse args -> plan (method, prior, preset, folder) -> preflight (output folder, resume
checkpoint, --env, hand, object manifests and USD files of every split the run loads, frozen prior; each
failure one line) -> claim the run folder -> build env, method wrapper and runner
(``dexmani_warp.rl.build``) -> learn in chunks (the curve after each, a checkpoint every --save-every)
-> evaluate the checkpoint on the seen and unseen objects by the evaluation protocol
(``dexmani_warp.evaluation``, as ``train/evaluate.py``): ``--eval-episodes`` per object and ``--eval-seeds``
seeds, by default 100 x 3 on a GPU and the quick evaluation (``EvalConfig.quick``: 2 episodes per object,
one seed) on the CPU.

Outputs in --out: ``checkpoint.pt`` (latest, atomic, after every --save-every iterations; it records the
whole configuration, so ``train/export.py`` needs only the file), TensorBoard events,
``curve.csv``/``curve.json`` (env-steps over all ranks, success rate and mean angle reached over the
episodes that ended in each chunk of --curve-every iterations, empty where none ended),
``eval_<N>x<S>.json`` (the evaluation report; ``eval_quick.json`` for the quick evaluation),
``eval.json`` (its figures: success rate and mean angle per split and policy), ``rollout.mp4`` (--video). An
existing run folder is refused unless --resume (continue it; ``--iterations N`` then means N *more*
iterations) or --overwrite (replace it); a run that stops before its first checkpoint leaves no folder
behind. Under torchrun only rank 0 writes files; the checkpoint does not depend on the process count.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

import torch

from dexmani_warp.atomic import atomic_write_bytes, atomic_write_json
from dexmani_warp.cli import quiet_startup
from dexmani_warp.dist_info import DistInfo
from dexmani_warp.evaluation import evaluate_run, run_summary, summary_lines
from dexmani_warp.rl.build import Built, build, make_task_env
from dexmani_warp.runs import OutputError, claim_output, write_curve

from .train_plan import (  # noqa: F401 - the plan's names are part of this command's interface
    DEFAULT_METHOD,
    GUIDANCE_MODES,
    PATH_SETTINGS,
    RECORDED,
    RUN_FILES,
    RunPlan,
    _parser,
    _quiet,
    check_assets,
    evaluation_config,
    given_flags,
    hand_label,
    load_prior,
    plan_run,
    preflight,
    pretrain_command,
    resolve_method,
    resumed_cfg,
    run_tag,
)


def parse_args(argv=None) -> argparse.Namespace:
    return _parser(__doc__).parse_args(argv)


def atomic_write(path: str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a temp file in the same folder and os.replace."""
    atomic_write_bytes(path, data.encode() if isinstance(data, str) else data)


def make_runner_class(verbose: bool = False, shard_mib: float | None = None):
    """The training runner; ``shard_mib``: checkpoints in files of at most that many MiB."""
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    class Runner(DexOnPolicyRunner):
        """DexOnPolicyRunner (atomic, rank-0 saves) that saves only when run.py asks (``save_now``).

        rsl_rl's own save at the end of every ``learn`` call is skipped: run.py learns in chunks and writes
        one ``checkpoint.pt`` (with the curve) after each chunk instead of a ~60 MB file per chunk.
        """

        save_now = False
        quiet_init = not verbose
        shard_bytes = None if shard_mib is None else int(shard_mib * 2**20)

        def save(self, path: str, infos: dict | None = None) -> None:
            if self.save_now:
                super().save(path, infos)

    return Runner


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


def save_chunk(plan: RunPlan, runner, curve: list[dict], next_it: int, checkpoint: bool = True) -> None:
    """TensorBoard curve scalars, curve.json/.csv and (``checkpoint``) checkpoint.pt (rank 0; all atomic)."""
    row = curve[-1]
    w = runner.logger.writer
    if w is not None:
        stats = ("exploded", "row_overflow", "rows_peak", "contacts_peak", "contact_overflow")
        for k in ("success_rate", "mean_angle", *stats):
            if row[k] is not None:  # no point where no episode ended
                w.add_scalar(f"Curve/{k}", row[k], row["env_steps"])
    write_curve(plan.out, curve)
    if not checkpoint:
        return
    cfg = plan.cfg
    infos = {"curve": curve, "next_iter": next_it, "args": vars(plan.args), "method": cfg.method}
    infos.update(guidance=cfg.guidance, world_size=plan.dist.world_size, build=cfg.to_dict())
    runner.save_now = True
    runner.save(plan.ckpt, infos)
    runner.save_now = False


def train(plan: RunPlan, built: Built, curve: list[dict], next_it: int, t_start: float) -> list[dict]:
    """Learn ``plan.iterations`` more iterations in chunks of ``--curve-every``: the curve after each, the
    checkpoint every ``--save-every`` iterations and at the end."""
    from tqdm import tqdm

    args, dist, runner = plan.args, plan.dist, built.runner
    preset = plan.cfg.ppo()
    steps_per_it = dist.world_size * plan.cfg.envs * preset.num_steps_per_env  # env steps of all ranks
    save_every = args.save_every or preset.save_interval
    chunk = min(args.curve_every or save_every, save_every)  # a checkpoint always ends a curve chunk
    saved_at = next_it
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
                if saved_at < next_it:  # the last chunk wrote only the curve
                    save_chunk(plan, runner, curve, next_it)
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
        due = next_it - saved_at >= save_every or next_it >= end_it
        if due:
            saved_at = next_it
        if plan.main_rank:
            save_chunk(plan, runner, curve, next_it, checkpoint=due)
    bar.close()
    runner.close_logging()  # the run's one TensorBoard file, opened by the first chunk
    return curve


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2f}"


#: fewer evaluation episodes per split than this and a success rate says little (one episode = 1/N)
FEW_EPISODES = 50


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


@contextlib.contextmanager
def _alone():
    """The launcher's ``RANK`` / ``LOCAL_RANK`` / ``WORLD_SIZE`` hidden from what runs inside (restored
    after), so that a runner built there trains or evaluates in one process (``DistInfo.from_env``)."""
    saved = {k: os.environ.pop(k) for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE") if k in os.environ}
    try:
        yield
    finally:
        os.environ.update(saved)


def evaluate_trained(plan: RunPlan, command: list[str]) -> dict | None:
    """The run's final evaluation (``evaluation_config``) of its checkpoint: writes ``eval_<tag>.json``
    (``dexmani_warp.evaluation.evaluate_run``) and ``eval.json``, the report's figures (``run_summary``);
    returns the report, or None when no checkpoint was written (no iteration ran)."""
    if not os.path.isfile(plan.ckpt):
        print("[run] no checkpoint: nothing to evaluate")
        return None
    with _alone():  # under torchrun: the evaluation's runner must not join the (closed) process group
        report = evaluate_run(plan.out, evaluation_config(plan.args, plan.cfg.device), command)
    for line in summary_lines(report):
        print(line)
    figures = run_summary(report)
    atomic_write_json(os.path.join(plan.out, "eval.json"), figures, indent=1)
    episodes = min(r["episodes"] for k, r in figures.items() if isinstance(r, dict) and "episodes" in r)
    if episodes < FEW_EPISODES:
        print(
            f"[eval] NOTE: {episodes} episodes per split and policy: one episode moves a success rate by "
            f"1/{episodes}, too few to compare methods (a smoke test; --eval-episodes 100 on a GPU)"
        )
    return report


def main(argv=None) -> int:
    command = [*sys.argv] if argv is None else ["train/run.py", *argv]  # recorded in the evaluation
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
            runner_cls = make_runner_class(args.verbose, args.checkpoint_shard_mib)
            built = build(cfg, env=env, prior=prior, log_dir=log_dir, runner_cls=runner_cls)
            curve, next_it = resume_state(built.runner, plan) if args.resume else ([], 0)
            train(plan, built, curve, next_it, t_start)
            if plan.dist.is_distributed:
                torch.distributed.destroy_process_group()  # rank 0 evaluates alone
            if plan.main_rank and args.video:
                record_video(plan, built)
            if plan.main_rank and not args.no_eval:
                evaluate_trained(plan, command)
    except OutputError as err:
        raise SystemExit(f"[run] {err}") from None
    if plan.main_rank:
        kept = os.path.isdir(plan.out)
        print(f"[run] outputs in {plan.out}" if kept else "[run] no iteration ran: nothing written")
    return 0


def record_video(plan: RunPlan, built: Built) -> dict:
    """``--video``: <out>/rollout.mp4 of the trained policy (4 worlds of the seen split, one episode, the
    evaluation's seed), by ``dexmani_warp.commands.record``."""
    from .record import record_built

    policy = built.runner.get_inference_policy(device=plan.cfg.device)
    path = os.path.join(plan.out, "rollout.mp4")
    res = record_built(policy, built, path, seed=plan.args.seed + 1000)
    ok, n = sum(res["successes"]), len(res["successes"])
    print(f"[run] video: {res['path']} ({res['frames']} frames, {ok}/{n} worlds reached the goal)")
    return res

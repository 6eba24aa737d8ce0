"""Train a rotation policy with any method (PPO, VT, VTM, VTA, VTA-E, DexMani) and evaluate it.

    python train/run.py --task faucet --hand xhand                          # DexMani with the shipped prior
    python train/run.py --method dexmani --guidance zero                    # an ablation of the guidance
    python train/run.py --method vta --prior runs/prior/vta/frozen.pt       # a baseline with a given prior
    python train/run.py                                                      # no GPU: small CPU configuration
    python train/run.py --out runs/cap_leap --resume --max-minutes 8        # continue a run (same curve)
    torchrun --nproc_per_node=G train/run.py ...                            # G processes, --num-envs each

Flow: parse args -> resolve method + prior -> build env -> wrap it for the method (``build_for_method``) ->
learn (chunks; checkpoint + curve after each) -> evaluate seen/unseen through the same wrapper. Outputs in
--out: ``checkpoint.pt`` (latest, atomic, after every --save-every iterations), TensorBoard events,
``curve.csv``/``curve.json`` (env-steps over all ranks, success rate, mean angle reached per episode),
``eval.json``. Under torchrun only rank 0 writes files; the checkpoint does not depend on the process count.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys
import time

import torch

from dexmani_warp.atomic import atomic_write_bytes

METHODS = ("ppo", "vt", "vtm", "vta", "vta-e", "dexmani")  # = dexmani_warp.rl.methods.METHODS
GUIDED = ("dexmani", "vta-e")  # residual methods: --guidance applies
GUIDANCE_MODES = ("energy", "zero", "shuffled", "greedy-m")  # = dexmani_warp.rl.guidance.MODES
DEFAULT_METHOD = "dexmani"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", choices=("cap", "rotate", "faucet"), default="cap")
    p.add_argument("--hand", default="leap", help="leap | allegro | shadow | xhand | path to a hand .usda")
    p.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help=f"training method (default: {DEFAULT_METHOD}; without --method and without its shipped prior "
        "the run falls back to ppo and says so)",
    )
    p.add_argument(
        "--guidance",
        choices=GUIDANCE_MODES,
        default=None,
        help="bias of the residual methods dexmani / vta-e (default: energy; an error for other methods)",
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
    p.add_argument(
        "--num-envs", type=int, default=None, help="parallel worlds per process (default: the preset's)"
    )
    p.add_argument(
        "--iterations", type=int, default=None, help="PPO iterations (default: 3 on CPU, 2000 on GPU)"
    )
    p.add_argument(
        "--device", default=None, help="cpu | cuda (default: cuda when available; torchrun: per rank)"
    )
    p.add_argument(
        "--out", default=None, help="run folder (default: runs/<task>_<hand>_<method>[-<guidance>])"
    )
    p.add_argument("--resume", action="store_true", help="continue from <out>/checkpoint.pt")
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
    p.add_argument("--seed", type=int, default=0, help="base seed; torchrun rank r uses seed + r")
    p.add_argument(
        "--encode-every",
        type=int,
        default=1,
        help="control steps between frozen-encoder passes (default 1 = every step, as in the paper)",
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
        "--sim",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="physics overrides (tasks.cfg.SimCfg fields), e.g. --sim collide_every=2 dt=1/120; "
        "also used by the evaluation envs",
    )
    return p.parse_args(argv)


def pretrain_command(variant: str) -> str:
    return (
        f"python train/pretrain.py --variant {variant} --data data/human --out runs/prior/{variant} "
        "--install-default"
    )


def resolve_method(args: argparse.Namespace) -> tuple[str, str, str | None]:
    """-> (method, guidance mode, prior path or None for ppo); a clear SystemExit on inconsistent flags.

    Without ``--method`` (and ``--prior``) a missing shipped DexMani prior falls back to ppo with a message.
    """
    from dexmani_warp.prior.export import default_prior_path
    from dexmani_warp.rl.methods import PRIOR_VARIANT

    method = args.method or DEFAULT_METHOD
    if args.guidance is not None and method not in GUIDED:
        raise SystemExit(
            f"--guidance {args.guidance}: only the residual methods {', '.join(GUIDED)} use a guidance bias "
            f"(got --method {method})"
        )
    guidance = args.guidance or "energy"
    if method == "ppo":
        if args.prior is not None:
            raise SystemExit(f"--prior {args.prior}: --method ppo uses no prior")
        return method, guidance, None
    variant = PRIOR_VARIANT[method]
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


def check_resumable(ckpt: str, method: str, guidance: str) -> dict:
    """``infos`` of ``ckpt``; SystemExit if it is missing or was trained with another method / guidance."""
    if not os.path.exists(ckpt):
        raise SystemExit(f"--resume: {ckpt} does not exist")
    saved = torch.load(ckpt, map_location="cpu", weights_only=False).get("infos") or {}
    want = (method, guidance if method in GUIDED else "energy")
    got = (saved.get("method", "ppo"), saved.get("guidance", "energy"))  # older checkpoints: ppo
    if got != want:
        raise SystemExit(
            f"--resume: {ckpt} was trained with method={got[0]} guidance={got[1]}, "
            f"this run is method={want[0]} guidance={want[1]}"
        )
    return saved


def atomic_write(path: str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` via a temp file in the same folder and os.replace."""
    atomic_write_bytes(path, data.encode() if isinstance(data, str) else data)


def make_runner_class():
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    class Runner(DexOnPolicyRunner):
        """DexOnPolicyRunner (atomic, rank-0 saves) that saves only when run.py asks (``save_now``).

        rsl_rl's own save at the end of every ``learn`` call is skipped: run.py learns in chunks and writes
        one ``checkpoint.pt`` (with the curve) after each chunk instead of a ~60 MB file per chunk.
        """

        save_now = False

        def save(self, path: str, infos: dict | None = None) -> None:
            if self.save_now:
                super().save(path, infos)

    return Runner


def build_for_method(
    method: str,
    env,
    preset,
    run_name: str,
    prior_path=None,
    guidance="energy",
    seed=0,
    encode_every=1,
    compile_encoder=False,
):
    """The one place that maps ``--method`` to (env the runner steps, rsl_rl runner config).

    ppo steps the task env itself; every other method steps a ``MethodEnv`` from
    ``dexmani_warp.rl.methods.build_method`` around it, with the frozen prior of the method's variant.
    """
    if method == "ppo":
        return env, preset.to_runner_cfg(run_name=run_name)
    from dexmani_warp.prior.export import load_frozen_prior
    from dexmani_warp.rl.guidance import GuidanceConfig
    from dexmani_warp.rl.methods import PRIOR_VARIANT, MethodConfig, build_method

    variant = PRIOR_VARIANT[method]
    prior = load_frozen_prior(prior_path, expect_variant=variant, device=env.device)
    if compile_encoder:
        prior.compile_encoder()
    cfg = MethodConfig(
        ppo=preset,
        guidance=GuidanceConfig(mode=guidance, seed=seed),
        run_name=run_name,
        encode_every=encode_every,
    )
    return build_method(method, env, prior, cfg)


@torch.inference_mode()
def evaluate(policy, train_env, task: str, hand: str, split: str, num_envs: int, device: str, **env_kw):
    """Success rate and mean angle reached over the first episode of each of ``num_envs`` worlds.

    The split's env is stepped through ``train_env.rewrap`` (same method wrapper: encoder, manip, guidance).
    """
    from dexmani_warp.tasks import make_env
    from tqdm import tqdm

    env = make_env(task, hand, num_envs, device, split=split, **env_kw)
    step_env = train_env.rewrap(env) if hasattr(type(train_env), "rewrap") else env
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
    t_start = time.time()  # --max-minutes counts from here (env build and kernel compile included)
    torch.set_num_threads(1)
    from dexmani_warp.tasks import make_env
    from tqdm import tqdm

    from dexmani_warp.rl.ppo import ppo_preset
    from dexmani_warp.rl.runner import DistInfo

    dist = DistInfo.from_env()  # torchrun: rank / world size; files from rank 0 only
    rank, world = dist.rank, dist.world_size
    method, guidance, prior_path = resolve_method(args) if rank == 0 else _quiet(resolve_method, args)
    device = dist.device(args.device)
    cpu_default = device == "cpu" and args.preset is None
    preset = ppo_preset(args.preset or ("cpu" if device == "cpu" else "throughput"))
    num_envs = args.num_envs or preset.num_envs
    iterations = args.iterations if args.iterations is not None else (3 if device == "cpu" else 2000)
    if cpu_default and rank == 0:
        print(
            f"[run] no GPU: small CPU configuration (preset 'cpu', {num_envs} envs, {iterations} iterations);"
            " on a GPU machine the throughput preset runs instead"
        )
    tag = f"{method}-{guidance}" if method in GUIDED and guidance != "energy" else method
    out = args.out or os.path.join("runs", f"{args.task}_{args.hand}_{tag}")
    if rank == 0:
        os.makedirs(out, exist_ok=True)
        print(
            f"[run] task={args.task} hand={args.hand} method={tag} prior={prior_path} device={device} "
            f"envs={num_envs} per process x {world} process(es) out={out}"
        )

    ckpt = os.path.join(out, "checkpoint.pt")
    if args.resume:
        saved = check_resumable(ckpt, method, guidance)
    torch.manual_seed(args.seed + rank)
    env_kw = {"objects_root": args.objects_root}
    if args.sim:
        from dexmani_warp.tasks.cfg import sim_cfg_from_strings

        try:
            env_kw["sim"] = sim_cfg_from_strings(args.sim)
        except ValueError as err:
            raise SystemExit(f"[run] {err}") from None
    if args.episode_length:
        env_kw["episode_length"] = args.episode_length
    from dexmani_warp.tasks.cfg import task_overrides

    try:
        env_kw.update(task_overrides(args.env, args.protocol))
    except ValueError as err:
        raise SystemExit(f"[run] {err}") from None
    env = make_env(args.task, args.hand, num_envs, device, seed=args.seed + rank, **env_kw)
    run_name = f"{args.task}_{args.hand}_{tag}"
    train_env, cfg = build_for_method(
        method,
        env,
        preset,
        run_name,
        prior_path,
        guidance,
        args.seed,
        args.encode_every,
        args.compile_encoder if args.compile_encoder is not None else str(device).startswith("cuda"),
    )
    runner = make_runner_class()(train_env, cfg, log_dir=out if rank == 0 else None, device=device)
    curve, next_it = [], 0
    if args.resume:
        infos = runner.load(ckpt, map_location=device) or {}
        curve, next_it = infos.get("curve", []), int(infos.get("next_iter", 0))
        runner.current_learning_iteration = next_it
        if rank == 0:
            print(
                f"[run] resumed {ckpt} at iteration {next_it} ({len(curve)} curve points, saved by "
                f"{saved.get('world_size', 1)} process(es), now {world})"
            )
    steps_per_it = world * num_envs * preset.num_steps_per_env  # env steps of all ranks per iteration
    chunk = args.save_every or preset.save_interval
    first_chunk = min(chunk, 5) if args.max_minutes is not None else chunk  # a quick first timing estimate
    t0, start_it, end_it = time.time(), next_it, next_it + iterations
    bar = tqdm(total=iterations, desc="train", unit="it", disable=rank != 0)
    first = not args.resume
    while next_it < end_it:
        n = min(first_chunk if next_it == start_it else chunk, end_it - next_it)
        if args.max_minutes is not None:
            left = args.max_minutes * 60 - (time.time() - t_start)
            if next_it > start_it:  # time per iteration known after the first chunk
                n = min(n, int(left / max((time.time() - t0) / (next_it - start_it), 1e-6)))
            n = 0 if left <= 0 else n
        n = _from_rank0(n, device, dist.is_distributed)
        if n <= 0:
            if rank == 0:
                print(f"[run] --max-minutes {args.max_minutes} reached at iteration {next_it}")
            break
        t_chunk = time.time()
        runner.learn(n, init_at_random_ep_len=first)
        first = False
        next_it += n
        runner.current_learning_iteration = next_it
        s = _all_sum(env.pop_episode_stats(), device, dist.is_distributed)
        eps = max(s["episodes"], 1.0)
        prev = curve[-1] if curve else {"env_steps": 0, "minutes": 0.0}
        row = {
            "iteration": next_it,
            "env_steps": prev["env_steps"] + n * steps_per_it,
            "episodes": int(s["episodes"]),
            "success_rate": s["successes"] / eps,
            "mean_angle": s["angle"] / eps,
            "exploded": int(s["exploded"]),
            "row_overflow": int(s["row_overflow"]),  # (world, control step) pairs past SimCfg.njmax
            "rows_peak": int(s["rows_peak"]),  # most constraint rows of a world at a control step's end
            # most contacts per world of one collision pass (pooled), control steps past the contact buffer
            "contacts_peak": round(s["contacts_peak"], 2),
            "contact_overflow": int(s["contact_overflow"]),
            # sensed contacts on fingers with no true contact, per such finger-step (ObsCfg's sensor model)
            "phantom_rate": round(s["tactile_phantom"] / max(s["tactile_free"], 1.0), 5),
            "minutes": prev["minutes"] + (time.time() - t_chunk) / 60,
        }
        curve.append(row)
        bar.update(n)
        bar.set_postfix(sr=f"{row['success_rate']:.2f}", angle=f"{row['mean_angle']:.2f}")
        if rank == 0:
            w = runner.logger.writer
            if w is not None:
                stats = ("exploded", "row_overflow", "rows_peak", "contacts_peak", "contact_overflow")
                for k in ("success_rate", "mean_angle", *stats):
                    w.add_scalar(f"Curve/{k}", row[k], row["env_steps"])
            write_curve(out, curve)
            infos = {"curve": curve, "next_iter": next_it, "args": vars(args), "method": method}
            infos.update(guidance=guidance if method in GUIDED else "energy", world_size=world)
            runner.save_now = True
            runner.save(ckpt, infos)
            runner.save_now = False
    bar.close()
    if dist.is_distributed:
        torch.distributed.destroy_process_group()  # rank 0 evaluates alone
    if args.no_eval or rank != 0:
        return 0
    policy = runner.get_inference_policy(device=device)
    n_eval = args.eval_envs or (4 if device == "cpu" else 256)
    modes = ["mean", "sample"] if args.eval_policy == "both" else [args.eval_policy]
    results = {}
    for mode in modes:
        act = policy if mode == "mean" else (lambda o: policy(o, stochastic_output=True))
        for s in ("seen", "unseen"):
            key = s if mode == "mean" else f"{s}_sampled"
            results[key] = evaluate(
                act, train_env, args.task, args.hand, s, n_eval, device, seed=args.seed + 1000, **env_kw
            )
            results[key]["policy"] = mode
    used = {"method": method, "guidance": guidance if method in GUIDED else None, "prior": prior_path}
    results["method"] = used
    atomic_write(os.path.join(out, "eval.json"), json.dumps(results, indent=1))
    for key, r in results.items():
        if key == "method":
            continue
        print(
            f"[eval] {r['split']} ({r['policy']} action): success rate {r['success_rate']:.3f} "
            f"mean angle {r['mean_angle']:.2f} rad over {r['episodes']} episodes"
        )
    return 0


def _quiet(fn, *a):
    """Run ``fn`` with stdout silenced (ranks > 0 repeat rank 0's decisions without repeating its notes)."""
    import contextlib

    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*a)


def write_curve(out: str, curve: list[dict]) -> None:
    """curve.json and curve.csv (atomic)."""
    atomic_write(os.path.join(out, "curve.json"), json.dumps(curve, indent=1))
    buf = io.StringIO()
    fields = list(dict.fromkeys(k for row in curve for k in row))  # a resumed older curve lacks new columns
    w = csv.DictWriter(buf, fieldnames=fields, restval="")
    w.writeheader()
    w.writerows(curve)
    atomic_write(os.path.join(out, "curve.csv"), buf.getvalue())


if __name__ == "__main__":
    sys.exit(main())

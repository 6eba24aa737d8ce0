"""Evaluate a trained policy by the paper's protocol: exact episodes per object, seeds, quality metrics.

    python train/evaluate.py runs/cap_leap_dexmani                              # paper: 1000 x 3, mean action
    python train/evaluate.py runs/cap_leap_ppo/checkpoint.pt --policy both --seeds 3
    python train/evaluate.py RUN --episodes-per-object 2 --seeds 1 --num-envs 4  # small, on a CPU

Per split (seen, unseen), per object and per evaluation seed: every object gets exactly
``--episodes-per-object`` finished episodes (each world has a fixed quota decided before the rollout, so
quick successes are not over-counted; episodes past a world's quota and those still running at the end are
recorded as not counted). Reported per object and per split as mean ± std over the seeds: success rate, mean
angle reached [rad], episode length [control steps], TCI about the task axis (Chiu 1988), LDLJ and SPARC of
the object's rotation (monalysa). Definitions: docs/evaluation.md. Writes ``eval_<tag>.json`` atomically into
the run folder (git commit, device, library versions, every setting) and, for DexMani, the candidate-energy
landscape of one state (drawn by train/report.py).

The policy, its method wrapper and the env settings are rebuilt from the checkpoint's recorded build
settings (``dexmani_warp.evaluation.TrainingAssembly``); the protocol is ``dexmani_warp.evaluation``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dexmani_warp.cli import add_device, add_num_envs, add_out, add_verbose_flag, quiet_startup
from dexmani_warp.evaluation import POLICIES, EvalConfig, evaluate_run, partial_results, summary_lines
from dexmani_warp.evaluation.aggregate import format_stat


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    d = EvalConfig()
    p.add_argument("run", help="run folder of train/run.py (with checkpoint.pt) or a checkpoint file")
    p.add_argument(
        "--summarize-partial",
        action="store_true",
        help="print what the interrupted evaluation of these settings finished (its eval_<tag>.partial.json; "
        "the checkpoint is not needed) and evaluate nothing",
    )
    p.add_argument(
        "--episodes-per-object", type=int, default=d.episodes_per_object, help="per object and seed"
    )
    p.add_argument("--seeds", type=int, default=d.seeds, help="evaluation seeds (mean ± std over them)")
    p.add_argument("--seed-base", type=int, default=d.seed_base, help="seed i is TaskCfg.seed = base + i")
    p.add_argument("--policy", choices=POLICIES, default=d.policy, help="mean action (paper), sampled, both")
    p.add_argument("--splits", default=",".join(d.splits), help="comma list of seen, unseen")
    add_num_envs(p, None, "per env (default: 4096 CUDA, 4 CPU)")
    add_device(p)
    p.add_argument("--episode-length", type=int, default=None, help="control steps (default: the run's)")
    p.add_argument("--objects", default="", help="comma list of object names to evaluate (default: all)")
    p.add_argument("--prior", default=None, help="frozen prior .pt, if the one in the checkpoint moved")
    p.add_argument("--tag", default=None, help="writes eval_<tag>.json (default: <episodes>x<seeds>)")
    add_out(p, "JSON path (default: <run folder>/eval_<tag>.json)")
    p.add_argument("--no-quality", action="store_true", help="skip TCI / LDLJ / SPARC")
    p.add_argument("--no-landscape", action="store_true", help="skip the energy landscape (DexMani)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing eval_<tag>.json (default: refuse it)"
    )
    add_verbose_flag(p)
    return p.parse_args(argv)


def config_from_args(a: argparse.Namespace) -> EvalConfig:
    try:
        return EvalConfig(
            episodes_per_object=a.episodes_per_object,
            seeds=a.seeds,
            seed_base=a.seed_base,
            policy=a.policy,
            splits=tuple(s for s in a.splits.split(",") if s),
            num_envs=a.num_envs,
            device=a.device,
            episode_length=a.episode_length,
            objects=tuple(o for o in a.objects.split(",") if o),
            prior=a.prior,
            tag=a.tag,
            out=a.out,
            quality=not a.no_quality,
            landscape=not a.no_landscape,
            overwrite=a.overwrite,
        )
    except ValueError as err:
        raise SystemExit(f"[evaluate] {err}") from None


def main(argv=None) -> int:
    # recorded in the JSON: the command line as typed (train/evaluate.py or dexmani-evaluate)
    command = [*sys.argv] if argv is None else ["train/evaluate.py", *argv]
    a = parse_args(argv)
    quiet_startup(a.verbose)
    if a.summarize_partial:
        cfg = config_from_args(a)
        path = Path(cfg.out).with_suffix(".partial.json") if cfg.out else None
        path = path or Path(a.run) / f"eval_{cfg.resolved_tag}.partial.json"
        for mode, splits in partial_results(path).items():
            for split, st in splits.items():

                def f(*spec, st=st):
                    return format_stat(st, *spec)

                print(
                    f"[eval] {path}: {split} ({mode} action), seeds {st['seeds']}: success "
                    f"{f('success_rate', 100, 1)} % | angle {f('mean_angle', 1, 2)} rad | TCI "
                    f"{f('tci')} | LDLJ {f('ldlj', 1, 2)} | SPARC {f('sparc', 1, 2)} "
                    f"({sum(st['episodes_per_seed'])} episodes)"
                )
        return 0
    rep = evaluate_run(a.run, config_from_args(a), command)
    for line in summary_lines(rep):
        print(line)
    print(f"[eval] wrote {rep['path']}")
    return 0

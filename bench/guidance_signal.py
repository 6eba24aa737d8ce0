"""Does the guidance point where the object turns? A probe of the prior's signal on exactly replicated states.

    python bench/guidance_signal.py --checkpoint runs/cap_ppo/checkpoint.pt --groups 120 --min-states 1000 \\
        --json signal.json --states-out states.npz
    python bench/guidance_signal.py --random --device cpu --groups 2 --rounds 1 --warmup 4   # tiny CPU check

The worlds form G groups of C = K + 1 = 9 worlds that hold the same object. All worlds run a policy (the
mean action of a PPO or a DexMani checkpoint, or random actions N(0, s^2)) for ``--warmup`` control steps.
Then, each round:

1. every group picks a source world, one with >= 2 sensed contacts where the group has one (the states on
   which the guidance speaks), and its other worlds become exact replicas of it
   (``DexRotationEnv.replicate_worlds``: joints, targets, warm start, task state, wrist pose and hinge
   dynamics drawn per episode);
2. the guidance scores the state's K + 1 candidates a_k = a0 + xi_k (a0 = the policy's action, candidate
   0) under each score below; world k of the group executes candidate k for ``--k-steps`` control steps
   with the action noise off, and the object's turn Δθ is measured;
3. group 0 is the probe's own check: all its worlds execute a0, and ``replica_spread`` (max - min of their
   Δθ over the rounds, rad) must stay below 1e-4 rad, or the probe refuses to report figures;
4. the policy runs ``--gap`` control steps before the next round.

z: the encoder sees the source's current frame and tactile as its whole history (rendering every world at
every step would cost the probe seven times the simulation on the CPU); ``energy_other_z`` measures how much
the choice depends on z at all.

Scores (lower = preferred), each over the valid candidates of a state with a bias:

- ``energy_target`` / ``energy_local``: the prior's energy of Eq. 9 with u = q_tar(a) - q (the whole distance
  to the absolute joint target) / with the local displacement (``GuidanceConfig.displacement``: the same
  direction scaled to ``local_travel`` of fingertip travel, the human windows' scale);
- ``energy_local_flipped_d`` / ``energy_local_other_z`` / ``energy_local_other_m``: the local energy with one
  link of its context replaced (-d, another state's z, another state's m_t);
- ``greedy_m_target`` / ``greedy_m_local``: max d^T M^-1 d; ``random``;
- ``kinematic``: minus the candidate's predicted turn of the touching contacts about d (least-squares angular
  rate of the points p + J u about their centroid), the cue a manipulability change can at best encode;
- ``realized_contacts``: minus the turn of the touching contacts the candidate actually made (known only
  afterwards).

Per score: ``<S>_spearman`` (rank correlation of -S with Δθ), ``<S>_gain_vs_mean`` (Δθ of its pick minus the
candidates' mean, rad), ``<S>_gain_vs_random`` (minus the random pick's); ``spread`` (std of Δθ over a
state's candidates) and ``best_gain_vs_mean`` (an oracle's gain). Mean ± standard error over states.
``active_share``: the share of the policy's states (all worlds, before any selection) on which the guidance
speaks; ``contacts_mean``: sensed contacts per such state; ``dm_norm_target`` / ``dm_norm_local``: the median
predicted |Δm| of a candidate. ``--states-out`` writes every used state's arrays (npz) for
``bench/signal_ceiling.py``. ``policy``: the method of the checkpoint (or "random"). Writes ``--json`` with
device, versions and settings.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from dexmani_warp.benchmarks.guidance_signal import FIGURES, MAX_REPLICA_SPREAD, probe, signal_row, with_meta
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.cli import add_device, add_seed
from dexmani_warp.registry import task_names


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="PPO or DexMani checkpoint.pt whose mean action makes the states "
                     "(a DexMani policy acts on its own observations, guidance bias included)")  # fmt: skip
    src.add_argument("--random", action="store_true", help="states from random actions N(0, --action-std)")
    ap.add_argument("--action-std", type=float, default=0.8, help="std of --random actions (0.8)")
    ap.add_argument("--task", default=None, choices=task_names(),
                    help="task (default: the checkpoint's, else cap)")  # fmt: skip
    ap.add_argument("--hand", default=None, help="hand (default: the checkpoint's, else leap)")
    ap.add_argument("--prior", default=None, help="frozen dexmani prior (default: the shipped one)")
    ap.add_argument("--tactile-model", default="proportional", choices=("proportional", "literal"))
    ap.add_argument("--protocol", default=None,
                    help="task protocol (tasks.cfg; default: the checkpoint's, else default)")  # fmt: skip
    ap.add_argument("--groups", type=int, default=120, help="states per round (groups of 9 replicas)")
    ap.add_argument("--rounds", type=int, default=12, help="rounds at most")
    ap.add_argument("--min-states", type=int, default=1000, help="stop once this many states were used")
    ap.add_argument("--max-minutes", type=float, default=float("inf"),
                    help="start no round after this many minutes (figures of the rounds done)")  # fmt: skip
    ap.add_argument("--warmup", type=int, default=40, help="control steps before the first round")
    ap.add_argument("--gap", type=int, default=10, help="policy control steps between rounds")
    ap.add_argument("--k-steps", type=int, default=1, help="control steps each candidate is held")
    ap.add_argument("--local-travel", type=float, default=0.002,
                    help="fingertip travel of the local candidate model [m] (0.002)")  # fmt: skip
    add_seed(ap)
    add_device(ap, resolve=True)
    ap.add_argument("--json", default=None, help="write the figures here")
    ap.add_argument("--states-out", default=None, help="write the used states' arrays here (.npz)")
    ap.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    args = ap.parse_args(argv)
    from dexmani_warp.prior.frozen import default_prior_path

    args.prior = args.prior or str(default_prior_path("dexmani"))
    for path, what in ((args.prior, "--prior"), (args.checkpoint, "--checkpoint")):
        if path and not os.path.isfile(path):
            raise SystemExit(f"{what} {path}: no such file")
    if args.groups < 1 or args.rounds < 1:
        raise SystemExit(f"--groups {args.groups} / --rounds {args.rounds}: must be >= 1")
    t0 = time.time()
    res, states = probe(args)
    if not res["replica_spread"] <= MAX_REPLICA_SPREAD:
        raise SystemExit(
            f"replica check failed: replicas given one action turned the object by up to "
            f"{res['replica_spread']:.2e} rad apart (> {MAX_REPLICA_SPREAD:g}); no figures reported"
        )
    res = with_meta(args, res, time.time() - t0)
    dev = res["device"]
    for k in FIGURES:
        r = res[k]
        print(f"{k:36s} {r['mean']:+.4f} ± {r['sem']:.4f}  (n={r['n']})")
    print(f"states used {res['states_used']} in {res['rounds']} rounds of {res['groups']} groups; guidance "
          f"speaks on {res['active_share']:.3f} of the policy's states, {res['contacts_mean']:.2f} contacts "
          f"per state; replica spread {res['replica_spread']:.1e} rad; device {dev}")  # fmt: skip
    from dexmani_warp.atomic import atomic_write_bytes, atomic_write_json

    if args.states_out and states:
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, **{k: v.astype(np.float32) if v.dtype == np.float64 else v
                                    for k, v in states.items()})  # fmt: skip
        atomic_write_bytes(args.states_out, buf.getvalue())
    if args.json:
        atomic_write_json(args.json, res, indent=1)
    if args.result:
        source = f"the states of {args.checkpoint}" if args.checkpoint else "states from random actions"
        topic = f"the guidance's signal on {args.hand} + {args.task}, {source}"
        cmd = [command_line("bench/guidance_signal.py", argv)]
        write_result(args.result, "guidance_signal", topic, [signal_row(res)], args.device, cmd)
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

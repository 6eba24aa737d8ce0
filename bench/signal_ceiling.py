"""How much of the next control step's turn can any advice of this kind predict? The ceiling of the signal.

    python bench/signal_ceiling.py results/<probe>/states.npz --json ceiling.json

Reads the states that ``bench/guidance_signal.py --states-out`` wrote (exact replicas, each state's K + 1
candidates with the turn Δθ each made) and trains small energies on them, robot data only, as the human prior
would be trained if the robot's own turns were its labels: one listwise InfoNCE per state over its valid
candidates, with soft targets softmax(Δθ / T) (T: the median within-state std of Δθ of the training states).
Rungs, each a different input per candidate:

- ``a_m_eq9``: m_t, d and the Eq. 9 direction v_hat with u = q_tar - q (what the shipped guidance reads);
- ``b_m_local``: m_t, d and the local direction (u at the human windows' fingertip travel);
- ``c_kinematic``: the kinematic cue: touching contact points p, their predicted moves J u, contact set, d;
- ``d_actions``: q, a0 and the perturbation xi, no manipulability bottleneck.

Held out by object (folds over the objects: every object is tested once, by a model that never saw it) and by
episode (a share of the training objects' groups, whose worlds and episodes the model never saw). Per rung:
Spearman(-E, Δθ) and its pick's gain over the candidates' mean [rad], over held-out states, mean ± standard
error over states, and the spread over training seeds; beside them the same figures of the probe's own
scores (the human prior's energy, greedy-M, random, the kinematic rule) on the same states. How to read it:
(a) fails where (c) and (d) succeed: the representation or candidate model is the limit; (a) succeeds where
the human prior does not: the transfer from human to robot is; (d) fails: the turn of the next control step
is not predictable from the state.

``--gates G ...``: the human prior's scores also on the states whose gap S(a0) - S(a*) is at least G (where
a ``guidance.min_gap=G`` bias speaks) and on the rest.

``bias``: for each score's pick, the cosine of the bias b = clip(a* - a0, b_max) with the least-squares
gradient of Δθ over the state's perturbations (g = pinv(Xi) (Δθ_k - Δθ_0)), for the argmin and for a
softmin-weighted b = clip(sum_k w_k xi_k) with w = softmax(-(E - min E) / (tau std E)).
"""

from __future__ import annotations

import argparse
import sys

import torch

from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.benchmarks.signal_ceiling import PROBE_SCORES, ceiling, figure_rows
from dexmani_warp.cli import add_out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("states", nargs="+", help="states.npz files of bench/guidance_signal.py --states-out")
    ap.add_argument("--seeds", type=int, default=3, help="training seeds per rung (3)")
    ap.add_argument("--folds", type=int, default=5, help="folds over the objects (5; at most the objects)")
    ap.add_argument("--epochs", type=int, default=200, help="full-batch epochs per model (200)")
    ap.add_argument("--episode-share", type=float, default=0.2, help="groups held out as unseen episodes")
    ap.add_argument("--b-max", type=float, default=0.1, help="the bias clip (GuidanceConfig.b_max)")
    ap.add_argument("--gates", type=float, nargs="*", default=[],
                    help="also split the human prior's scores at these gaps S(a0) - S(a*) (guidance.min_gap)")
    ap.add_argument("--json", default=None, help="write the figures here")
    add_out(ap, "also record them as FOLDER/result.json (kind signal_ceiling)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    res = ceiling(
        args.states, args.seeds, args.folds, args.epochs, args.episode_share, args.b_max, args.gates
    )
    res = {**res, "settings": vars(args)}
    S = res["states"]
    for rung, rr in res["rungs"].items():
        r = rr["object_heldout"]
        print(f"{rung:12s} Spearman {r['spearman']['mean']:+.3f} ± {r['spearman']['sem']:.3f}  gain "
              f"{1e3 * r['gain_vs_mean']['mean']:+.2f} ± {1e3 * r['gain_vs_mean']['sem']:.2f} mrad  "
              f"(held-out objects, {S} states)")  # fmt: skip
    for k in PROBE_SCORES:
        r = res["probe"][k]
        print(
            f"{k:18s} Spearman {r['spearman']['mean']:+.3f} ± {r['spearman']['sem']:.3f}  gain "
            f"{1e3 * r['gain_vs_mean']['mean']:+.2f} ± {1e3 * r['gain_vs_mean']['sem']:.2f} mrad"
        )
    for k, v in res["bias"].items():
        print(f"bias cos with dΔθ/da, {k:18s} " + "  ".join(
            f"{n} {r['mean']:+.3f} ± {r['sem']:.3f}" for n, r in v.items()))  # fmt: skip
    for k, by_gate in res.get("gates", {}).items():
        for g, sides in by_gate.items():
            print(f"{k:18s} gap >= {g}: " + "  ".join(
                f"{side} {r['states']} states, Spearman {r['spearman']['mean']:+.3f} ± "
                f"{r['spearman']['sem']:.3f}" for side, r in sides.items()))  # fmt: skip
    if args.out:
        rows = figure_rows(args.states, res)
        topic = f"the ceiling of the signal on {rows[0]['task']}"
        settings = {k: v for k, v in vars(args).items() if k not in ("json", "out")}
        cmd = [command_line("bench/signal_ceiling.py", argv)]
        write_result(args.out, "signal_ceiling", topic, rows, "cpu", cmd, settings)
    if args.json:  # after the record, whose commit would otherwise count this file as a change
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(args.json, res, indent=1)
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

"""Where a control step of a task env goes: each part timed alone (CUDA-event medians, graph-replayed on GPU).

    python bench/sim_profile.py                          # LEAP + cap, 8192 envs, CUDA
    python bench/sim_profile.py --hand shadow --num-envs 4096
    python bench/sim_profile.py --device cpu --num-envs 2 --steps 2   # CPU smoke run
    python bench/sim_profile.py --env sim.contact_gap=0.01 sim.iterations=20   # SimCfg overrides

Parts: one collision pass (``CollisionPipeline.collide``), one MuJoCo-Warp substep (``solver.step``), the
contact sensor update, fingertip FK + Jacobians, the whole captured physics graph (all substeps + sensing),
then the torch side of ``env.step`` (tactile + m_t, rewards and resets, observations). On CUDA each Warp part
is captured into its own graph and replayed, so launch overhead is excluded as it is in the env's graph.
It also prints the contacts and constraint rows per world (mean / max over worlds, against ``nconmax`` /
``njmax``), the broad-phase pairs handed to the narrow phase, the solver iterations each world needed, the
host time to issue one ``env.step`` from an idle GPU queue (set against its GPU time, it says whether Python
is the bottleneck) and the host synchronisations inside one step (torch's sync debug mode). ``--trace T.json``
also lists the top GPU kernels and writes a Chrome trace; ``python bench/trace_summary.py T.json`` sums it
into parts (narrow phase, solver passes, rest).
"""

from __future__ import annotations

import argparse
import sys

import torch

from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.benchmarks.sim_profile import figures, profile
from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, add_num_envs, run_main, sim_fields


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", default="cap")
    ap.add_argument("--hand", default="leap")
    add_num_envs(ap, 8192, aliases=("--envs",))
    ap.add_argument("--steps", type=int, default=10, help="timed repetitions per part (median reported)")
    add_device(ap, resolve=True)
    ap.add_argument(
        "--trace",
        default="",
        help="also profile 3 env.steps (torch.profiler + CUPTI): print the "
        "top GPU kernels and write a Chrome trace to this file",
    )
    add_env_overrides(ap, SIM_PATHS, "sim.contact_gap=0.01")
    ap.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    a = ap.parse_args(argv)
    a.sim = sim_fields(a.env)
    torch.set_num_threads(1)

    def on_ready(p: dict) -> None:
        sim, n = p["sim_cfg"], p["num_envs"]
        print(
            f"device: {p['device_name']} | task={a.task} hand={a.hand} envs={n} dt=1/{round(1 / p['dt'])} "
            f"substeps={p['substeps']}"
        )
        print(f"SimCfg: {sim}")
        nc = p["rigid_contacts"]
        print(f"rigid contacts in the last step: {nc} ({nc / n:.1f} per world)")
        if "contacts_mean" in p:
            print(
                f"per world: contacts mean {p['contacts_mean']:.1f} max {p['contacts_max']} (nconmax "
                f"{sim.nconmax}); constraint rows mean {p['rows_mean']:.1f} max {p['rows_max']} (njmax "
                f"{sim.njmax}); contact buffer {p['contact_buffer']} slots"
            )
        syncs = p["host_syncs_list"]
        if syncs is not None:
            print(f"host syncs in one env.step (torch): {len(syncs)} {syncs[:3]}")
        issue = p["host_issue_ms"]
        print(f"host time to issue one env.step: {issue:.2f} ms (median, from an idle GPU queue)")
        pairs = p["broad_phase_pairs_per_world"]
        print(f"broad-phase pairs to the narrow phase: {pairs:.1f} per world (last substep of 5 steps)")
        if "solver_iterations_mean" in p:
            print(
                "solver iterations per world (last substep of 5 steps): "
                f"mean {p['solver_iterations_mean']:.2f}, p99 {p['solver_iterations_p99']:.0f}, "
                f"max {p['solver_iterations_max']}, at the cap "
                f"({sim.iterations}) {p['solver_iterations_at_cap']:.2%}"
            )
        print(f"{'part':44s} {'ms':>9} {'x per step':>10} {'ms per control step':>20}")

    def on_part(label: str, ms: float, times: int) -> None:
        per = f"{ms * times:20.2f}" if times else f"{ms:20.2f}"
        print(f"{label:44s} {ms:9.3f} {times or 1:>10} {per}", flush=True)

    p = profile(a.task, a.hand, a.num_envs, a.steps, a.device, a.sim, a.trace, on_ready, on_part)
    if "trace" in p:
        tr = p["trace"]
        if "busy_ms" in tr:
            print(
                f"per env.step: {tr['kernels']:.0f} GPU kernels / copies, {tr['busy_ms']:.2f} ms of kernel "
                f"time, {tr['wall_ms']:.2f} ms wall "
                f"(profiled), mean {1e3 * tr['busy_ms'] / max(tr['kernels'], 1):.1f} us per kernel"
            )
        print(f"top kernels / ops over {tr['steps']} env.steps (sorted by {tr['sort_key']}):")
        print(tr["table"])
        print(f"chrome trace: {tr['path']}")
    if a.result:
        cmd = [command_line("bench/sim_profile.py", argv)]
        topic = f"where a {a.hand} + {a.task} control step goes"
        write_result(a.result, "sim_profile", topic, [figures(p, a.sim)], a.device, cmd,
                     {"sim": a.sim} if a.sim else {})  # fmt: skip


if __name__ == "__main__":
    sys.exit(run_main(main))

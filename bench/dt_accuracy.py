"""Accuracy of the physics step dt (and of other SimCfg settings) against a finer reference, on the task env.

    python bench/dt_accuracy.py --quick                 # CPU: N = 4, 30 control steps, LEAP cap
    python bench/dt_accuracy.py --num-envs 256 --steps 100 --dts 120 240 480 --ref 960
    python bench/dt_accuracy.py --dts 240 --variants contact_gap=0.01 contact_gap=0.01,iterations=20

Every dt runs the same worlds from the same initial state under the same smooth random action sequence
(20 Hz targets, low-pass filtered), with observation and tactile noise off. Against the reference dt it
reports the cap angle error (median and 90th percentile |θ - θ_ref| over worlds at the end), the fingertip
normal-force error (RMS over time, worlds and fingers, and the reference's RMS force for scale), the
agreement of the binary contacts (0.01 N), the control rate on this device, and the row's own force RMS and
largest fingertip force (spikes show there). Each ``--variants`` entry
(comma-separated ``SimCfg`` overrides, default dt unless it sets one) is one more row against the same
reference. The reference collides on every substep with a solver cap of 10 iterations and the hand's boxes
as Newton boxes (its exact box-hull depth certificate); ``--ref-sim`` sets
its (and the dt rows') other settings, for the dt check of another contact model against itself
(``--ref-sim cone=pyramidal,impratio=1,njmax=300``: the pyramidal friction cone, docs/tasks.md).
"""

from __future__ import annotations

import argparse
import sys

import torch

from dexmani_warp.benchmarks.dt_accuracy import FIELDS, compare, figures
from dexmani_warp.benchmarks.record import command_line, write_result
from dexmani_warp.cli import add_device, add_num_envs, run_main
from dexmani_warp.registry import task_names


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="cap", choices=task_names())
    p.add_argument("--hand", default="leap")
    add_num_envs(p, 64)
    p.add_argument("--steps", type=int, default=100, help="control steps (20 Hz)")
    p.add_argument("--dts", type=float, nargs="+", default=[120, 240, 480], help="physics rates [Hz] to test")
    p.add_argument("--ref", type=float, default=960, help="reference physics rate [Hz]")
    p.add_argument("--variants", nargs="*", default=[], metavar="F=V[,F=V]", help="SimCfg override sets")
    p.add_argument(
        "--ref-sim",
        default="",
        metavar="F=V[,F=V]",
        help="SimCfg overrides of the reference and of the --dts rows (e.g. cone=pyramidal,impratio=1): "
        "the dt check of another contact model against itself",
    )
    p.add_argument("--quick", action="store_true", help="N=4, 30 steps, dts 120 240 vs 480 (CPU)")
    add_device(p)
    p.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    if a.quick:
        a.num_envs, a.steps, a.dts, a.ref = 4, 30, [120, 240], 480
    device = a.device or ("cuda" if torch.cuda.is_available() else "cpu")
    name = torch.cuda.get_device_name(device) if device.startswith("cuda") else "CPU"
    print(
        f"device: {name} | {a.task} on {a.hand}, N={a.num_envs}, {a.steps} control steps, ref dt=1/{a.ref:g}"
    )
    base = [v for v in a.ref_sim.split(",") if v]
    if base:
        print(f"reference and dt rows with {','.join(base)}")

    def on_reference(cfg) -> None:
        print(f"reference: {cfg}")
        print("| dt / settings | " + " | ".join(h for h, _ in FIELDS.values()) + " |")
        print("|---|---|---|---|---|---|---|---|---|---|")

    def on_row(r: dict) -> None:
        cells = [format(r[k], fmt) for k, (_, fmt) in FIELDS.items()]
        print(f"| {r['label']} | " + " | ".join(cells) + " |", flush=True)

    res = compare(a.task, a.hand, a.num_envs, a.steps, a.dts, a.ref, a.variants, base, device,
                  on_reference, on_row)  # fmt: skip
    if a.result:
        topic = f"dt check against a 1/{a.ref:g} reference"
        cmd = [command_line("bench/dt_accuracy.py", argv)]
        write_result(a.result, "dt_check", topic, figures(res), device, cmd, {"sim": base} if base else {})


if __name__ == "__main__":
    sys.exit(run_main(main))

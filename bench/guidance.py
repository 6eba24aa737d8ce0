"""Guidance cost per control step (Algorithm 1: 9 candidates x N envs: FK, J, G+, log, energy), robot-vision
cost (camera render, frame history, frozen encoder), and seconds per rsl_rl iteration of PPO, DexMani and VT.

    python bench/guidance.py --vision-envs 8192 --iterations 2 --steps 10 --sensor --json runs/gpu/vision.json
    python bench/guidance.py --device cpu --num-envs 4 --steps 1 --vision-envs 2 --iterations 1 \\
        --iter-envs 2 --preset cpu                                                     # CPU smoke run

Prints the device, the configuration and per-part milliseconds (CUDA events, medians over --steps; CPU: wall
time). Parts:

- guidance (--num-envs): the three launches of Algorithm 1 and the whole step, with a host-sync check on CUDA.
- vision (--vision-envs): the camera's render per backend (raycast: fused trace + shade, replayed as one
  graph; its G-buffer trace and shading alone; SensorCamera with --sensor), the frame history push against
  the shift it replaced, and the frozen encoder per call as it ran before (float normalisation,
  nn.MultiheadAttention), eager, eager + CUDA graph, compiled, compiled + CUDA graph — with TFLOP/s
  (torch's FLOP counter) and GB/s of a modelled traffic (``encoder_traffic_bytes``).
- iterations (--iterations): PPO, DexMani (z every --encode-every steps and every step, the paper's
  setting) and VT, one env, the same PPO settings, each assembled by ``rl/build.py`` as ``train/run.py``
  assembles it (PPO steps the task env itself; the others their method wrapper) and run by its
  ``DexOnPolicyRunner`` with the training logger on (sync-free episode sums, TensorBoard into a temporary
  folder) and no checkpoint writes; each run's rollout split (task env.step, render, frame history, encoder,
  guidance, rest) from CUDA events around those calls, then the ratios to PPO and render / encoder
  milliseconds per control step.

``--json`` writes every figure with the device and library versions (atomic write).
Target (docs/architecture.md): whole guidance <= 1 ms per control step at 8192 envs on an H100.
"""

from __future__ import annotations

import argparse
import sys

import torch

from dexmani_warp.benchmarks.guidance import figure_rows, run
from dexmani_warp.benchmarks.guidance_iteration import Progress
from dexmani_warp.benchmarks.record import command_line, write_result

NAMES = {"ppo": "PPO", "dexmani": "DexMani", "vt": "VT"}


class Printer(Progress):
    """Prints each figure of the benchmark as it is measured."""

    def device(self, versions: dict) -> None:
        libs = "  ".join(f"{k} {v}" for k, v in versions.items() if k != "device")
        print(f"device: {versions['device']}  {libs}")

    def guidance_header(self, hand, dofs, envs, candidates, prior, z_dim, energy_hidden) -> None:
        print(f"guidance  hand={hand} D={dofs} envs={envs} candidates={candidates} prior={prior} "
              f"(z_dim {z_dim}, energy_hidden {energy_hidden})")  # fmt: skip

    def guidance_part(self, name: str, ms: float) -> None:
        print(f"  {name:42s} {ms:8.3f} ms / control step")

    def guidance_syncs(self, verdict: str) -> None:
        print(f"  host synchronisations in the guidance step: {verdict}")

    def vision_header(self, task, hand, envs, image, history, prior) -> None:
        print(f"vision    task={task} hand={hand} envs={envs} image={image}px history={history} "
              f"prior={prior}")  # fmt: skip

    def vision_row(self, label: str, value: float, unit: str) -> None:
        print(f"  {label:50s} {value:8.3f} {unit}", flush=True)

    def encoder_cost(self, flops: float, traffic: float) -> None:
        print(f"  encoder: {flops / 1e12:.3g} TFLOP and {traffic / 1e9:.3g} GB modelled traffic per call "
              f"(dexmani_warp.benchmarks.guidance_vision: encoder_traffic_bytes)")  # fmt: skip

    def encoder_rate(self, tflops: float, gbps: float) -> None:
        print(f"  {'':50s} {tflops:8.3g} TFLOP/s, {gbps:.4g} GB/s", flush=True)

    def compile_time(self, seconds: float) -> None:
        print(f"  {'torch.compile of the encoder (first call)':50s} {seconds:8.1f} s")

    def encoder_diff(self, diff: float) -> None:
        print(f"  {'|z - z before| max (bf16 autocast both)':50s} {diff:8.4f}")

    def iteration_header(self, args, envs: int, steps_per_iter: int) -> None:
        print(
            f"iteration task={args.task} hand={args.hand} envs={envs} PPO preset={args.preset} "
            f"steps/iter={steps_per_iter} SimCfg overrides={args.sim or 'none'} "
            f"encoder={args.encoder} runner=DexOnPolicyRunner (rl/build.py)"
        )

    def shared_encoder(self, method: str) -> None:
        print(f"  ({method}: random weights; its encoder is the DexMani prior's, same shapes)")

    def iteration_run(self, r: dict, args, syncs) -> None:
        method, every, td, ud = r["method"], r["encode_every"], r["s_per_iter"], r["update_s"]
        nan = "; rsl_rl NaN check on" if r["nan_check"] else ""
        compiled = ", torch.compile" if "compile" in args.encoder else ""
        paper = " (the paper)" if every == 1 else ""
        enc = "" if method == "ppo" else f"encoder every {every}{compiled}{paper}; "
        tg = r["parts_s"].get("guidance", 0.0)
        print(
            f"  {NAMES.get(method, method):8s} {td:8.3f} s / iteration  ({r['x_ppo']:.2f}x PPO; {enc}rollout "
            f"{td - ud:.3f} s, update {ud:.3f} s; guidance {tg:.3f} s{nan})",
            flush=True,
        )
        calls = r["calls_per_iter"]
        for name, sec in r["rollout_split"]:  # GPU time between CUDA events; rest = rollout minus the parts
            key = name.strip()
            c = f" ({calls[key]:.0f} calls)" if key in calls else ""
            print(f"      {name:28s} {sec:7.3f} s{c}", flush=True)
        if syncs is not None:  # CUDA only
            print(f"      host syncs in one rollout step (torch): {len(syncs)} {syncs[:3]}", flush=True)

    def summary(self, rows: list[dict]) -> None:
        """s / iteration and x PPO per run, render and encoder ms per control step."""
        print("summary (without rsl_rl's NaN check)")
        for r in rows:
            if r["nan_check"]:
                continue
            label = r["method"] + ("" if r["method"] == "ppo" else f", z every {r['encode_every']}")
            extra = ""
            if "render_ms_per_step" in r:
                extra = (
                    f"; render {r['render_ms_per_step']:.2f} ms / step, frame history "
                    f"{r['frame_history_ms_per_step']:.2f} ms / step, encoder {r['encoder_ms_per_call']:.2f} "
                    f"ms / call = {r['encoder_ms_per_step']:.2f} ms / step"
                )
            x = f"{r['s_per_iter']:7.3f} s / iteration = {r['x_ppo']:.2f}x PPO"
            print(f"  {label:18s} {x}{extra}", flush=True)


def main(argv=None) -> None:
    from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, add_num_envs, sim_fields

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    cuda = torch.cuda.is_available()
    add_num_envs(ap, 8192, "of the guidance benchmark (0 = skip)", aliases=("--envs",))
    ap.add_argument("--candidates", type=int, default=8, help="K perturbed candidates (+ a0)")
    ap.add_argument("--hand", default="leap")
    ap.add_argument("--task", default="cap", help="task of the vision and iteration benchmarks")
    ap.add_argument("--prior", default=None, help="frozen DexMani prior .pt (default: shipped, else random)")
    add_device(ap, resolve=True)
    ap.add_argument("--steps", type=int, default=20, help="timed repetitions (median reported)")
    ap.add_argument("--vision-envs", type=int, default=0, help="envs for the vision benchmark (0 = skip)")
    ap.add_argument("--sensor", action="store_true", help="also time the SensorCamera backend (before)")
    ap.add_argument(
        "--render-orders",
        nargs="*",
        default=[],
        help="with --sensor: also time SensorCamera's raytrace in these CameraConfig.render_order values\n"
        "(view, tiled; each compiles another render kernel)",
    )
    ap.add_argument("--iterations", type=int, default=0, help="timed rsl_rl iterations per run (0 = skip)")
    ap.add_argument(
        "--iter-envs",
        type=int,
        default=8192,
        help="envs of the iteration benchmark (one env if = --vision-envs)",
    )
    ap.add_argument(
        "--methods", nargs="*", default=["dexmani", "vt"], help="methods timed against PPO (dexmani, vt, ...)"
    )
    ap.add_argument(
        "--encode-every",
        type=int,
        default=4,
        help="z every N steps in the iteration runs (DexMani also runs at 1, the paper's setting)",
    )
    ap.add_argument(
        "--encoder",
        choices=["eager", "graph", "compile", "compile+graph"],
        default="compile+graph" if cuda else "eager",
        help="encoder path of the iteration runs (default: training's: compile+graph on CUDA, eager on CPU)",
    )
    ap.add_argument(
        "--nan-check",
        action="store_true",
        help="also time PPO and the last run with rsl_rl's per-step NaN check on (host syncs)",
    )
    ap.add_argument(
        "--preset", default="throughput", help="PPO preset of the iteration benchmark (rl/ppo.py)"
    )
    add_env_overrides(ap, SIM_PATHS, "sim.collide_every=2")
    ap.add_argument("--json", default=None, help="write every figure, device and versions to this file")
    ap.add_argument("--result", default=None, metavar="DIR", help="also write DIR/result.json (the figures)")
    args = ap.parse_args(argv)
    args.sim = sim_fields(args.env)
    torch.set_num_threads(1) if args.device == "cpu" else None
    out = run(args, Printer())
    if args.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(args.json, out, indent=1)
        print(f"wrote {args.json}")
    if args.result:
        cmd = [command_line("bench/guidance.py", argv)]
        topic = "guidance, vision and PPO vs DexMani iteration time"
        write_result(args.result, "guidance", topic, figure_rows(out), args.device, cmd,
                     {"sim": args.sim} if args.sim else {})  # fmt: skip


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

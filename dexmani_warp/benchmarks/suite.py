"""The benchmark suite: run the bench/*.py scripts on this machine and record each step in results/.

    python bench/suite.py throughput            # LEAP + cap, 8192 worlds: the defaults, with resets in every
                                                # step, and the paper protocol (a few minutes)
    python bench/suite.py grid                  # every hand on cap and every task on LEAP at 8192; peaks
    python bench/suite.py accuracy              # the dt check at scale (256 worlds, 100 steps, 1/960 ref)
    python bench/suite.py profile               # step profile + kernel trace, guidance, vision, kernels
    python bench/suite.py train                 # PPO (86 iterations) and DexMani (30) on LEAP + cap
    python bench/suite.py signal                # the guidance's signal on LEAP + cap, rotate, faucet
    python bench/suite.py signal --checkpoint runs/cap_leap_ppo/checkpoint.pt --prior runs/prior/frozen.pt
    python bench/suite.py all --out results/2026-12-20_h100_all
    python bench/suite.py throughput --env sim.njmax=200 sim.tolerance=1e-6   # the steps on other settings
    python bench/suite.py throughput --device cpu --tiny                 # a CPU smoke run (seconds)

Needs only the project installed (editable) and this checkout (the steps run bench/*.py and train/run.py from
it, each in its own process, on ``--device``). A step's figures come from the files it writes (its own
``result.json`` through ``--result``, the throughput rows of ``rows.json``, a training's run folder), never
from its printed output (``dexmani_warp/benchmarks/suite_steps.py``). Every step ends as
``<out>/<step>/result.json`` (schema: ``dexmani_warp/results.py``), written atomically as it finishes, with
its log beside it when that is small; a step whose result.json exists is skipped, so rerunning the same
command after an interruption resumes (``--force`` reruns; on another day pass the same ``--out``). Training
steps resume their run folder (``--work``).
``--out`` defaults to ``results/<date>_<gpu>_<preset>`` in this checkout;
``python bench/report_benchmarks.py`` then regenerates docs/benchmarks.md and the README's status table from
results/.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import threading
import time
from pathlib import Path

from dexmani_warp import results as R
from dexmani_warp.benchmarks.record import ROOT
from dexmani_warp.benchmarks.suite_steps import PRESETS, Step, steps_of
from dexmani_warp.cli import SIM_PATHS, add_device, add_env_overrides, add_out, sim_fields

LOG_LIMIT = 64_000  # bytes of a step's log kept beside its result.json (the tail, when longer)
# Warp's start-up block and per-module load lines: thousands of lines that say nothing about the figures
NOISE_PREFIXES = ("   CUDA Toolkit", "   Devices:", "   Kernel cache:", '     "', "     /")


def noise(line: str) -> bool:
    """Is ``line`` one of Warp's start-up or module-load lines (dropped from a step's log)?"""
    if line.startswith("Module ") and " load on device" in line:
        return True
    if line.startswith("Warp ") and " initialized" in line:
        return True
    return line.startswith(NOISE_PREFIXES)


# ----------------------------------------------------------------------------------------------- run
def run_step(step: Step, folder: Path, a, env: dict, timeout: float | None) -> bool:
    """Run ``step`` into ``folder``; True when its result.json was written."""
    folder.mkdir(parents=True, exist_ok=True)
    argv = [x.replace("{folder}", str(folder)) for x in step.argv]
    step.argv = argv
    try:  # the recorded command names the step folder as it sits in this checkout
        shown = [x.replace(str(folder), str(folder.resolve().relative_to(ROOT))) for x in argv]
    except ValueError:
        shown = argv
    if step.kind == "train" and (Path(argv[argv.index("--out") + 1]) / "checkpoint.pt").exists():
        argv = [*argv, "--resume"]  # an interrupted training continues from its last chunk
    for stale in ("rows.json", "result.json"):  # an interrupted attempt's files are not this attempt's
        (folder / stale).unlink(missing_ok=True)
    cmd = ["python", *shown]
    print(f"[suite] {folder.name}: {' '.join(cmd)}", flush=True)
    t0 = time.perf_counter()
    log = []
    with subprocess.Popen(
        [sys.executable, *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    ) as proc:
        # a step that hangs without printing is killed too (the watchdog does not wait for a line)
        watchdog = threading.Timer(timeout, proc.kill) if timeout else None
        if watchdog:
            watchdog.start()
        try:
            for line in proc.stdout:
                if noise(line):
                    continue
                log.append(line)
                if a.verbose or line.startswith(("|", "device", "  ")):
                    print(f"  {line}", end="", flush=True)
        finally:
            proc.wait()
            if watchdog:
                watchdog.cancel()
    if timeout and time.perf_counter() - t0 >= timeout:
        log.append(f"[suite] killed after {timeout:.0f} s (--step-timeout)\n")
    text = "".join(log)
    seconds = time.perf_counter() - t0
    keep = (
        text
        if len(text) <= LOG_LIMIT
        else f"[suite] first {len(text) - LOG_LIMIT} bytes cut\n" + text[-LOG_LIMIT:]
    )
    (folder / "log.txt").write_text(keep)
    if proc.returncode != 0:
        (folder / "result.json").unlink(missing_ok=True)  # what the step wrote is not a finished result
        print(
            f"[suite] {folder.name}: exit {proc.returncode} after {seconds:.0f} s; see {folder}/log.txt",
            flush=True,
        )
        return False
    try:
        figures = step.read(step, folder, a)
    except Exception as e:  # a step whose files cannot be read is a failed step, not a crashed suite
        (folder / "result.json").unlink(missing_ok=True)
        print(f"[suite] {folder.name}: unreadable result ({type(e).__name__}: {e}); see {folder}/log.txt")
        return False
    date, clock = R.now()
    result = {
        "schema": R.SCHEMA,
        "kind": step.kind,
        "topic": step.topic,
        "date": date,
        "time": clock,
        "commit": env["commit"],
        "device": env["device"],
        "versions": env["versions"],
        "command": [" ".join(cmd)],
        "settings": {"sim": list(a.sim)} if a.sim else {},
        "figures": figures,
        "notes": f"bench/suite.py step; {seconds:.0f} s wall including the process start and kernel loads"
        + ("; --tiny (smoke-test sizes)" if a.tiny else ""),
        "files": {"log.txt": "the step's output (Warp module-load lines dropped)", **step.files},
    }
    result["files"] = {k: v for k, v in result["files"].items() if (folder / k).exists()}
    R.write(folder, result)
    print(
        f"[suite] {folder.name}: {len(figures)} rows in {seconds:.0f} s -> {folder}/result.json", flush=True
    )
    return True


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("preset", choices=(*PRESETS, "all"), help="which steps to run (all: every preset in turn)")
    add_out(p, "run folder (default: results/<date>_<gpu>_<preset> here)")
    add_device(p)
    p.add_argument(
        "--tiny", action="store_true", help="smoke-test sizes (a few worlds and steps), e.g. on a CPU"
    )
    add_env_overrides(p, f"{SIM_PATHS}, for every step", "sim.njmax=200")
    p.add_argument("--force", action="store_true", help="rerun steps whose result.json exists")
    p.add_argument(
        "--only", nargs="*", default=None, metavar="STEP", help="run only these steps of the preset"
    )
    p.add_argument(
        "--work", default=None, help="training run folders (default: runs/suite/<out folder name>)"
    )
    p.add_argument(
        "--step-timeout", type=float, default=0, help="kill a step after this many seconds (0: never)"
    )
    p.add_argument(
        "--keep-traces", action="store_true", help="keep the profile step's Chrome trace (megabytes)"
    )
    p.add_argument("--verbose", action="store_true", help="print every line of the steps' output")
    sig = p.add_argument_group("signal preset")
    sig.add_argument("--checkpoint", default=None, help="also probe the states of this PPO checkpoint.pt")
    sig.add_argument("--prior", default=None, help="frozen dexmani prior (default: the shipped one)")
    sig.add_argument(
        "--tactile-model", default="proportional", choices=("proportional", "literal"), help="sensor model"
    )
    sig.add_argument("--protocol", default=None, help="task protocol of the random-action steps")
    sig.add_argument("--states", type=int, default=120,
                     help="states per round of each probe (groups of 9 replicas; --tiny: 2)")  # fmt: skip
    sig.add_argument("--action-std", type=float, default=0.8, help="std of the random actions")
    sig.add_argument("--rounds", type=int, default=12, help="rounds at most per probe (until 1000 states)")
    sig.add_argument("--gap", type=int, default=10, help="policy control steps between a probe's rounds")
    sig.add_argument("--probe-minutes", type=float, default=None, help="a probe starts no round after this")
    a = p.parse_args(argv)
    a.sim = sim_fields(a.env)
    import torch

    a.device = a.device or ("cuda" if torch.cuda.is_available() else "cpu")
    if a.device.startswith("cuda") and not torch.cuda.is_available():
        p.error(f"--device {a.device}: torch sees no CUDA device (use --device cpu --tiny for a smoke run)")
    R.sim_resolved(a.sim)  # a bad --env entry stops here, naming the field, before any step runs
    for opt in ("checkpoint", "prior"):
        if getattr(a, opt) and not Path(getattr(a, opt)).is_file():
            p.error(f"--{opt} {getattr(a, opt)}: no such file")
    env = {"device": R.device_info(a.device), "versions": R.versions(), "commit": R.git_commit(ROOT)}
    out = Path(a.out) if a.out else ROOT / "results" / f"{R.now()[0]}_{env['device']['gpu']}_{a.preset}"
    a.work = a.work or str(Path("runs") / "suite" / out.name)  # relative: the steps run in this checkout
    presets = PRESETS if a.preset == "all" else (a.preset,)
    steps = [
        (f"{pr}_{s.name}" if a.preset == "all" else s.name, s) for pr in presets for s in steps_of(pr, a)
    ]
    if a.only is not None:
        names = {n for n, _ in steps}
        bad = sorted(set(a.only) - names)
        if bad:
            p.error(f"--only {' '.join(bad)}: not a step of {a.preset} (steps: {', '.join(sorted(names))})")
        steps = [(n, s) for n, s in steps if n in a.only]
    print(f"[suite] {a.preset} on {env['device']['name']} ({a.device}), commit {env['commit']}, out {out}")
    from tqdm import tqdm

    failed = []
    for name, step in tqdm(steps, desc="suite", unit="step", disable=len(steps) < 2):
        folder = out / name
        if (folder / "result.json").exists() and not a.force:
            print(f"[suite] {name}: done before ({folder}/result.json), skipped (--force reruns)")
            continue
        if not run_step(step, folder, a, env, a.step_timeout or None):
            failed.append(name)
    if failed:
        print(f"[suite] failed: {', '.join(failed)}; rerun the same command to retry them")
        return 1
    print(f"[suite] done: {out}  (python bench/report_benchmarks.py regenerates docs/benchmarks.md)")
    return 0


def cli() -> int:
    """The console entry point: ``main`` with one-line errors (``dexmani_warp.cli.run_main``)."""
    from dexmani_warp.cli import run_main

    return run_main(main)

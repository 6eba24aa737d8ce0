"""Queue the paper's experiments: one run folder per (method, task, hand, guidance, training seed).

    python train/experiments.py decisive                          # PPO, DexMani, -zero, -shuffled: LEAP cap
    python train/experiments.py table1 --parallel 2               # two runs at once on this GPU
    python train/experiments.py table1 --print > jobs.txt         # one command line per pending run
    python train/experiments.py ablation --only cap_leap_dexmani_zero_s1   # one run (skips / resumes itself)

Every run of a queue has the same env-step budget (converted to iterations: budget / (num_envs x
steps_per_env), rounded up) and the same settings; each is ``python train/run.py ... --no-eval`` then
``python train/evaluate.py RUN ...`` (the paper's protocol), in ``<results>/runs/<task>_<hand>_<method>
[_<guidance>]_s<seed>``. A run folder is shared by every grid that contains the run (Table 4 is measured on
Table 1's runs). Resumable: a run whose ``eval_<tag>.json`` exists is skipped, a trained one is only
evaluated, an interrupted one continues with ``--resume`` from its checkpoint; ``experiment.json`` in each
folder records the settings, and a queue with other settings refuses to touch the folder. ``--print`` lists
the pending commands one per line (for a SLURM job array or any launcher; re-print after an interruption for
the resume commands, or hand out ``--only NAME`` lines, which decide by themselves) and writes nothing: a
queue records ``experiment.json`` when it starts a run, and a printed run's checkpoint records its settings,
which ``train/run.py --resume`` holds it to.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from dexmani_warp.cli import add_device, add_num_envs
from dexmani_warp.hands.registry import TRANSFER_HANDS
from dexmani_warp.registry import guided_methods, method_names, task_names, task_spec
from dexmani_warp.rl.ppo import PRESETS
from dexmani_warp.runs import QUEUE_FILES

# the queue's files in each run folder (train/run.py leaves them in place when it claims the folder)
RECORD_FILE, LOG_FILE = QUEUE_FILES

ROOT = Path(__file__).resolve().parents[2]  # the checkout: each run is a train/run.py process
GUIDANCE_MODES = ("energy", "zero", "shuffled", "greedy-m")
# env-steps per training run: each task's TaskSpec.budget (dexmani_warp.registry). VTDexManip (the
# environments the paper adapts) trains PPO for 2,500 iterations x 32 steps x 200 envs = 16.0 M env-steps on
# the cap and 2,100 iterations (13.44 M) on the faucet; Rotate Object gets the cap's budget. --budget
# replaces them for every task.


def budgets() -> dict[str, int]:
    """Env-steps per run by task (every registered task)."""
    return {t: task_spec(t).budget for t in task_names()}


def _grid(methods, tasks, hands, guidance=("energy",)) -> list[tuple[str, str, str, str | None]]:
    return [
        (m, t, h, g if m in guided_methods() else None)
        for t in tasks
        for h in hands
        for m in methods
        for g in (guidance if m in guided_methods() else (None,))
    ]


GRIDS: dict[str, list[tuple[str, str, str, str | None]]] = {
    # Table 1: every method on the three LEAP tasks (Table 4, execution quality, uses the same runs)
    "table1": _grid(method_names(table="table1"), task_names(table="table1"), ("leap",)),
    # Table 2: cross-hand transfer on the cap
    "table2": _grid(method_names(table="table2"), task_names(table="table2"), TRANSFER_HANDS),
    # Table 3: DexMani's guidance ablations on the paper's two ablation tasks (Unscrew, Faucet), LEAP
    "ablation": [("dexmani", t, "leap", g) for t in task_names(table="table3") for g in GUIDANCE_MODES],
    # the first comparison to run: does the guidance help beyond PPO and beyond zero / shuffled guidance?
    "decisive": [("ppo", "cap", "leap", None)]
    + [("dexmani", "cap", "leap", g) for g in ("energy", "zero", "shuffled")],
    "quality": _grid(method_names(table="table4"), task_names(table="table4"), ("leap",)),
}
GRIDS["all"] = list(dict.fromkeys(x for k in ("decisive", "table1", "ablation", "table2") for x in GRIDS[k]))


@dataclass(frozen=True)
class RunSpec:
    """One training run of a queue."""

    method: str
    task: str
    hand: str
    guidance: str | None  # None for methods without guidance
    seed: int

    @property
    def name(self) -> str:
        hand = Path(self.hand).stem if self.hand.endswith((".usda", ".usd", ".urdf")) else self.hand
        g = f"_{self.guidance}" if self.guidance not in (None, "energy") else ""
        return f"{self.task}_{hand}_{self.method}{g}_s{self.seed}"


def grid_runs(grid: str, seeds: int) -> list[RunSpec]:
    """The runs of ``grid``, seed-major (every method's seed 0 first, so partial results compare)."""
    if grid not in GRIDS:
        raise SystemExit(f"GRID {grid!r}: expected one of {sorted(GRIDS)}")
    return [RunSpec(m, t, h, g, s) for s in range(seeds) for (m, t, h, g) in GRIDS[grid]]


# ---- settings and commands ---------------------------------------------------------------------------------
def steps_per_iteration(preset: str, num_envs: int | None) -> tuple[int, int]:
    """(num_envs, steps per env and iteration) of a rsl_rl preset (dexmani_warp.rl.ppo)."""
    from dexmani_warp.rl.ppo import ppo_preset

    try:
        p = ppo_preset(preset)
    except ValueError as err:
        raise SystemExit(f"--preset: {err}") from None
    return num_envs or p.num_envs, p.num_steps_per_env


def effective_preset(a: argparse.Namespace) -> str:
    """The PPO preset the runs train with: the protocol's own where it fixes one (``ppo.preset``: the
    ``paper`` protocol's is ``paper``), else ``--preset``; the budget's iterations are counted in it."""
    from dexmani_warp.cli import quiet_startup

    quiet_startup()  # the protocols live in the task package, which starts Warp: no greeting on stdout
    from dexmani_warp.rl.ppo import ppo_overrides

    try:
        fixed, _ = ppo_overrides([], a.protocol or "default")
    except ValueError as err:
        raise SystemExit(f"--protocol: {err}") from None
    return fixed or a.preset


def run_settings(spec: RunSpec, a: argparse.Namespace) -> dict:
    """What makes two runs comparable: recorded in experiment.json, checked before a folder is reused."""
    preset = effective_preset(a)
    n, steps = steps_per_iteration(preset, a.num_envs)
    budget = a.budget or task_spec(spec.task).budget
    iters = math.ceil(budget / (n * steps))
    return {
        "run": {
            "task": spec.task,
            "hand": spec.hand,
            "method": spec.method,
            "guidance": spec.guidance,
            "seed": spec.seed,
        },  # fmt: skip
        "budget": budget,
        "iterations": iters,
        "env_steps": iters * n * steps,
        "preset": preset,
        "num_envs": n,
        "steps_per_env": steps,
        "protocol": a.protocol,
        "prior": prior_path(spec, a),
        "extra": a.extra,
    }


def prior_path(spec: RunSpec, a: argparse.Namespace) -> str | None:
    """The frozen prior the run uses (``--priors DIR``/<variant>.pt, else the shipped default); None: ppo."""
    if spec.method == "ppo":
        return None
    if a.priors:
        return os.path.join(a.priors, f"{spec.method}.pt")  # the prior variant is named like the method
    from dexmani_warp.prior.frozen import default_prior_path

    return str(default_prior_path(spec.method))


def _script(name: str) -> str:
    return os.path.relpath(ROOT / "train" / name)


def train_command(spec: RunSpec, a, out: str, iterations: int, resume: bool, python: str) -> list[str]:
    cmd = [python, _script("run.py"), "--task", spec.task, "--hand", spec.hand, "--method", spec.method]
    if spec.guidance is not None:
        cmd += ["--guidance", spec.guidance]
    if a.priors and spec.method != "ppo":
        cmd += ["--prior", prior_path(spec, a)]
    preset = effective_preset(a)
    n, _ = steps_per_iteration(preset, a.num_envs)
    cmd += ["--seed", str(spec.seed), "--out", out, "--iterations", str(iterations)]
    cmd += ["--preset", preset, "--num-envs", str(n), "--no-eval"]
    if a.protocol:
        cmd += ["--protocol", a.protocol]
    if a.device:
        cmd += ["--device", a.device]
    if resume:
        cmd += ["--resume"]
    return cmd + shlex.split(a.extra)


def eval_command(a, out: str, python: str) -> list[str]:
    cmd = [python, _script("evaluate.py"), out, "--episodes-per-object", str(a.episodes_per_object)]
    cmd += ["--seeds", str(a.eval_seeds), "--policy", a.eval_policy, "--tag", eval_tag(a)]
    if a.eval_num_envs:
        cmd += ["--num-envs", str(a.eval_num_envs)]
    if a.device:
        cmd += ["--device", a.device]
    return cmd


def eval_tag(a) -> str:
    return a.eval_tag or f"{a.episodes_per_object}x{a.eval_seeds}"


# ---- state of a run ----------------------------------------------------------------------------------------
def trained_iterations(ckpt: Path) -> int:
    """Iterations a checkpoint of train/run.py has trained (``infos.next_iter``)."""
    import torch

    try:
        payload = torch.load(ckpt, map_location="cpu", weights_only=False, mmap=True)
    except Exception as err:  # a checkpoint is written atomically: a bad one is not ours to overwrite
        raise SystemExit(f"{ckpt}: unreadable checkpoint ({err}); move it away to restart the run") from None
    return int((payload.get("infos") or {}).get("next_iter", 0))


def plan(spec: RunSpec, a, python: str) -> dict:
    """State of one run and the commands that finish it: done | evaluate | resume | new | blocked."""
    out = os.path.join(a.results, "runs", spec.name)
    settings = run_settings(spec, a)
    rec = Path(out) / RECORD_FILE
    if rec.is_file():
        old = json.loads(rec.read_text())
        for k, v in settings.items():
            if k in old and old[k] != v:
                raise SystemExit(
                    f"{rec}: made with {k}={old[k]!r}, this queue has {k}={v!r}; use another --results "
                    "folder or remove the run folder"
                )
    step = {"spec": spec, "name": spec.name, "out": out, "settings": settings, "commands": []}
    if (Path(out) / f"eval_{eval_tag(a)}.json").is_file():
        return {**step, "state": "done"}
    prior = settings["prior"]
    ckpt = Path(out) / "checkpoint.pt"
    target = settings["iterations"]
    done_it = trained_iterations(ckpt) if ckpt.is_file() else 0
    if prior is not None and not os.path.isfile(prior):  # training and evaluation both load it
        v = spec.method
        how = (
            f"python train/pretrain.py --variant {v} --data data/human --out runs/prior/{v} --install-default"
        )
        return {**step, "state": "blocked", "why": f"missing prior {prior} (make it with: {how})"}
    cmds = []
    if done_it >= target:
        state = "evaluate"
    elif ckpt.is_file():
        state = "resume"
        cmds.append(train_command(spec, a, out, target - done_it, True, python))
    else:
        state = "new"
        cmds.append(train_command(spec, a, out, target, False, python))
    cmds.append(eval_command(a, out, python))
    return {**step, "state": state, "commands": cmds, "trained": done_it}


def write_record(p: dict) -> None:
    from dexmani_warp.atomic import atomic_write_json

    Path(p["out"]).mkdir(parents=True, exist_ok=True)
    atomic_write_json(Path(p["out"]) / RECORD_FILE, p["settings"], indent=1)


def curve_env_steps(out: str) -> int:
    try:
        rows = json.loads((Path(out) / "curve.json").read_text())
        return int(rows[-1]["env_steps"]) if rows else 0
    except (OSError, ValueError, KeyError, IndexError):
        return 0


def execute(p: dict) -> tuple[dict, int]:
    """Run a plan's commands one after another (output appended to <out>/queue.log); -> (plan, exit code)."""
    log = Path(p["out"]) / LOG_FILE
    with open(log, "a") as f:
        for cmd in p["commands"]:
            f.write(f"$ {shlex.join(cmd)}\n")
            f.flush()
            rc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT).returncode
            if rc != 0:
                f.write(f"[experiments] exit code {rc}\n")
                return p, rc
    return p, 0


# ---- CLI ---------------------------------------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("grid", help=f"one of {', '.join(GRIDS)}")
    p.add_argument("--seeds", type=int, default=3, help="training seeds 0..S-1 per configuration")
    p.add_argument(
        "--budget",
        type=int,
        default=None,
        help=f"env-steps per run, every task (default by task: {budgets()})",
    )
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default="throughput",
        help="PPO preset passed to run.py where the protocol fixes none (default throughput)",
    )
    add_num_envs(p, None, "per run (default: the preset's)")
    p.add_argument(
        "--protocol", default="paper", help="run.py --protocol (default paper; '' leaves the flag out)"
    )
    p.add_argument("--priors", default=None, help="folder of frozen priors <variant>.pt (default: shipped)")
    p.add_argument(
        "--extra", default="", help="more run.py arguments for every run, one string (--extra='--flag')"
    )
    add_device(p, help_extra="passed to run.py and evaluate.py")
    p.add_argument("--results", default="results", help="results folder (runs under <results>/runs/)")
    p.add_argument("--parallel", type=int, default=1, help="runs at once (subprocesses on the same GPU)")
    p.add_argument(
        "--print", action="store_true", help="list the pending commands, one per line; run nothing"
    )
    p.add_argument("--only", default="", help="comma list of run names of the grid to consider")
    p.add_argument("--episodes-per-object", type=int, default=1000, help="evaluation: per object and seed")
    p.add_argument("--eval-seeds", type=int, default=3, help="evaluation seeds")
    p.add_argument("--eval-policy", choices=("mean", "sample", "both"), default="mean")
    p.add_argument(
        "--eval-num-envs", type=int, default=None, help="evaluation worlds (default: evaluate.py's)"
    )
    p.add_argument("--eval-tag", default=None, help="eval_<tag>.json marks a run done (default: <E>x<S>)")
    a = p.parse_args(argv)
    for k in ("seeds", "parallel", "episodes_per_object", "eval_seeds"):
        if getattr(a, k) < 1:
            p.error(f"--{k.replace('_', '-')}: must be >= 1, got {getattr(a, k)}")
    if a.budget is not None and a.budget < 1:
        p.error(f"--budget: must be >= 1 env-step, got {a.budget}")
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    runs = grid_runs(a.grid, a.seeds)
    if a.only:
        names = {r.name: r for r in runs}
        want = [n for n in a.only.split(",") if n]
        bad = [n for n in want if n not in names]
        if bad:
            raise SystemExit(f"--only: {bad} not in grid {a.grid} ({', '.join(names)})")
        runs = [names[n] for n in want]
    python = "python" if a.print else sys.executable
    plans = [plan(r, a, python) for r in runs]
    for p in plans:
        if p["state"] == "done":
            print(f"# done: {p['name']}", file=sys.stderr)
        elif p["state"] == "blocked":
            print(f"# blocked: {p['name']}: {p['why']}", file=sys.stderr)
    todo = [p for p in plans if p["commands"]]
    if a.print:  # lists, writes nothing
        for p in todo:
            print(" && ".join(shlex.join(c) for c in p["commands"]))
        return 0
    for p in todo:
        write_record(p)
    from tqdm import tqdm

    before = {p["name"]: curve_env_steps(p["out"]) for p in todo}
    t0, failed = time.time(), []
    bar = tqdm(total=len(todo), desc=f"{a.grid} ({a.parallel} at once)", unit="run")
    with ThreadPoolExecutor(max_workers=a.parallel) as pool:
        futures = [pool.submit(execute, p) for p in todo]
        for fut in as_completed(futures):
            p, rc = fut.result()
            bar.update(1)
            bar.write(f"[experiments] {p['name']}: {p['state']} -> {'ok' if rc == 0 else f'exit {rc}'}")
            if rc != 0:
                failed.append(p)
    bar.close()
    minutes = (time.time() - t0) / 60
    trained = sum(curve_env_steps(p["out"]) - before[p["name"]] for p in todo)
    if todo:
        print(
            f"[experiments] {len(todo) - len(failed)}/{len(todo)} runs finished in {minutes:.1f} min wall, "
            f"{trained / 1e6:.2f} M env-steps trained ({trained / max(minutes * 60, 1e-9):.0f} env-steps/s "
            f"with {a.parallel} at once)"
        )
    for p in failed:
        print(f"[experiments] FAILED {p['name']}: see {Path(p['out']) / LOG_FILE}", file=sys.stderr)
    blocked = [p for p in plans if p["state"] == "blocked"]
    return 1 if failed or blocked else 0

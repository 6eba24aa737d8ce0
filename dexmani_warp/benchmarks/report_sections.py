"""The tables of docs/benchmarks.md: the measurement rows of results/ keyed by what was measured and its
settings, and one section per kind (``dexmani_warp.benchmarks.report`` assembles the page and the README
block)."""

from __future__ import annotations

import os
import re
import textwrap
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dexmani_warp import results as R


@dataclass
class Row:
    folder: Path  # the measurement folder
    result: dict  # its result.json
    index: int  # position of the row in figures
    data: dict  # the row
    settings: str  # "defaults" or the sim.* entries (--env) that give the row's SimCfg on today's defaults

    @property
    def date(self) -> str:
        return self.result["date"]

    @property
    def gpu(self) -> str:
        return self.result["device"]["gpu"]

    @property
    def device(self) -> str:
        return self.result["device"]["name"]


def rows_of(found: list[tuple[Path, dict]], kind: str, defaults: dict) -> list[Row]:
    out = []
    for folder, res in found:
        if res["kind"] != kind:
            continue
        for i, row in enumerate(res["figures"]):
            sim = row.get("sim_resolved")
            label = " ".join(f"sim.{s}" for s in R.sim_diff(sim, defaults)) if sim else "—"
            if kind == "sim_throughput":  # the task protocol and a staggered start are settings too
                extra = [f"protocol={row['protocol']}"] if row.get("protocol", "default") != "default" else []
                extra += ["random episode length"] if row.get("random_episode_length") else []
                label = " ".join(([label] if label else []) + extra)
            out.append(Row(folder, res, i, row, label or "defaults"))
    return out


def order(r: Row) -> tuple:
    """Chronological: date, then the optional UTC time of the run, then folder and row."""
    return (r.date, r.result.get("time", ""), str(r.folder), r.index)


def latest(rows: list[Row], key: Callable[[Row], tuple]) -> list[tuple[tuple, list[Row], list[Row]]]:
    """[(key, the rows of the newest result with that key, the older rows)], in first-seen key order."""
    groups: dict[tuple, list[Row]] = defaultdict(list)
    for r in rows:
        groups[key(r)].append(r)
    out = []
    for k, rs in groups.items():
        rs.sort(key=order)
        newest = rs[-1].folder
        out.append((k, [r for r in rs if r.folder == newest], [r for r in rs if r.folder != newest]))
    return out


# ------------------------------------------------------------------------------------------ formatting
def num(v, digits: int = 3) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int) or (isinstance(v, float) and abs(v) >= 1000):
        return f"{v:,.0f}"
    return f"{v:.{digits}f}"


def many(rows: list[Row], field: str, digits: int = 3, sep: str = " / ") -> str:
    vals = [r.data.get(field) for r in rows]
    return sep.join(num(v, digits) for v in vals) if any(v is not None for v in vals) else "—"


def link(folder: Path, base: Path) -> str:
    """``folder`` relative to the folder ``base`` of the page that links it, as a Markdown path."""
    return Path(os.path.relpath(folder, base)).as_posix() + "/"


def name(folder: Path) -> str:
    """A measurement's name: its folder, or run folder / step for a step of a bench/suite.py run."""
    return (
        folder.name if re.match(r"\d{4}-\d{2}-\d{2}_", folder.name) else f"{folder.parent.name}/{folder.name}"
    )


def src(rows: list[Row], base: Path) -> str:
    folders = sorted({r.folder for r in rows}, key=str)
    return ", ".join(f"[{name(f)}]({link(f, base)})" for f in folders)


def earlier(rows: list[Row], field: str, base: str, digits: int = 3) -> str:
    if not rows:
        return ""
    by: dict[Path, list[Row]] = defaultdict(list)
    for r in rows:
        by[r.folder].append(r)
    parts = [
        f"{many(rs, field, digits)} ([{rs[0].date}, {rs[0].gpu}]({link(f, base)}))" for f, rs in by.items()
    ]
    return "; ".join(reversed(parts))


def top(rows: list[Row], field: str):
    """The largest value of ``field`` over the repeats (None when no row has it)."""
    vals = [r.data[field] for r in rows if r.data.get(field) is not None]
    return max(vals) if vals else None


def total(rows: list[Row], field: str):
    """The sum of ``field`` over the repeats (None when no row has it)."""
    vals = [r.data[field] for r in rows if r.data.get(field) is not None]
    return sum(vals) if vals else None


def wrap(page: str) -> str:
    """Prose lines of ``page`` wrapped at 110 characters (tables, headings and code untouched)."""
    out, fence = [], False
    for line in page.split("\n"):
        if line.startswith("```"):
            fence = not fence
        if fence or len(line) <= 110 or line.startswith(("|", "#", " ")):
            out.append(line)
        else:
            out.append(textwrap.fill(line, width=110, break_on_hyphens=False, break_long_words=False))
    return "\n".join(out)


def table(head: list[str], body: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in body]
    return out


def code(s: str) -> str:
    return f"`{s}`" if s not in ("defaults", "—") else s


# --------------------------------------------------------------------------------------------- sections
INTRO = """# Benchmarks

Generated by `python bench/report_benchmarks.py` from the measurement record in `results/` — do not edit;
add a measurement and regenerate. Every figure links to its folder, whose `result.json` names the commit,
card, library versions and command that produced it. Settings are written as the `--env sim.*` entries that
give them on today's code ("defaults" = today's `SimCfg()`, `docs/config.md`), so a figure measured before
a default changed still says what it ran with. A table shows the latest figure per setting (several values
= the repeats of one run); "earlier" lists older figures of the same setting, newest first.

Reproduce on any CUDA machine with the project installed (`docs/tasks.md`, "Benchmarks"):

```bash
python bench/suite.py throughput          # LEAP + cap at 8192 worlds: defaults, resets every step, paper
python bench/suite.py all                 # throughput, grid, accuracy, profile, train
python bench/report_benchmarks.py         # this page and the README's status table
```

A fresh machine spends its first minutes compiling Warp, Newton and MuJoCo-Warp kernels (cached after that),
so the first step of a run is slower to start, not slower to step. Timings on shared CPU cores are noisy and
appear here only where a CPU figure is the point.
"""


def sec_throughput(found, defaults, base) -> list[str]:
    rows = rows_of(found, "sim_throughput", defaults)
    out = [
        "## Simulation throughput (`bench/sim_throughput.py`)",
        "",
        "Control env-steps/s of the whole `env.step` (physics graph, tactile, m_t, observations, rewards, "
        "masked resets) under random actions, tactile and m_t on, dt 1/240 (12 substeps per 20 Hz control "
        "step); "
        '"physics-only" replays the captured substep graph and sensing alone with the same moving targets. '
        "Rows and contacts peak: the most constraint rows of one world at a step's end and the most contacts "
        "per world of one collision pass (against `njmax` / `nconmax`); overflow counts world-steps past "
        "`njmax`. Target: ≥ 200,000 control env-steps/s for LEAP + cap at 8192 worlds on an H100 "
        "(`docs/architecture.md`).",
        "",
    ]
    groups = latest(rows, lambda r: (r.data["hand"], r.data["task"], r.data["num_envs"], r.settings, r.gpu))
    head = [
        "hand",
        "task",
        "N",
        "settings",
        "control env-steps/s",
        "physics-only",
        "ms / step",
        "rows / contacts peak",
        "row overflow",
        "card",
        "date",
        "source",
        "earlier",
    ]

    def line(k, new, old):
        peaks = (
            f"{num(top(new, 'rows_peak'))} / {num(top(new, 'contacts_peak'), 1)}"
            if "rows_peak" in new[0].data
            else "—"
        )
        return [
            k[0],
            k[1],
            str(k[2]),
            code(k[3]),
            many(new, "control_steps_per_s"),
            many(new, "physics_only_control_steps_per_s"),
            many(new, "ms_per_control_step", 1),
            peaks,
            num(total(new, "row_overflow")),
            new[0].gpu,
            new[0].date,
            src(new, base),
            earlier(old, "control_steps_per_s", base),
        ]

    now = [g for g in groups if g[0][3] == "defaults"]
    other = sorted(
        (g for g in groups if g[0][3] != "defaults"),
        key=lambda g: (
            g[0][0] != "leap",
            g[0][0],
            g[0][1],
            -g[0][2],
            -max(r.data["control_steps_per_s"] for r in g[1]),
        ),
    )
    out += ["### On today's defaults", ""] + table(head, [line(*g) for g in now] or [["—"] * len(head)])
    out += ["", "### Other settings (fastest first per hand, task and N)", ""]
    out += table(head, [line(*g) for g in other])
    return out + [""]


def sec_dt(found, defaults, base) -> list[str]:
    rows = rows_of(found, "dt_check", defaults)
    out = [
        "## Accuracy against a finer dt (`bench/dt_accuracy.py`)",
        "",
        "The same worlds from the same state under the same low-pass random actions, against a reference at "
        "a finer dt: the cap angle error at the end (median and p90 over worlds), the fingertip normal-force "
        "error (RMS over time, worlds and fingers; the reference's own RMS for scale), the agreement of the "
        "binary contacts (0.01 N) and the row's largest fingertip force. Contact-rich rollouts diverge "
        "chaotically at every setting and GPU atomics make each run's reference differ, so compare rows of "
        "one run (one source folder and call) with each other, not across runs.",
        "",
    ]
    for r in rows:
        ref = r.data.get("reference_resolved")
        r.data["_ref"] = " ".join(R.sim_diff(ref, defaults)) if ref else "—"
    groups = latest(
        rows,
        lambda r: (
            r.data["num_envs"],
            r.data["steps"],
            r.settings,
            r.data["_ref"],
            r.gpu,
            r.folder.name,
            r.data.get("call"),
        ),
    )
    head = [
        "N × steps",
        "settings",
        "reference",
        "median / p90 Δθ [rad]",
        "force RMS err [N]",
        "ref force RMS [N]",
        "contact agreement",
        "max force [N]",
        "card",
        "date",
        "source",
    ]
    body = []
    for k, new, _ in sorted(groups, key=lambda g: (g[1][0].date, g[0][5], g[0][6] or 0, g[1][0].index)):
        r = new[0]
        call = f", call {k[6]}" if k[6] else ""
        body.append(
            [
                f"{k[0]} × {k[1]}",
                code(k[2]),
                code(k[3]),
                f"{num(r.data.get('angle_err_median_rad'))} / {num(r.data.get('angle_err_p90_rad'))}",
                num(r.data.get("force_rms_err_n"), 2),
                num(r.data.get("ref_force_rms_n"), 2),
                num(r.data.get("contact_agreement")),
                num(r.data.get("max_force_n"), 0),
                r.gpu,
                r.date,
                src(new, base) + call,
            ]
        )
    return out + table(head, body) + [""]


PROFILE_PARTS = (
    ("collide (1 pass)", "collide"),
    ("MuJoCo-Warp solver.step (1 substep)", "solver.step"),
    ("physics graph", "physics graph"),
    ("tactile + m_t (torch + kernels)", "tactile + m_t"),
    ("observations (TensorDict)", "observations"),
    ("full env.step", "full env.step"),
)


def sec_profile(found, defaults, base) -> list[str]:
    rows = rows_of(found, "sim_profile", defaults)
    out = [
        "## Where a control step goes (`bench/sim_profile.py`, `bench/trace_summary.py`)",
        "",
        "Each part of a LEAP + cap control step timed alone (ms; collide and solver.step are one pass / one "
        "substep, × 12 per control step), the contacts and constraint rows per world, the solver iterations "
        "a world needs, and — where a kernel trace was taken — the recorded GPU time per control step by "
        "part. "
        "With the default conditional solver loop the loop body is a CUDA-graph node the profiler does not "
        "record; `--env sim.solver_loop=unrolled` (same physics) shows every pass.",
        "",
    ]
    head = [
        "settings",
        "N",
        *[p[1] for p in PROFILE_PARTS],
        "contacts / rows per world",
        "solver its (mean)",
        "trace: narrow / solver / rest / broad",
        "card",
        "date",
        "source",
    ]
    body = []
    for r in sorted(rows, key=order):
        parts = r.data.get("parts_ms", {})

        def part(prefix, parts=parts):
            return next((num(v, 2) for k, v in parts.items() if k.startswith(prefix)), "—")

        tp = r.data.get("trace_parts_ms")
        trace = "—"
        if tp:
            keys = ("narrow phase", "solver passes", "rest", "broad phase")
            trace = " / ".join(next((num(v, 1) for k, v in tp.items() if k.startswith(p)), "—") for p in keys)
        body.append(
            [
                code(r.settings),
                str(r.data.get("num_envs")),
                *[part(p[0]) for p in PROFILE_PARTS],
                f"{num(r.data.get('contacts_mean'), 1)} / {num(r.data.get('rows_mean'), 1)}",
                num(r.data.get("solver_iterations_mean"), 2),
                trace,
                r.gpu,
                r.date,
                src([r], base),
            ]
        )
    return out + table(head, body) + [""]


def sec_guidance(found, defaults, base) -> list[str]:
    rows = rows_of(found, "guidance", defaults)
    out = [
        "## Guidance, vision and iteration time (`bench/guidance.py`)",
        "",
        "Guidance: Algorithm 1 for 8192 envs × 9 candidates with the shipped prior (LEAP, D = 16), ms per "
        "control step, CUDA-event medians (target ≤ 1 ms). Vision: 8192 cameras at 64² px and the frozen "
        "encoder over 8 frames. Iteration: one rsl_rl iteration (8192 envs × 16 steps, throughput preset), "
        "PPO against DexMani (target ≤ 1.15× PPO).",
        "",
    ]
    for section, field, unit in (
        ("guidance", "ms_per_step", "ms / step"),
        ("vision", "ms_per_step", "ms / step"),
    ):
        groups = latest(
            [r for r in rows if r.data["section"] == section and field in r.data],
            lambda r: (r.data["part"], r.gpu),
        )
        body = [
            [k[0], many(new, field), k[1], new[0].date, src(new, base), earlier(old, field, base)]
            for k, new, old in groups
        ]
        out += [f"### {section.capitalize()}", ""] + table(
            ["part", unit, "card", "date", "source", "earlier"], body
        )
        out.append("")
    groups = latest([r for r in rows if r.data["section"] == "iteration"], lambda r: (r.data["part"], r.gpu))
    body = [
        [
            k[0],
            many(new, "s_per_iteration"),
            many(new, "x_ppo", 2),
            many(new, "rollout_s"),
            many(new, "update_s"),
            k[1],
            new[0].date,
            src(new, base),
            earlier(old, "s_per_iteration", base),
        ]
        for k, new, old in groups
    ]
    out += ["### PPO against DexMani, seconds per iteration", ""]
    out += table(
        ["run", "s / iteration", "× PPO", "rollout s", "update s", "card", "date", "source", "earlier"], body
    )
    return out + [""]


def sec_simple(found, defaults, base, kind, title, text, cols, key) -> list[str]:
    rows = rows_of(found, kind, defaults)
    if not rows:
        return []
    groups = latest(rows, key)
    head = [c[0] for c in cols] + ["card", "date", "source"]
    body = [[c[1](new) for c in cols] + [new[0].gpu, new[0].date, src(new, base)] for _, new, _ in groups]
    return [f"## {title}", "", text, ""] + table(head, body) + [""]


def pm(d: dict, field: str, scale: float, digits: int) -> str:
    """``d[field]`` ± ``d[field + "_sem"]``, both times ``scale`` ("—" where the probe had no state)."""
    v, e = d.get(field), d.get(field + "_sem")
    if v is None:
        return "—"
    return f"{num(scale * v, digits)} ± {num(scale * e, digits)}" if e is not None else num(scale * v, digits)


def links(d: dict) -> str:
    """Spearman of the local energy with -d, another state's z and another state's m_t."""
    keys = tuple(f"energy_local_{k}_spearman" for k in ("flipped_d", "other_z", "other_m"))
    return " / ".join(num(d[k], 3) if d.get(k) is not None else "—" for k in keys)


def prior_name(d: dict) -> str:
    """A probed prior's file name and the start of its SHA-256 (two priors may share a name)."""
    sha = d.get("prior_sha256")
    return f"{Path(d['prior']).name} ({sha[:8]})" if sha else Path(d["prior"]).name


def f(field, digits=3):
    return lambda rs: many(rs, field, digits)


def success_at(curve: list[dict], env_steps: float):
    """Success rate of the last curve chunk at or below ``env_steps`` (None when the run stopped short)."""
    done = [c for c in curve if c.get("env_steps")]
    if not done or done[-1]["env_steps"] < env_steps * 0.98:
        return None
    best = [c for c in done if c["env_steps"] <= env_steps * 1.02]
    return best[-1]["success_rate"] if best else None


def sec_train(found, defaults, base) -> list[str]:
    rows = rows_of(found, "train", defaults)
    out = [
        "## Training runs (`train/run.py`), LEAP + Unscrew Cap",
        "",
        "Throughput preset (16 steps per iteration; 8192 envs where the row says so). Success: the share of "
        "training episodes that reached 2π in the run's last chunk, and at fixed env-step budgets from its "
        "curve. Evaluation: one episode per world on 256 worlds per split, with the mean action and with "
        "actions sampled as in training. One seed per run; runs that shared a GPU say so in their folder's "
        "notes.",
        "",
    ]
    head = [
        "method",
        "envs",
        "protocol",
        "settings",
        "env-steps",
        "train min",
        "success at 0.2 / 1.3 / 5.2 M",
        "success (end)",
        "eval mean seen / unseen",
        "eval sampled seen / unseen",
        "exploded",
        "row overflow",
        "card",
        "date",
        "source",
    ]
    body = []
    for r in sorted(rows, key=lambda r: (r.data["method"], r.date, str(r.folder))):
        d = r.data
        ev = d.get("eval", {})

        def e(k, ev=ev):
            return num(ev[k]["success_rate"]) if k in ev else "—"

        curve = d.get("curve", [])
        at = " / ".join(num(success_at(curve, x * 1e6), 2) for x in (0.2, 1.31, 5.24))
        body.append(
            [
                d["method"],
                num(d.get("num_envs")),
                d.get("protocol", "default"),
                code(r.settings),
                num(d.get("env_steps") / 1e6, 2) + " M",
                num(d.get("train_minutes"), 1),
                at,
                num(d.get("success_rate"), 2),
                f"{e('seen')} / {e('unseen')}",
                f"{e('seen_sampled')} / {e('unseen_sampled')}",
                num(d.get("exploded")),
                num(d.get("row_overflow")),
                r.gpu,
                r.date,
                src([r], base),
            ]
        )
    return out + table(head, body) + [""]

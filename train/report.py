#!/usr/bin/env python
"""The paper's Tables 1-4 filled with this project's numbers, its learning curves and its energy landscape.

    python train/report.py results/ --out docs/results.md        # + docs/results.json, docs/results_figures/
    python train/report.py results/ --out /tmp/r.md --eval-tag 2x1  # evaluations of another protocol

Reads every run folder under ``<results>/runs/`` (train/experiments.py's layout; ``<results>`` itself if it
has no ``runs/``): the run's identity from ``experiment.json`` (else from its evaluation JSON), the numbers
from ``eval_<tag>.json`` (train/evaluate.py) and the learning curve from ``curve.csv``. Each cell is the
mean ± std over training seeds of the runs' values, where a run's value is the mean over its evaluation
seeds; the paper's own number (mean ± std over its evaluation seeds) is in the row below; cells without an
evaluated run say "not run". Writes the page, the JSON behind it and the PNGs atomically; the same inputs
give the same files.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dexmani_warp.atomic import atomic_path, atomic_write_json, atomic_write_text
from dexmani_warp.hands.registry import BUILTIN, TRANSFER_HANDS
from dexmani_warp.registry import guided_methods, method_names, methods, task_names, tasks

LEAP = "leap"
# labels from the registries (dexmani_warp.registry, dexmani_warp.hands.registry)
TASK_NAMES = {t.name: t.label for t in tasks()}
HAND_NAMES = {name: h.label or name for name, h in BUILTIN.items()}
# a row is (method, guidance mode): the guided methods' rows are their energy runs
METHOD_NAMES = {(m.name, "energy" if m.guided else None): m.label for m in methods()} | {
    ("dexmani", "zero"): "Zero Guidance",
    ("dexmani", "shuffled"): "Context-Shuffled",
    ("dexmani", "greedy-m"): "Greedy-M",
}
T1_ROWS = [(m, "energy" if m in guided_methods() else None) for m in method_names(table="table1")]
T2_ROWS = [(m, "energy" if m in guided_methods() else None) for m in method_names(table="table2")]
T3_ROWS = [("dexmani", "zero"), ("dexmani", "shuffled"), ("dexmani", "greedy-m"), ("dexmani", "energy")]
DECISIVE = [("ppo", None), ("dexmani", "energy"), ("dexmani", "zero"), ("dexmani", "shuffled")]
QUALITY = (("tci", "TCI", 2), ("ldlj", "LDLJ", 1), ("sparc", "SPARC", 1))

# The paper's numbers (dexmani.tex, Tables 1-4), row by row in the order of its columns: mean, std pairs, then
# Avg. SR (Tables 1-2); Table 3 has means only; Table 4 has (TCI, LDLJ, SPARC) mean, std pairs per task.
PAPER = {
    "table1": {
        ("ppo", None): "11.8 2.1 5.0 1.9 26.5 0.7 21.5 0.6 33.2 3.5 20.5 1.0 19.8",
        ("vt", None): "29.0 1.5 12.7 3.1 42.6 1.4 34.0 4.6 62.4 4.7 53.5 4.8 39.0",
        ("vtm", None): "47.0 0.9 27.8 1.8 49.5 3.0 37.9 3.4 79.0 1.2 70.1 3.2 51.9",
        ("vta", None): "40.1 0.8 25.1 1.7 37.4 5.8 20.3 1.8 77.2 2.2 63.5 7.7 43.9",
        ("vta-e", "energy"): "24.2 2.0 11.6 3.6 29.0 6.3 19.1 3.0 67.6 1.9 42.0 5.1 32.3",
        ("dexmani", "energy"): "65.1 2.4 39.3 2.5 50.7 2.2 39.2 3.1 80.2 2.0 70.3 2.9 57.5",
    },
    "table2": {
        ("ppo", None): "20.8 2.6 6.8 2.6 11.8 1.6 5.2 2.4 32.5 3.3 17.2 1.6 15.7",
        ("vtm", None): "66.4 4.4 40.9 9.2 24.3 3.9 12.5 4.2 58.0 1.4 22.7 8.4 37.5",
        ("vta-e", "energy"): "52.7 3.2 24.5 6.7 17.6 3.5 9.8 1.7 45.2 2.8 18.2 7.5 28.0",
        ("dexmani", "energy"): "70.0 3.1 48.2 4.8 34.6 4.0 14.8 2.3 63.4 4.5 29.5 1.9 43.4",
    },
    "table3": {
        ("dexmani", "zero"): "18.6 9.4 48.6 20.2 24.2",
        ("dexmani", "shuffled"): "14.0 5.3 22.5 7.3 12.3",
        ("dexmani", "greedy-m"): "54.5 36.3 67.8 44.7 50.8",
        ("dexmani", "energy"): "65.1 39.3 80.2 70.3 63.7",
    },
    "table4": {
        (
            "ppo",
            None,
        ): "0.29 0.11 -25.6 1.4 -6.0 0.5 0.43 0.11 -14.5 0.1 -2.6 0.2 0.22 0.05 -23.2 2.3 -4.8 0.8",
        (
            "vt",
            None,
        ): "0.41 0.13 -24.5 1.1 -5.5 0.6 0.41 0.23 -14.4 0.1 -2.8 0.2 0.23 0.06 -23.2 2.0 -4.5 0.9",
        (
            "vtm",
            None,
        ): "0.44 0.17 -24.1 0.8 -5.3 0.7 0.26 0.18 -15.5 0.8 -3.3 0.3 0.27 0.15 -23.4 1.8 -4.4 0.4",
        (
            "vta",
            None,
        ): "0.45 0.12 -23.7 1.6 -5.0 0.1 0.29 0.09 -15.6 0.9 -3.1 0.2 0.23 0.04 -23.9 2.4 -4.1 1.2",
        (
            "vta-e",
            "energy",
        ): "0.43 0.05 -23.6 0.4 -5.0 0.3 0.23 0.10 -13.9 0.2 -2.8 0.5 0.20 0.02 -24.8 0.4 -4.5 0.8",
        (
            "dexmani",
            "energy",
        ): "0.50 0.13 -23.1 0.5 -4.5 0.4 0.36 0.05 -11.9 1.8 -2.3 0.7 0.28 0.07 -22.4 0.5 -3.9 0.1",
    },
}


@dataclass
class Run:
    """One run folder: identity, evaluation (or None) and learning curve (or [])."""

    name: str
    folder: Path
    task: str
    hand: str
    method: str
    guidance: str | None
    seed: int
    evaluation: dict | None = None
    curve: list[dict] = field(default_factory=list)
    budget: int | None = None

    @property
    def key(self) -> tuple[str, str | None]:
        return (self.method, self.guidance)


def _guidance(method: str, guidance: str | None) -> str | None:
    return (guidance or "energy") if method in guided_methods() else None


# curve.csv columns read where present: sensed contacts per state and the share of states with >= 2 of them
# (the guidance speaks only there), per chunk; an empty cell is None
CONTACT_COLUMNS = ("contacts_per_state", "two_contact_share")


def read_curve(path: Path) -> list[dict]:
    """Rows (env_steps, success_rate, mean_angle, and CONTACT_COLUMNS where the file has them) of a run's
    curve.csv; [] if it has none."""
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    try:
        out = [{k: float(r[k]) for k in ("env_steps", "success_rate", "mean_angle")} for r in rows]
        for row, r in zip(out, rows):
            row.update({k: float(r[k]) if r.get(k) else None for k in CONTACT_COLUMNS if k in r})
        return out
    except (KeyError, ValueError) as err:
        raise SystemExit(f"{path}: expected columns env_steps, success_rate, mean_angle ({err})") from None


def collect(results: Path, tag: str) -> list[Run]:
    """Every run folder with an identity (experiment.json or an evaluation JSON), sorted by name."""
    base = results / "runs" if (results / "runs").is_dir() else results
    if not base.is_dir():
        raise SystemExit(f"{results}: no such results folder")
    runs = []
    for folder in sorted(p for p in base.iterdir() if p.is_dir()):
        ev_path = folder / f"eval_{tag}.json"
        ev = _read_json(ev_path) if ev_path.is_file() else None
        rec = _read_json(folder / "experiment.json") if (folder / "experiment.json").is_file() else None
        if rec is not None:
            ident = rec["run"]
            seed = ident["seed"]
        elif ev is not None:
            ident = ev["run"]
            seed = ident["train_seed"]
        else:
            continue
        try:
            m = ident["method"]
            runs.append(
                Run(
                    name=folder.name,
                    folder=folder,
                    task=ident["task"],
                    hand=ident["hand"],
                    method=m,
                    guidance=_guidance(m, ident.get("guidance")),
                    seed=int(seed),
                    evaluation=ev,
                    curve=read_curve(folder / "curve.csv"),
                    budget=(rec or {}).get("budget"),
                )
            )
        except (KeyError, TypeError) as err:
            raise SystemExit(f"{folder}: run identity lacks {err}") from None
    return runs


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except ValueError as err:
        raise SystemExit(f"{path}: not valid JSON ({err})") from None


def run_value(run: Run, policy: str, split: str, metric: str) -> float | None:
    """The run's mean over its evaluation seeds of ``metric`` on ``split`` (None if not evaluated)."""
    if run.evaluation is None:
        return None
    try:
        return run.evaluation["results"][policy][split][metric]["mean"]
    except KeyError:
        return None


def cell(runs: list[Run], policy: str, task: str, hand: str, key, split: str, metric: str, scale=1.0) -> dict:
    """Mean ± std over training seeds of the matching runs' values (std None for fewer than two)."""
    mine = [r for r in runs if (r.task, r.hand, r.key) == (task, hand, key) and r.evaluation is not None]
    pairs = sorted(
        (r.seed, r.name, v * scale) for r in mine if (v := run_value(r, policy, split, metric)) is not None
    )
    vals = [v for _, _, v in pairs]
    return {
        "evaluated": len(mine),  # runs evaluated; a metric can be undefined in all of them (n = 0)
        "mean": float(np.mean(vals)) if vals else None,
        "std": float(np.std(vals, ddof=1)) if len(vals) > 1 else None,
        "n": len(vals),
        "per_seed": {str(s): v for s, _, v in pairs},
        "runs": [n for _, n, _ in pairs],
    }


def _paper_cells(text: str, pairs: int, extra: int, with_std: bool = True) -> list[dict]:
    nums = [float(x) for x in text.split()]
    step = 2 if with_std else 1
    cells = [{"mean": nums[i * step], "std": nums[i * step + 1] if with_std else None} for i in range(pairs)]
    return cells + [{"mean": v, "std": None} for v in nums[pairs * step : pairs * step + extra]]


def _fmt(c: dict | None, nd: int, expect: int | None = None) -> str:
    if c is None or c.get("mean") is None:
        return "undefined" if c and c.get("evaluated") else "not run"
    s = f"{c['mean']:.{nd}f}"
    if c.get("std") is not None:
        s += f" ± {c['std']:.{nd}f}"
    n = c.get("n")
    if expect is not None and n is not None and n < expect:
        s += f" ({n} of {expect} seeds)"
    return s


def _avg(cells: list[dict]) -> dict:
    """Unweighted mean over the conditions (the paper's Avg. SR); only when every condition has a value."""
    means = [c["mean"] for c in cells]
    if all(m is not None for m in means):
        return {"mean": float(np.mean(means)), "std": None}
    have = sum(m is not None for m in means)
    return {"mean": None, "std": None, **({"partial": f"{have} of {len(means)}"} if have else {})}


def success_table(tid: str, title: str, runs, policy: str, columns, rows, seeds: int, note: str) -> dict:
    """A success-rate table (Tables 1-3): columns [(task, hand, split, header)], rows [(method, guidance)]."""
    out_rows = []
    has_std = tid != "table3"
    for key in rows:
        ours = [cell(runs, policy, t, h, key, s, "success_rate", 100.0) for t, h, s, _ in columns]
        paper = _paper_cells(PAPER[tid][key], len(columns), 1, has_std)
        out_rows.append(
            {"key": list(key), "label": METHOD_NAMES[key], "ours": ours + [_avg(ours)], "paper": paper}
        )
    headers = [h for *_, h in columns] + ["Avg. SR"]
    return {
        "id": tid,
        "title": title,
        "headers": headers,
        "rows": out_rows,
        "digits": 1,
        "seeds": seeds,
        "note": note,
    }


def quality_table(runs, policy: str, seeds: int) -> dict:
    cols = [
        (t, m, f"{TASK_NAMES[t]} {lab}", nd) for t in task_names(table="table4") for m, lab, nd in QUALITY
    ]
    rows = []
    for key in T1_ROWS:
        ours = [cell(runs, policy, t, LEAP, key, "seen", m) for t, m, _, _ in cols]
        paper = _paper_cells(PAPER["table4"][key], len(cols), 0)
        rows.append({"key": list(key), "label": METHOD_NAMES[key], "ours": ours, "paper": paper})
    return {
        "id": "table4",
        "title": "Table 4 — execution quality (LEAP hand, seen objects; higher is better)",
        "headers": [h for *_, h, _ in cols],
        "digits": [nd for *_, nd in cols],
        "rows": rows,
        "seeds": seeds,
        "note": "TCI about the task axis, LDLJ and SPARC of the object's angular velocity about it, each the "
        "mean over an evaluation's episodes (docs/evaluation.md).",
    }


def table_markdown(t: dict) -> list[str]:
    digits = t["digits"] if isinstance(t["digits"], list) else [t["digits"]] * len(t["headers"])
    lines = [f"### {t['title']}", "", t["note"], ""]
    lines.append("| Method | | " + " | ".join(t["headers"]) + " |")
    lines.append("|---|---|" + "---|" * len(t["headers"]))
    for r in t["rows"]:
        ours = []
        for c, nd in zip(r["ours"], digits):
            txt = _fmt(c, nd, t["seeds"] if "n" in c else None)
            ours.append(f"partial ({c['partial']})" if c.get("partial") else txt)
        lines.append(f"| **{r['label']}** | this project | " + " | ".join(ours) + " |")
        lines.append("| | paper | " + " | ".join(_fmt(c, nd) for c, nd in zip(r["paper"], digits)) + " |")
    return lines + [""]


# ---- decisive comparison and the per-run list --------------------------------------------------------------
def decisive(runs, policy: str, seeds: int) -> dict:
    """PPO, DexMani, DexMani-zero, -shuffled on LEAP + cap, with DexMani's lead over PPO and zero guidance."""
    rows, paper = {}, {}
    for key in DECISIVE:
        rows[METHOD_NAMES[key]] = {
            s: cell(runs, policy, "cap", LEAP, key, s, "success_rate", 100.0) for s in ("seen", "unseen")
        }
        # the paper's cap seen / unseen: Table 1 (mean ± std) for its methods, Table 3 (means) for ablations
        tid = "table1" if key in PAPER["table1"] else "table3"
        paper[METHOD_NAMES[key]] = _paper_cells(PAPER[tid][key], 2, 0, tid == "table1")
    training = {}  # per method: trained env-steps and the last chunk's contact figures, over its runs
    for key in DECISIVE:
        mine = [r for r in runs if (r.task, r.hand, r.key) == ("cap", LEAP, key) and r.evaluation is not None]
        last = [r.curve[-1] for r in mine if r.curve]
        training[METHOD_NAMES[key]] = {
            "env_steps": sorted({int(r.evaluation["run"].get("env_steps") or 0) for r in mine}),
            # execution quality on the seen split (Table 4's metrics), mean ± std over training seeds
            **{m: cell(runs, policy, "cap", LEAP, key, "seen", m) for m, _, _ in QUALITY},
            **{
                k: float(np.mean(v)) if (v := [c[k] for c in last if c.get(k) is not None]) else None
                for k in CONTACT_COLUMNS
            },
        }
    steps = [v for t in training.values() for v in t["env_steps"]]
    equal_budget = not steps or max(steps) <= 1.01 * min(steps)
    leads = {}
    dm = rows["DexMani"]
    for other in ("PPO", "Zero Guidance"):
        for s in ("seen", "unseen"):
            a, b = dm[s], rows[other][s]
            if a["mean"] is None or b["mean"] is None:
                leads[f"{other} {s}"] = None
                continue
            spread = (a["std"] or 0.0) + (b["std"] or 0.0)
            diff = a["mean"] - b["mean"]
            leads[f"{other} {s}"] = {
                "lead": diff,
                "spread": spread,
                "beyond_spread": diff > spread,
                "behind_beyond_spread": -diff > spread,
                "seeds": [a["n"], b["n"]],
            }
    return {
        "rows": rows, "paper": paper, "leads": leads, "seeds": seeds, "training": training,
        "equal_budget": equal_budget,
    }  # fmt: skip


def decisive_markdown(d: dict) -> list[str]:
    lines = [
        "### The decisive comparison (LEAP + Unscrew Cap, success rate %)",
        "",
        "Per training seed in brackets. DexMani's lead counts only when it is larger than the sum of the two "
        "standard deviations over seeds. Paper: Table 1 for PPO and DexMani (mean ± std over its evaluation "
        "seeds), Table 3 for the ablations (means); 200 worlds, its training length not stated.",
        "",
        "| Method | Seen | Unseen | Paper seen | Paper unseen |",
        "|---|---|---|---|---|",
    ]
    for label, cells in d["rows"].items():
        row = []
        for s in ("seen", "unseen"):
            c = cells[s]
            per = ", ".join(f"{v:.1f}" for v in c["per_seed"].values())
            row.append(_fmt(c, 1, d["seeds"]) + (f" [{per}]" if per else ""))
        row += [_fmt(c, 1) for c in d.get("paper", {}).get(label, [None, None])]
        lines.append(f"| {label} | " + " | ".join(row) + " |")
    lines += ["", "| DexMani minus | Seen | Unseen |", "|---|---|---|"]
    for other in ("PPO", "Zero Guidance"):
        row = []
        for s in ("seen", "unseen"):
            x = d["leads"][f"{other} {s}"]
            if x is None:
                row.append("not run")
            else:
                verdict = "within the spread"
                if x["beyond_spread"]:
                    verdict = "beyond the spread"
                elif x.get("behind_beyond_spread"):
                    verdict = "behind, beyond the spread"
                row.append(f"{x['lead']:+.1f} (spread {x['spread']:.1f}: {verdict})")
        lines.append(f"| {other} | " + " | ".join(row) + " |")
    training = d.get("training") or {}
    if any(t["env_steps"] for t in training.values()):
        lines += [
            "",
            "Per method over its evaluated runs: the env-steps they trained, TCI / LDLJ / SPARC on the seen "
            "caps (docs/evaluation.md), and from the last chunk of their curves the sensed contacts per "
            "state and the share of states with two or more (where the guidance can speak).",
            "",
            "| Method | Trained env-steps | "
            + " | ".join(label for _, label, _ in QUALITY)
            + " | Sensed contacts per state | States with ≥ 2 contacts |",
            "|---|---|" + "---|" * len(QUALITY) + "---|---|",
        ]
        for label, t in training.items():
            steps = ", ".join(f"{v / 1e6:.2f} M" if v >= 100_000 else f"{v:,}" for v in t["env_steps"])
            steps = steps or "not run"
            cps, two = t.get("contacts_per_state"), t.get("two_contact_share")
            quality = " | ".join(_fmt(t.get(m), nd) for m, _, nd in QUALITY)
            lines.append(
                f"| {label} | {steps} | {quality} | {'—' if cps is None else f'{cps:.2f}'} | "
                f"{'—' if two is None else f'{100 * two:.1f} %'} |"
            )
        if not d.get("equal_budget", True):
            lines += ["", "**The methods trained different numbers of env-steps**: their rows do not compare "
                      "at one budget."]  # fmt: skip
    reading = d.get("reading")
    if reading:
        lines += ["", "**Reading.** " + reading.strip()]
    return lines + [""]


def run_rows(runs, policy: str) -> list[dict]:
    out = []
    for r in runs:
        ev = r.evaluation
        row = {
            "name": r.name,
            "task": r.task,
            "hand": r.hand,
            "method": r.method,
            "guidance": r.guidance,
            "seed": r.seed,
            "budget": r.budget,
            "curve_env_steps": int(r.curve[-1]["env_steps"]) if r.curve else 0,
            "evaluated": ev is not None,
        }
        if ev is not None:
            st, res = ev["settings"], ev["results"].get(policy, {})
            row.update(
                trained_env_steps=ev["run"].get("env_steps"),
                protocol=f"{st['episodes_per_object']} episodes/object x {st['seeds']} seeds, {policy}",
                commit=(ev["provenance"].get("git_commit") or "")[:10],
                device=ev["provenance"].get("device_name"),
                **{s: res.get(s, {}).get("success_rate") for s in ("seen", "unseen")},
            )
        out.append(row)
    return out


def runs_markdown(rows: list[dict]) -> list[str]:
    lines = [
        "### Every run",
        "",
        "Success rate % as mean ± std over the run's evaluation seeds.",
        "",
        "| Run | Trained env-steps | Seen | Unseen | Evaluation | Commit | Device |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if not r["evaluated"]:
            lines.append(
                f"| {r['name']} | {r['curve_env_steps'] / 1e6:.2f} M (curve) | not evaluated | | | | |"
            )
            continue
        cells = []
        for s in ("seen", "unseen"):
            c = r.get(s)
            cells.append(
                _fmt({"mean": c["mean"] * 100, "std": c["std"] and c["std"] * 100}, 1) if c else "n/a"
            )
        steps = r["trained_env_steps"] or r["curve_env_steps"]
        lines.append(
            f"| {r['name']} | {steps / 1e6:.2f} M | {cells[0]} | {cells[1]} | {r['protocol']} | "
            f"`{r['commit']}` | {r['device']} |"
        )
    return lines + [""]


# ---- figures -----------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, metadata={"Software": None})


def curve_series(runs: list[Run]) -> dict:
    """Per (task, hand) and method label: success vs env-steps, mean / min / max over seeds.

    Each seed's curve is interpolated onto the env-steps of the seed with the shortest curve (curves of one
    queue share their grid); points past the shortest seed are left out."""
    groups: dict = {}
    for r in runs:
        if r.curve:
            groups.setdefault((r.task, r.hand), {}).setdefault(METHOD_NAMES.get(r.key, r.method), []).append(
                r
            )
    out = {}
    for (task, hand), by_label in sorted(groups.items()):
        series = {}
        for label, rs in sorted(by_label.items()):
            rs = sorted(rs, key=lambda r: r.seed)
            x = np.array([p["env_steps"] for p in min(rs, key=lambda r: r.curve[-1]["env_steps"]).curve])
            ys = np.stack(
                [
                    np.interp(x, [p["env_steps"] for p in r.curve], [p["success_rate"] for p in r.curve])
                    for r in rs
                ]
            )
            series[label] = {
                "seeds": [r.seed for r in rs],
                "env_steps": x.tolist(),
                "mean": ys.mean(0).round(6).tolist(),
                "min": ys.min(0).round(6).tolist(),
                "max": ys.max(0).round(6).tolist(),
            }
        out[f"{task}_{hand}"] = {"task": task, "hand": hand, "series": series}
    return out


def plot_curves(curves: dict, figdir: Path) -> list[Path]:
    plt = _plt()
    order = list(METHOD_NAMES.values())  # the same colour for a method in every figure
    paths = []
    for key, c in curves.items():
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        for label in sorted(c["series"], key=lambda lab: (order.index(lab) if lab in order else 99, lab)):
            s = c["series"][label]
            x = np.array(s["env_steps"]) / 1e6
            color = f"C{order.index(label) % 10}" if label in order else "k"
            n = len(s["seeds"])
            marker = "o" if len(x) < 20 else None
            lab = f"{label} ({n} seed{'s' if n > 1 else ''})"
            ax.plot(x, np.array(s["mean"]) * 100, color=color, marker=marker, ms=3, label=lab)
            if n > 1:
                ax.fill_between(x, np.array(s["min"]) * 100, np.array(s["max"]) * 100, color=color, alpha=0.2)
        ax.set_xlabel("env-steps (M)")
        ax.set_ylabel("training success rate (%)")
        ax.set_title(
            f"{TASK_NAMES.get(c['task'], c['task'])}, {HAND_NAMES.get(c['hand'], c['hand'])}: "
            "mean over seeds, band = min-max",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        path = figdir / f"curves_{key}.png"
        _save(fig, path)
        plt.close(fig)
        paths.append(path)
    return paths


def pick_landscape(runs: list[Run]) -> tuple[Run, dict] | None:
    """The DexMani (energy) run with a landscape: faucet first (the paper's figure), then cap, lowest seed."""
    order = {"faucet": 0, "cap": 1, "rotate": 2}
    cands = [
        r
        for r in runs
        if r.key == ("dexmani", "energy") and r.evaluation is not None and r.evaluation.get("landscape")
    ]
    if not cands:
        return None
    r = min(cands, key=lambda r: (order.get(r.task, 9), r.hand != LEAP, r.hand, r.seed))
    return r, r.evaluation["landscape"]


MODE_STYLE = {  # drawn in this order: DexMani's star last, on top of a coinciding pick
    "zero": ("Zero guidance (a0, b = 0)", "s", "white", 10),
    "shuffled": ("Context-shuffled", "^", "orange", 13),
    "greedy-m": ("Greedy-M", "D", "cyan", 10),
    "energy": ("DexMani (energy)", "*", "red", 12),
}


def plot_landscape(run: Run, land: dict, path: Path) -> None:
    plt = _plt()
    ticks = np.array(land["grid"]["ticks"])
    ext = [ticks[0], ticks[-1], ticks[0], ticks[-1]]
    energy = np.array([[np.nan if v is None else v for v in row] for row in land["grid"]["energy"]])
    greedy = np.array([[np.nan if v is None else v for v in row] for row in land["grid"]["greedy_score"]])
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2))
    from matplotlib.colors import LogNorm

    panels = (
        (energy, "energy E(v(a) | context) (lower = more human-like)", "viridis", None),
        (greedy**-0.5, "greedy-M: velocity ratio about the task axis (log)", "magma", "log"),
    )
    for ax, (img, label, cmap, scale) in zip(axes, panels):
        finite = img[np.isfinite(img) & (img > 0)]
        norm = LogNorm(finite.min(), finite.max()) if scale == "log" and finite.size else None
        im = ax.imshow(img, origin="lower", extent=ext, cmap=cmap, aspect="equal", norm=norm)
        fig.colorbar(im, ax=ax, label=label, fraction=0.046)
        c = land["candidates"]
        ax.scatter(c["s"], c["t"], s=6, c="k", alpha=0.5, label="candidates a0 + ξ")
        for mode, (name, marker, color, ms) in MODE_STYLE.items():
            p = land["picks"][mode]
            off = f", {p['off_plane']:.3f} off plane" if p["off_plane"] > 1e-4 else ""
            ax.plot(p["s"], p["t"], marker=marker, ms=ms, ls="", mfc=color, mec="k", label=f"{name}{off}")
        ax.set_xlabel("s along e1 (toward DexMani's pick)")
        ax.set_ylabel("t along e2 (toward Greedy-M's pick)")
    axes[0].legend(fontsize=6.5, loc="lower left")
    fig.suptitle(
        f"{run.name}: {land['object']}, control step {land['step']} (world {land['world']}, {land['split']}, "
        f"seed {land['seed']}); σ_a = {land['sigma_a']}, {land['num_candidates']} candidates",
        fontsize=8.5,
    )
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


# ---- the page ----------------------------------------------------------------------------------------------
def build(
    results: Path,
    out: Path,
    json_path: Path,
    figdir: Path,
    tag: str,
    policy: str,
    seeds: int,
    reading: Path | None = None,
) -> dict:
    runs = collect(results, tag)
    t1_cols = [
        (t, LEAP, s, f"{TASK_NAMES[t]} {s}") for t in task_names(table="table1") for s in ("seen", "unseen")
    ]
    t2_cols = [
        (t, h, s, f"{HAND_NAMES[h]} {s}")
        for t in task_names(table="table2")
        for h in TRANSFER_HANDS
        for s in ("seen", "unseen")
    ]
    t3_cols = [
        (t, LEAP, s, f"{TASK_NAMES[t]} {s}") for t in task_names(table="table3") for s in ("seen", "unseen")
    ]
    tables = [
        success_table(
            "table1",
            "Table 1 — generalisation across tasks and objects (LEAP hand, success rate %)",
            runs,
            policy,
            t1_cols,
            T1_ROWS,
            seeds,
            "Grid: `train/experiments.py table1`.",
        ),
        success_table(
            "table2",
            "Table 2 — cross-hand generalisation on Unscrew Cap (success rate %)",
            runs,
            policy,
            t2_cols,
            T2_ROWS,
            seeds,
            "Grid: `train/experiments.py table2`.",
        ),
        success_table(
            "table3",
            "Table 3 — ablation of the guidance (LEAP hand, success rate %)",
            runs,
            policy,
            t3_cols,
            T3_ROWS,
            seeds,
            "Grid: `train/experiments.py ablation`; the paper gives no std "
            "here. Same training setup for every row, only the guidance differs.",
        ),
        quality_table(runs, policy, seeds),
    ]
    dec = decisive(runs, policy, seeds)
    if reading is not None:
        if not reading.is_file():
            raise SystemExit(f"--reading {reading}: no such file")
        dec["reading"] = reading.read_text()
    curves = curve_series(runs)
    rel = lambda p: os.path.relpath(p, out.parent)  # noqa: E731
    figs = plot_curves(curves, figdir)
    land = pick_landscape(runs)
    if land is not None:
        plot_landscape(*land, figdir / "landscape.png")
    rows = run_rows(runs, policy)
    protocols = sorted({r["protocol"] for r in rows if r["evaluated"]})
    lines = [
        "# Results: the paper's tables with this project's numbers",
        "",
        f"Generated by `python train/report.py {results} --out {out}"
        + (f" --eval-tag {tag}" if tag != "1000x3" else "")
        + (f" --reading {reading}" if reading is not None else "")
        + f"` from the evaluations `eval_{tag}.json` "
        "(train/evaluate.py) and learning curves `curve.csv` (train/run.py) of the run folders that "
        "train/experiments.py makes. Do not edit by hand.",
        "",
        "- **This project**: mean ± std over training seeds (std with ddof 1; none for one seed); each "
        "seed's value is the mean over its evaluation seeds. The protocol, the metrics and how they are "
        "computed: docs/evaluation.md.",
        "- **Paper**: the numbers of the DexMani paper's Tables 1–4, mean ± std over its three evaluation "
        "seeds (1,000 episodes per object each).",
        f"- **Evaluations read**: {'; '.join(protocols) if protocols else 'none yet'}.",
        "- **not run**: no evaluated run for that cell yet; *(k of n seeds)*: only k training seeds "
        "evaluated; **undefined**: evaluated, but no episode defines the metric (TCI needs two fingertips in "
        "contact, LDLJ / SPARC a moving object).",
        "",
    ]
    lines += decisive_markdown(dec)
    for t in tables:
        lines += table_markdown(t)
    lines += ["### Learning curves", ""]
    if figs:
        lines += [f"![{p.stem}]({rel(p)})" for p in figs] + [""]
        lines += [
            "Training success rate per episode (train/run.py's curve: the sampled policy, as trained).",
            "",
        ]
    else:
        lines += ["not run", ""]
    lines += ["### Energy landscape of one state (paper Fig. 4, right)", ""]
    if land is not None:
        r, L = land
        lines += [
            f"![landscape]({rel(figdir / 'landscape.png')})",
            "",
            f"From `{r.name}` ({L['object']}, control step {L['step']}). Actions a0 + s e1 + t e2 in the "
            "plane through the base action a0 spanned by DexMani's pick (e1) and Greedy-M's pick (e2), all "
            "from one draw of candidates a0 + ξ, ξ ~ N(0, σ_a² I); left: the frozen prior's energy under the "
            "true context, right: the velocity transmission ratio about the task axis that Greedy-M "
            "maximises. The context-shuffled pick usually lies off this plane (distance in the legend).",
            "",
            "| Guidance | energy of its pick (true context) | s | t |",
            "|---|---|---|---|",
        ]
        for mode in ("zero", "energy", "shuffled", "greedy-m"):
            name = MODE_STYLE[mode][0]
            p = L["picks"][mode]
            e = "invalid" if p["energy"] is None else f"{p['energy']:.4f}"
            lines.append(f"| {name} | {e} | {p['s']:.3f} | {p['t']:.3f} |")
        lines.append("")
    else:
        lines += ["not run (DexMani runs evaluated by train/evaluate.py carry it)", ""]
    lines += runs_markdown(rows)
    data = {
        "format": "dexmani_warp.report/1",
        "inputs": {"results": str(results), "eval_tag": tag, "policy": policy, "seeds_expected": seeds},
        "decisive": dec,
        "tables": tables,
        "curves": curves,
        "landscape": None if land is None else {"run": land[0].name, **land[1]},
        "runs": rows,
        "figures": [rel(p) for p in figs] + ([rel(figdir / "landscape.png")] if land is not None else []),
    }
    atomic_write_text(out, "\n".join(lines))
    atomic_write_json(json_path, _clean(data), indent=1, sort_keys=True)
    return data


def _clean(x):
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, np.generic):
        return x.item()
    return x


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", type=Path, help="results folder of train/experiments.py")
    p.add_argument("--out", type=Path, default=Path("docs/results.md"), help="the Markdown page")
    p.add_argument("--json", type=Path, default=None, help="the JSON behind it (default: --out with .json)")
    p.add_argument("--figures", type=Path, default=None, help="PNG folder (default: <out stem>_figures/)")
    p.add_argument("--eval-tag", default="1000x3", help="read eval_<tag>.json (the paper's protocol: 1000x3)")
    p.add_argument("--policy", choices=("mean", "sample"), default="mean", help="which evaluated policy")
    p.add_argument("--seeds", type=int, default=3, help="training seeds a complete cell has")
    p.add_argument(
        "--reading",
        type=Path,
        default=None,
        help="Markdown file: the reading of the decisive comparison, printed under its tables",
    )
    a = p.parse_args(argv)
    json_path = a.json or a.out.with_suffix(".json")
    figdir = a.figures or a.out.with_name(f"{a.out.stem}_figures")
    data = build(a.results, a.out, json_path, figdir, a.eval_tag, a.policy, a.seeds, a.reading)
    n_eval = sum(r["evaluated"] for r in data["runs"])
    print(
        f"[report] {len(data['runs'])} runs ({n_eval} evaluated) -> {a.out}, {json_path}, "
        f"{len(data['figures'])} figures in {figdir}"
    )
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

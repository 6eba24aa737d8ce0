"""The tables of ``dexmani-report``: cells (mean ± std over training seeds beside the paper's number),
Tables 1-4, the decisive comparison and the per-run list, each as data and as markdown."""

import numpy as np

from dexmani_warp.registry import task_names

from .report_runs import (
    CONTACT_COLUMNS,
    DECISIVE,
    LEAP,
    METHOD_NAMES,
    PAPER,
    QUALITY,
    T1_ROWS,
    TASK_NAMES,
    Run,
    run_value,
)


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
    iteration_steps = []  # env-steps of one iteration, per run that records its iterations
    for key in DECISIVE:
        mine = [r for r in runs if (r.task, r.hand, r.key) == ("cap", LEAP, key) and r.evaluation is not None]
        for r in mine:
            rec = r.evaluation["run"]
            if rec.get("iterations") and rec.get("env_steps"):
                iteration_steps.append(int(rec["env_steps"]) / int(rec["iterations"]))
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
    # one budget up to one iteration (a run its time limit stopped an iteration early); 1 % where no run
    # records its iterations
    slack = max(iteration_steps) if iteration_steps else 0.01 * min(steps, default=0)
    equal_budget = not steps or max(steps) - min(steps) <= slack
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
        elif len({v for t in training.values() for v in t["env_steps"]}) > 1:
            lines += ["", "The runs' env-steps differ by at most one iteration (a run its time limit stopped "
                      "early): one budget."]  # fmt: skip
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
                dirty=bool(ev["provenance"].get("git_dirty")),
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
        # the checkout's commit where the evaluation ran; "+ changes": its tree differed from that commit
        commit = f"`{r['commit']}`" if r["commit"] else "not recorded"
        commit += " + changes" if r.get("dirty") else ""
        lines.append(
            f"| {r['name']} | {steps / 1e6:.2f} M | {cells[0]} | {cells[1]} | {r['protocol']} | "
            f"{commit} | {r['device']} |"
        )
    return lines + [""]

"""Statistics over seeds (mean ± std per object and per split), strict JSON values and the summary lines."""

from __future__ import annotations

import math

import numpy as np

from .config import METRICS, QUALITY
from .landscape import finite_or_none


def _mean_std(values: list[float]) -> dict:
    """{"mean", "std" (sample std over seeds, ddof 1; None for one seed), "per_seed"}; NaN seeds -> None."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    mean = float(np.mean(vals)) if vals else None
    std = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
    return {
        "mean": mean,
        "std": std,
        "per_seed": [finite_or_none(v) if v is not None else None for v in values],
    }


def _episode_stats(eps: list[dict]) -> dict:
    """Means over the episodes of one seed (quality metrics over the episodes where they are defined)."""
    out = {
        "episodes": len(eps),
        "success_rate": float(np.mean([e["success"] for e in eps])),
        "mean_angle": float(np.mean([e["angle"] for e in eps])),
        "episode_length": float(np.mean([e["length"] for e in eps])),
    }
    for k in QUALITY:
        vals = [e[k] for e in eps if math.isfinite(e[k])]
        out[k] = float(np.mean(vals)) if vals else float("nan")
        out[f"{k}_episodes"] = len(vals)
        succ = [e[k] for e in eps if e["success"] and math.isfinite(e[k])]
        out[f"{k}_success"] = float(np.mean(succ)) if succ else float("nan")
    return out


def aggregate(per_seed: list[list[dict]], objects: list[str]) -> dict:
    """Split statistics from the episodes of each seed: mean ± std over seeds, per object and overall."""
    keys = [*METRICS, *(f"{k}_success" for k in QUALITY)]

    def block(seed_eps: list[list[dict]]) -> dict:
        stats = [_episode_stats(e) for e in seed_eps]
        out = {k: _mean_std([s[k] for s in stats]) for k in keys}
        out["episodes_per_seed"] = [s["episodes"] for s in stats]
        for k in QUALITY:
            out[f"{k}_defined_per_seed"] = [s[f"{k}_episodes"] for s in stats]
        return out

    res = block(per_seed)
    res["per_object"] = {
        o: block([[e for e in eps if e["object"] == o] for eps in per_seed]) for o in objects
    }
    return res


def jsonable(x):
    """NaN / Inf -> None (strict JSON), tuples -> lists, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def format_stat(stats: dict, key: str, scale: float = 1.0, nd: int = 3) -> str:
    m, sd = stats[key]["mean"], stats[key]["std"]
    if m is None:
        return "n/a"
    return f"{m * scale:.{nd}f}" + (f" ± {sd * scale:.{nd}f}" if sd is not None else "")


def summary_lines(report: dict) -> list[str]:
    """One line per (policy, split): success mean ± std over seeds and, where the evaluation measured them
    (``EvalConfig.quality``), the quality metrics."""
    lines = []
    r = report["run"]
    quality = (report.get("settings") or {}).get("quality", True)
    for mode, splits in report["results"].items():
        for split, s in splits.items():

            def f(*a, s=s):
                return format_stat(s, *a)

            metrics = (
                f" | TCI {f('tci')} | LDLJ {f('ldlj', 1, 2)} | SPARC {f('sparc', 1, 2)}" if quality else ""
            )
            lines.append(
                f"[eval] {r['task']}/{r['hand']} {r['method']} {split} ({mode} action): success "
                f"{f('success_rate', 100, 1)} % | angle {f('mean_angle', 1, 2)} rad | length "
                f"{f('episode_length', 1, 1)}{metrics} ({sum(s['episodes_per_seed'])} episodes)"
            )
    return lines


def run_summary(report: dict) -> dict:
    """The figures of an evaluation report (``evaluate_run``'s dict) that a run folder's ``eval.json`` holds.

    One entry per (policy, split): ``seen`` / ``unseen`` for the mean action, ``seen_sampled`` /
    ``unseen_sampled`` for sampled actions, each ``{split, policy, episodes, seeds, success_rate,
    mean_angle [rad], per_object: {name: success_rate}}`` (means over the seeds, episodes summed over them);
    ``method`` (method, guidance, prior) and ``source`` (the report's file name, with every other figure).
    """
    out: dict = {}
    for mode, splits in report["results"].items():
        for split, s in splits.items():
            out[split if mode == "mean" else f"{split}_sampled"] = {
                "split": split,
                "policy": mode,
                "episodes": int(sum(s["episodes_per_seed"])),
                "seeds": len(s["episodes_per_seed"]),
                "success_rate": s["success_rate"]["mean"],
                "mean_angle": s["mean_angle"]["mean"],
                "per_object": {o: b["success_rate"]["mean"] for o, b in s["per_object"].items()},
            }
    run = report["run"]
    out["method"] = {"method": run["method"], "guidance": run["guidance"], "prior": run["prior"]}
    out["source"] = f"eval_{report['settings']['tag']}.json"
    return out

"""Plot training curves written by train/run.py: success rate and mean angle reached per episode vs env-steps.

python train/plot_curves.py runs/cap_leap_ppo [runs/other ...] --out curves.png

Every curve point is drawn with a marker (a one-row curve is one visible point); a chunk in which no episode
ended (an empty cell / null: train/run.py records no rate for it) is a gap in the line, not a zero. A run
with no such chunk at all is named and left out; when no run has one, nothing is written and the exit status
is 1. An existing ``--out`` is replaced only with ``--overwrite``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os

from dexmani_warp.atomic import atomic_path
from dexmani_warp.cli import add_debug_flag, add_out

FIELDS = ("env_steps", "success_rate", "mean_angle")


def _number(path: str, i: int, key: str, v) -> float:
    """A curve cell as float: empty / null / NaN = missing (NaN); anything else non-numeric is an error."""
    if v is None or v == "":
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        raise SystemExit(f"{path}: row {i + 1}, field {key!r}: not a number ({v!r})") from None


def load_curve(run: str) -> list[dict]:
    """Rows of ``<run>/curve.json`` (else ``<run>/curve.csv``); a curve .json or .csv path is accepted too."""
    if run.endswith((".json", ".csv")):
        path = run
    else:
        path = os.path.join(run, "curve.json")
        if not os.path.exists(path) and os.path.exists(os.path.join(run, "curve.csv")):
            path = os.path.join(run, "curve.csv")
    if not os.path.exists(path):
        raise SystemExit(f"{path}: not found (train/run.py writes it after each checkpoint)")
    try:
        if path.endswith(".csv"):
            with open(path, newline="") as f:
                rows = list(csv.DictReader(f))
        else:
            with open(path) as f:
                rows = json.load(f)
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise SystemExit(f"{path}: not a readable curve ({str(e).splitlines()[0]})") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise SystemExit(f"{path}: expected a list of rows")
    for k in FIELDS:
        if not rows or k not in rows[0]:
            raise SystemExit(f"{path}: expected rows with field {k!r}")
    return [{k: _number(path, i, k, v) for k, v in row.items()} for i, row in enumerate(rows)]


def run_label(run: str) -> str:
    """The legend name of a run: its folder's name (also for ``.../NAME/curve.csv``), else the file's stem."""
    path = os.path.normpath(run)
    stem = os.path.splitext(os.path.basename(path))[0]
    if stem == "curve":
        return os.path.basename(os.path.dirname(path)) or stem
    return stem


def _has_data(rows: list[dict]) -> bool:
    """Some chunk of the curve has a success rate or angle (an episode ended in it)."""
    return any(not math.isnan(row[k]) for row in rows for k in ("success_rate", "mean_angle"))


def plot(runs: list[str], out: str, title: str = ""):
    """Two panels (success rate, mean angle reached [rad]) against env-steps; PNG written atomically.

    Returns the matplotlib figure (its lines hold the plotted data, NaN where no episode ended)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    curves = {r: load_curve(r) for r in runs}
    empty = [r for r, rows in curves.items() if not _has_data(rows)]
    if len(empty) == len(runs):
        rows = sum(len(v) for v in curves.values())
        raise SystemExit(
            f"{', '.join(runs)}: no episode ended in any chunk ({rows} rows): nothing to plot, {out} not "
            "written (train longer, or with a shorter --episode-length)"
        )
    for r in empty:
        print(f"[plot] NOTE: {r}: no episode ended in any of its {len(curves[r])} chunks: no line")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for r, rows in curves.items():
        x = [row["env_steps"] for row in rows]
        label = run_label(r)
        kw = dict(label=label, marker="o", ms=3)  # NaN (no episode ended) breaks the line: a gap
        a1.plot(x, [row["success_rate"] for row in rows], **kw)
        a2.plot(x, [row["mean_angle"] for row in rows], **kw)
    a1.set(xlabel="env-steps", ylabel="success rate", ylim=(-0.02, 1.02), title="success (≥ 2π)")
    a2.set(xlabel="env-steps", ylabel="angle reached per episode [rad]", title="mean angle reached")
    a2.axhline(6.2832, color="gray", ls="--", lw=0.8)
    for a in (a1, a2):
        a.xaxis.set_major_formatter(matplotlib.ticker.EngFormatter(sep=""))  # 400k, 16M: no crowded labels
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=120)
    print(f"wrote {out}")
    return fig


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run folders (or curve.json / curve.csv files)")
    add_out(p, "the PNG", "curves.png")
    p.add_argument("--title", default="")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out (default: refuse it)")
    add_debug_flag(p)
    a = p.parse_args(argv)
    if os.path.exists(a.out) and not a.overwrite:
        raise SystemExit(f"--out {a.out}: exists; pass --overwrite to replace it or choose another --out")
    plot(a.runs, a.out, a.title)
    return 0

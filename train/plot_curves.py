"""Plot training curves written by train/run.py: success rate and mean angle reached per episode vs env-steps.

python train/plot_curves.py runs/cap_leap_ppo [runs/other ...] --out curves.png
"""

from __future__ import annotations

import argparse
import csv
import json
import os

from dexmani_warp.atomic import atomic_path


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
    if path.endswith(".csv"):
        with open(path, newline="") as f:
            rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    else:
        rows = json.load(open(path))
    for k in ("env_steps", "success_rate", "mean_angle"):
        if not rows or k not in rows[0]:
            raise SystemExit(f"{path}: expected rows with field {k!r}")
    return rows


def plot(runs: list[str], out: str, title: str = "") -> None:
    """Two panels (success rate, mean angle reached [rad]) against env-steps; PNG written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for r in runs:
        rows = load_curve(r)
        x = [row["env_steps"] for row in rows]
        label = os.path.splitext(os.path.basename(os.path.normpath(r)))[0]
        a1.plot(x, [row["success_rate"] for row in rows], label=label)
        a2.plot(x, [row["mean_angle"] for row in rows], label=label)
    a1.set(xlabel="env-steps", ylabel="success rate", ylim=(-0.02, 1.02), title="success (≥ 2π)")
    a2.set(xlabel="env-steps", ylabel="angle reached per episode [rad]", title="mean angle reached")
    a2.axhline(6.2832, color="gray", ls="--", lw=0.8)
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=120)
    print(f"wrote {out}")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run folders (or curve.json / curve.csv files)")
    p.add_argument("--out", default="curves.png")
    p.add_argument("--title", default="")
    a = p.parse_args(argv)
    plot(a.runs, a.out, a.title)


if __name__ == "__main__":
    main()

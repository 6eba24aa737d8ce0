"""Plot training curves written by train/run.py: success rate and mean angle reached per episode vs env-steps.

python train/plot_curves.py runs/cap_leap_ppo [runs/other ...] --out curves.png
"""

from __future__ import annotations

import argparse
import json
import os

from dexmani_warp.atomic import atomic_path


def load_curve(run_dir: str) -> list[dict]:
    """Rows of ``<run_dir>/curve.json`` (a curve.json path is accepted too)."""
    path = run_dir if run_dir.endswith(".json") else os.path.join(run_dir, "curve.json")
    if not os.path.exists(path):
        raise SystemExit(f"{path}: not found (train/run.py writes it after each checkpoint)")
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
        label = os.path.basename(os.path.normpath(r))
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
    p.add_argument("runs", nargs="+", help="run folders (or curve.json files)")
    p.add_argument("--out", default="curves.png")
    p.add_argument("--title", default="")
    a = p.parse_args(argv)
    plot(a.runs, a.out, a.title)


if __name__ == "__main__":
    main()

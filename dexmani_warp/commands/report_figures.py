"""The figures of ``dexmani-report``: learning curves per method and the energy landscape of one state."""

from pathlib import Path

import numpy as np

from dexmani_warp.atomic import atomic_path

from .report_runs import HAND_NAMES, LEAP, METHOD_NAMES, TASK_NAMES, Run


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
    queue share their grid); points past the shortest seed are left out. A run whose curve is one chunk
    (the whole run: a checkpoint interval longer than the run) is no learning curve: it is counted under
    ``left_out`` (label -> runs) instead of drawn."""
    groups: dict = {}
    for r in runs:
        if r.curve:
            groups.setdefault((r.task, r.hand), {}).setdefault(METHOD_NAMES.get(r.key, r.method), []).append(
                r
            )
    out = {}
    for (task, hand), by_label in sorted(groups.items()):
        series, left_out = {}, {}
        for label, rs in sorted(by_label.items()):
            if one := [r for r in rs if len(r.curve) < 2]:
                left_out[label] = len(one)
            rs = [r for r in rs if len(r.curve) >= 2]
            if not rs:
                continue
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
        out[f"{task}_{hand}"] = {"task": task, "hand": hand, "series": series, "left_out": left_out}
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

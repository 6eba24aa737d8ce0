"""Summary statistics of the probes (guidance_signal, residual_usage, signal_ceiling)."""

from __future__ import annotations

import numpy as np


def mean_sem(xs) -> dict:
    """{"mean", "sem" (standard error, ddof 1; 0 for one value), "n"} over the finite values of ``xs``."""
    a = np.asarray([x for x in xs if np.isfinite(x)], np.float64)
    if a.size == 0:
        return {"mean": float("nan"), "sem": float("nan"), "n": 0}
    sem = float(a.std(ddof=1) / np.sqrt(a.size)) if a.size > 1 else 0.0
    return {"mean": float(a.mean()), "sem": sem, "n": int(a.size)}

"""The inputs of ``dexmani-report``: the labels of tasks, hands and methods, the paper's own numbers
(``PAPER``) and the evaluated runs under a results folder (``collect``: one ``Run`` per run folder)."""

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

from dexmani_warp.hands.registry import BUILTIN
from dexmani_warp.registry import guided_methods, method_names, methods, tasks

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

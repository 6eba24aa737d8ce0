"""Partial results: the finished rollouts of an evaluation, kept until its JSON is written, so that a killed
evaluation continues where it stopped; ``partial_results`` reads what one measured."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from dexmani_warp.atomic import atomic_write_text

from .aggregate import aggregate, jsonable
from .config import FORMAT, EvalConfig
from .provenance import file_sha256


def fingerprint(cfg: EvalConfig, ckpt: Path, device: str, num_envs: int, episode_length: int) -> dict:
    """What decides the rollouts' results: a partial file of another fingerprint is never continued."""
    d = dataclasses.asdict(cfg)
    for k in ("progress", "out", "overwrite", "tag"):
        d.pop(k)
    d.update(
        device=device, num_envs=num_envs, episode_length=episode_length, checkpoint=file_sha256(str(ckpt))
    )
    return jsonable(d)


class Partial:
    """The finished rollouts of an evaluation, kept beside its JSON (``eval_<tag>.partial.json``, atomic
    after every rollout) until the JSON is written: a killed evaluation continues where it stopped when the
    same command runs again. A partial file of other settings or of another checkpoint is refused (one
    line) unless ``overwrite``, which starts again."""

    def __init__(self, out: Path, fingerprint: dict, overwrite: bool):
        self.path = out.with_name(out.stem + ".partial.json")
        self.fingerprint = fingerprint
        self.pieces: dict = {}
        self.landscape = None
        if not self.path.exists():
            return
        try:
            data = json.loads(self.path.read_text())
            same = data.get("fingerprint") == fingerprint
        except (OSError, ValueError) as err:
            if not overwrite:
                msg = f"[evaluate] {self.path}: unreadable partial results ({err}); --overwrite starts again"
                raise SystemExit(msg) from None
            return
        if not same:
            if not overwrite:
                raise SystemExit(
                    f"[evaluate] {self.path}: partial results of other settings or another checkpoint; pass "
                    "--overwrite to start again"
                )
            return
        self.pieces, self.landscape = data["pieces"], data.get("landscape")
        print(f"[evaluate] continuing {self.path}: {len(self.pieces)} rollout(s) already done")

    def add(self, key: str, episodes: list[dict], counts: dict, landscape) -> None:
        self.pieces[key] = {"episodes": episodes, "counts": counts}
        self.landscape = landscape
        data = {"format": FORMAT + "/partial", "fingerprint": self.fingerprint, "pieces": self.pieces}
        data["landscape"] = landscape
        atomic_write_text(self.path, json.dumps(data, default=json_default))  # NaN kept (read back as NaN)

    def remove(self) -> None:
        if self.path.exists():
            self.path.unlink()


def json_default(x):
    """json default: numpy scalars and arrays as Python values."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def partial_results(path: Path) -> dict:
    """What an evaluation cut short measured, from its ``eval_<tag>.partial.json`` (no checkpoint needed):
    ``{policy: {split: aggregate(...) | {"seeds": [...]}}}`` over the evaluation seeds whose rollouts are all
    in the file (a seed counts when it holds as many finished rollouts as the most complete seed of its
    split; a rollout still running when the evaluation stopped is not in the file)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise SystemExit(f"[evaluate] {path}: cannot read partial results ({err})") from None
    if not str(data.get("format", "")).endswith("/partial") or "pieces" not in data:
        raise SystemExit(f"[evaluate] {path}: not a partial evaluation (format {data.get('format')!r})")
    rollouts: dict = {}  # (policy, split) -> seed -> group -> episodes
    for key, piece in data["pieces"].items():
        mode, split, seed, group = key.split("/")
        rollouts.setdefault((mode, split), {}).setdefault(int(seed), {})[int(group)] = piece["episodes"]
    out: dict = {}
    for (mode, split), seeds in sorted(rollouts.items()):
        most = max(len(groups) for groups in seeds.values())
        done = sorted(s for s, groups in seeds.items() if len(groups) == most)
        per_seed = [[e for g in sorted(seeds[s]) for e in seeds[s][g]] for s in done]
        objects = sorted({e["object"] for eps in per_seed for e in eps})
        out.setdefault(mode, {})[split] = aggregate(per_seed, objects) | {"seeds": done}
    return out

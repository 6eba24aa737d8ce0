"""Training / held-out data for the prior: object split of a recordings folder and the window datasets.

Held-out objects are whole objects (all their recordings), so evaluation measures generalisation to new
objects, as in the paper's unseen split. Default hold-out: the highest ``ceil``-ish 20% of object ids.
"""

from __future__ import annotations

from pathlib import Path

from .config import PriorConfig


def object_ids(root: str | Path, skipped: list | None = None) -> list[int]:
    """Sorted distinct ``object_id`` attributes of the recordings under ``root`` (metadata only).

    A recording that fails its open checks raises RecordingFormatError, unless ``skipped`` is a list: then
    (path, why) is appended to it and the recording left out.
    """
    from dexmani_warp.human.format import RecordingFile, RecordingFormatError, list_recordings

    ids = set()
    for path in list_recordings(root):
        try:
            with RecordingFile(path) as rf:
                ids.add(rf.object_id)
        except RecordingFormatError as e:
            if skipped is None:
                raise
            skipped.append((path, str(e)))
    return sorted(ids)


def parse_ids(text: str, field: str = "--val-objects") -> list[int]:
    try:
        return sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise ValueError(f"{field}: expected comma-separated integers, got {text!r}") from None


def split_objects(ids: list[int], held_out: list[int] | None = None) -> tuple[list[int], list[int]]:
    """(train ids, held-out ids). Default held-out: the top ``max(1, round(0.2 n))`` ids when n >= 2."""
    if held_out is not None:
        missing = sorted(set(held_out) - set(ids))
        if missing:
            raise ValueError(f"held-out objects {missing} are not in the data (have {ids})")
        val = sorted(held_out)
    else:
        val = ids[len(ids) - max(1, round(0.2 * len(ids))) :] if len(ids) >= 2 else []
    train = [i for i in ids if i not in val]
    if not train:
        raise ValueError(f"held-out objects {val} cover every object ({ids}); nothing left to train on")
    return train, val


def window_dataset(root: str | Path, cfg: PriorConfig, objects: list[int] | None, *, skip_bad: bool = False):
    """``HumanWindowDataset`` with the image size, history and offsets of ``cfg`` (``skip_bad``: leave out
    recordings that fail their checks, listed in ``dataset.skipped``)."""
    from dexmani_warp.human.dataset import HumanWindowDataset

    return HumanWindowDataset(
        root,
        image_size=cfg.image_size,
        history=cfg.history,
        delta=cfg.delta,
        horizon=cfg.horizon,
        stride=cfg.stride,
        objects=objects,
        skip_bad=skip_bad,
    )

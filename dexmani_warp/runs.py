"""Output folders of runs and generators: earlier work is never replaced silently, nothing is left half-made.

Every command that writes a folder of results (``train/run.py``, ``train/pretrain.py``, the synthetic
generator) claims it first::

    check_output(out, resume=a.resume, overwrite=a.overwrite)  # in the preflight: refusals come first
    with claim_output(out, resume=a.resume, overwrite=a.overwrite, product="checkpoint.pt"):
        ...                                               # train; writes out/checkpoint.pt atomically

Rules (``claim_output``):

- a missing or empty folder is new: it is used, and removed again (or emptied) if the command ends before
  it wrote its first ``product`` file, so a run that fails after starting leaves no empty run folder;
- a folder holding files, without ``--resume`` or ``--overwrite``: refused, naming both flags;
- ``--resume``: the folder must hold a product to continue from; it is never removed;
- ``--overwrite``: the old folder is moved aside (``<name>.replaced-<time>``) and deleted once the new
  command wrote its first product; if the new one ends before that, the old folder is put back. Only a
  folder that looks like this kind of output (``markers``) is replaced, never one of unrelated files;
- ``keep``: names of files that a launcher writes beside the output before the command starts (the
  experiment queue's ``QUEUE_FILES``): they do not make a folder hold output, an undo never deletes them,
  and ``--overwrite`` carries them into the new folder.

Files inside are written through :mod:`dexmani_warp.atomic` (temp file + ``os.replace``).
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import shutil
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

# what train/experiments.py writes into a run folder before train/run.py claims it: the run's recorded
# queue settings and the log of its commands
QUEUE_FILES = ("experiment.json", "queue.log")


class OutputError(ValueError):
    """An output folder cannot be used as asked; the message names the folder and the way out."""


def check_writable(path: str | os.PathLike) -> None:
    """Raise OutputError unless ``path`` (or, while it does not exist, its nearest parent) takes new files.

    Tries a real file (``os.access`` alone says yes on read-only mounts and to root).
    """
    p = Path(path)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{path}: cannot create the output folder ({probe} is a file, not a folder)")
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".write-test.")
        os.close(fd)
        os.remove(tmp)
    except OSError as e:
        raise OutputError(f"{path}: the output folder is not writable ({probe}: {e.strerror})") from None


def _has_product(folder: Path, product: str | Sequence[str]) -> bool:
    pats = [product] if isinstance(product, str) else list(product)
    return any(next(folder.glob(p), None) is not None for p in pats)


class Claim:
    """The claimed folder (``path``); see :func:`claim_output`. ``backup`` is the replaced folder, if any."""

    def __init__(
        self, path: Path, product, existed: bool, backup: Path | None, resume: bool, keep: Sequence[str] = ()
    ):
        self.path, self.product, self.existed, self.backup, self.resume = (
            path,
            product,
            existed,
            backup,
            resume,
        )
        self.keep = tuple(keep)

    def finish(self) -> None:
        """Keep the folder if it holds a product, else undo the claim; drop or restore the backup."""
        if self.resume:
            return
        made = self.path.is_dir() and _has_product(self.path, self.product)
        if made:
            if self.backup is not None:
                shutil.rmtree(self.backup, ignore_errors=True)
            return
        if self.path.is_dir():
            if self.existed and self.backup is None:  # a folder the user or a launcher made: as it was
                for child in self.path.iterdir():
                    if child.name not in self.keep:
                        shutil.rmtree(child) if child.is_dir() else child.unlink()
            else:
                shutil.rmtree(self.path, ignore_errors=True)
        if self.backup is not None:
            os.replace(self.backup, self.path)


@contextlib.contextmanager
def claim_output(
    path: str | os.PathLike,
    *,
    resume: bool = False,
    overwrite: bool = False,
    product: str | Sequence[str] = "checkpoint.pt",
    markers: Sequence[str] = (),
    what: str = "run",
    active: bool = True,
    keep: Sequence[str] = (),
) -> Iterator[Claim | None]:
    """Claim ``path`` for a command's output (module docstring); ``active=False`` (torchrun ranks > 0) skips.

    Args:
        product: glob(s), relative to the folder, of the files that make the output worth keeping.
        markers: globs of files that identify this kind of output (with ``product``) for ``--overwrite``.
        what: the kind of output in messages ("run", "pretraining run", "dataset").
        keep: file names a launcher wrote beside the output (module docstring), e.g. ``QUEUE_FILES``.
    """
    if not active:
        yield None
        return
    claim = prepare_output(
        path, resume=resume, overwrite=overwrite, product=product, markers=markers, what=what, keep=keep
    )
    try:
        yield claim
    finally:
        claim.finish()


def check_output(
    path, *, resume=False, overwrite=False, product="checkpoint.pt", markers=(), what="run", keep=()
) -> str:
    """The checks of :func:`claim_output` without touching anything; -> "new" | "resume" | "overwrite".

    Commands call it in their preflight, so that a refusal comes before any expensive work.
    """
    p = Path(path)
    if resume and overwrite:
        raise OutputError(f"{p}: --resume continues the {what} there, --overwrite replaces it; pass one")
    if p.exists() and not p.is_dir():
        raise OutputError(f"{p}: is a file, not an output folder")
    if resume:
        if not (p.is_dir() and _has_product(p, product)):
            raise OutputError(f"--resume: {p} holds no {what} to continue (no {_names(product)})")
        return "resume"
    check_writable(p)
    held = sorted(c.name for c in p.iterdir() if c.name not in keep) if p.is_dir() else []
    if not held:
        return "new"
    if not overwrite:
        listing = ", ".join(held[:4])
        raise OutputError(
            f"{p}: already holds a {what} ({listing}); pass --resume to continue it, --overwrite to replace "
            "it, or choose another --out"
        )
    known = [product] if isinstance(product, str) else list(product)
    if not _has_product(p, [*known, *markers]):
        raise OutputError(
            f"{p}: holds files that are not a {what} (no {_names(known + list(markers))}); "
            "--overwrite replaces only earlier output of this command, choose another --out"
        )
    return "overwrite"


def prepare_output(
    path, *, resume=False, overwrite=False, product="checkpoint.pt", markers=(), what="run", keep=()
) -> Claim:
    """The checks and the move of :func:`claim_output`; call ``claim.finish()`` when the command ends."""
    p = Path(path)
    mode = check_output(
        p, resume=resume, overwrite=overwrite, product=product, markers=markers, what=what, keep=keep
    )
    if mode == "resume":
        return Claim(p, product, True, None, resume=True, keep=keep)
    if mode == "new":
        existed = p.is_dir()
        p.mkdir(parents=True, exist_ok=True)
        return Claim(p, product, existed=existed, backup=None, resume=False, keep=keep)
    backup = p.with_name(f"{p.name}.replaced-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}")
    os.replace(p, backup)
    p.mkdir()
    for name in keep:  # copies: an undo puts the backup, with its own, back in place
        if (backup / name).is_file():
            shutil.copy2(backup / name, p / name)
    return Claim(p, product, existed=True, backup=backup, resume=False, keep=keep)


def _names(globs) -> str:
    return " / ".join([globs] if isinstance(globs, str) else list(globs))


def write_curve(out: str | os.PathLike, curve: list[dict]) -> None:
    """A run's learning curve, one row per logged iteration: ``<out>/curve.json`` and ``<out>/curve.csv``
    (atomic; the csv's columns are the union of the rows' keys, so a resumed older curve keeps its rows)."""
    from dexmani_warp.atomic import atomic_write_json, atomic_write_text

    atomic_write_json(os.path.join(out, "curve.json"), curve, indent=1)
    buf = io.StringIO()
    fields = list(dict.fromkeys(k for row in curve for k in row))  # a resumed older curve lacks new columns
    w = csv.DictWriter(buf, fieldnames=fields, restval="")
    w.writeheader()
    w.writerows(curve)
    atomic_write_text(os.path.join(out, "curve.csv"), buf.getvalue())

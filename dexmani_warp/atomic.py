"""Atomic file writes: write a temp file in the target's folder, then ``os.replace`` it into place.

An interrupted write never leaves a half-written file, and an existing file stays untouched until the new
one is complete. Every writer in the project (checkpoints, priors, recordings, USD, manifests, JSON reports,
plots) goes through :func:`atomic_path`. A write that fails for lack of space or permission raises an
``OSError`` (same errno, same subclass) whose message names the target file and says that the previous
one is unchanged; the temp file is removed.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path``, on error it is removed.

    ``suffix`` defaults to the target's own (some writers pick the format from it, e.g. savefig, np.savez).
    The result gets the usual permissions (0666 minus the umask; mkstemp would leave 0600).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix or path.suffix)
        os.close(fd)
    except OSError as e:
        raise _named(e, path) from e
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except OSError as e:
        if e.errno is None:
            raise
        raise _named(e, path) from e
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _named(err: OSError, path: Path) -> OSError:
    """``err`` again (same errno, so the same subclass), its message naming the target ``path``."""
    keep = "the previous file is unchanged" if path.exists() else "no file was made"
    return OSError(err.errno, f"{path}: not written ({err.strerror}); {keep}")


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def atomic_replace_block(path: str | os.PathLike, begin: str, end: str, body: str) -> None:
    """Replace the text between the marker lines ``begin`` and ``end`` of ``path`` (a generated block of a
    document) by ``body``, markers kept, atomically. ValueError naming the file when a marker is missing."""
    path = Path(path)
    text = path.read_text()
    if begin not in text or end not in text:
        raise ValueError(f"{path}: missing the markers {begin!r} / {end!r}")
    block = f"{begin}\n\n{body}\n{end}"
    atomic_write_text(
        path, re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    )


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_torch(path: str | os.PathLike, obj) -> None:
    """``torch.save(obj)`` to ``path`` atomically.

    Serialised in memory first, then written as bytes: torch's own file writer reports a full disk as a
    ``RuntimeError`` ("unexpected pos ..."), a plain write as the ``OSError`` it is (named by atomic_path).
    """
    import io

    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    with atomic_path(path, suffix=".tmp") as tmp:
        tmp.write_bytes(buf.getbuffer())


def atomic_write_json(path: str | os.PathLike, obj, **dump_kw) -> None:
    """``json.dump(obj, **dump_kw)`` to ``path`` atomically."""
    atomic_write_text(path, json.dumps(obj, **dump_kw))

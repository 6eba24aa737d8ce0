"""A torch checkpoint split into files of bounded size, written atomically, read back as one dict.

Some ways of moving files cap the size of each file (object stores with part limits, result transfers from
batch machines, attachment limits). ``save_checkpoint(path, obj, max_bytes=N)`` then writes the tensors of
``obj`` into shard files of at most ``N`` bytes each (file size, torch's own framing included) and, last,
``path`` itself: the same nested dict with each of those tensors replaced by a reference ``{"__shard__": i,
"__key__": k}``. Everything that is not a tensor (iteration, ``infos``) stays in ``path``, so a reader that
only wants the recorded settings can ``torch.load(path)`` as before. ``load_checkpoint(path)`` puts the
tensors back.

File layout, for ``path = runs/x/checkpoint.pt`` and ``N`` = 16 MiB::

    runs/x/checkpoint.pt                       the dict, tensors replaced by references (small)
    runs/x/checkpoint.pt.<token>.shard-000.pt  {key: tensor} of at most N bytes of tensor data
    runs/x/checkpoint.pt.<token>.shard-001.pt  ...

``<token>`` is new at every save, so writing a checkpoint never touches the shards that the previous
``path`` refers to: the shards are written first, then ``path`` is replaced atomically (the commit point),
then the previous save's shards are deleted. An interrupted save leaves the previous checkpoint whole (and
at most some unreferenced shards, removed by the next save). Without ``max_bytes`` the checkpoint is one
ordinary ``torch.save`` file, as ``torch.load`` writes it.

A single tensor larger than a file is cut along its first dimension into pieces that fit one.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

import torch

from dexmani_warp.atomic import atomic_write_torch

#: bytes that torch.save adds to a file (zip directory, pickle) and to each tensor in it (header, alignment):
#: measured at about 400 and 150 with torch 2.13; the margins are generous
FILE_OVERHEAD, TENSOR_OVERHEAD = 8192, 1024

SHARD = "__shard__"
KEY = "__key__"
PIECES = "__pieces__"  # a tensor cut into pieces: [{"__shard__": i, "__key__": k}, ...] along dim 0


def shard_files(path: str | os.PathLike) -> list[Path]:
    """Every shard file beside ``path`` (of any save, referenced or not)."""
    path = Path(path)
    return sorted(path.parent.glob(f"{path.name}.*.shard-*.pt"))


def _tensors(obj, prefix: str = "") -> list[tuple[str, torch.Tensor]]:
    """(dotted key, tensor) of every tensor in nested dicts / lists, in a fixed order."""
    if isinstance(obj, torch.Tensor):
        return [(prefix, obj)]
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, (list, tuple)) else ()
    out = []
    for k, v in items:
        out += _tensors(v, f"{prefix}/{k!r}")
    return out


def _replace(obj, refs: dict[str, object], prefix: str = ""):
    """``obj`` with each tensor at a key of ``refs`` replaced by ``refs[key]``."""
    if isinstance(obj, torch.Tensor):
        return refs.get(prefix, obj)
    if isinstance(obj, dict):
        return {k: _replace(v, refs, f"{prefix}/{k!r}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_replace(v, refs, f"{prefix}/{i!r}") for i, v in enumerate(obj))
    return obj


def _pieces(t: torch.Tensor, max_bytes: int) -> list[torch.Tensor]:
    """``t`` cut along dim 0 into pieces of at most ``max_bytes`` (one piece when it fits)."""
    size = t.numel() * t.element_size()
    if size <= max_bytes:
        return [t]
    if t.dim() == 0 or t.shape[0] < 2:
        raise ValueError(f"a tensor of {size} bytes and shape {tuple(t.shape)} cannot be cut to {max_bytes}")
    row = size // t.shape[0]
    if row > max_bytes:
        raise ValueError(f"one row of a tensor of shape {tuple(t.shape)} is {row} bytes > {max_bytes}")
    step = max(1, max_bytes // row)
    return list(torch.split(t, step, dim=0))


def save_checkpoint(path: str | os.PathLike, obj: dict, max_bytes: int | None = None) -> list[Path]:
    """Write ``obj`` to ``path`` (one file, or shards of at most ``max_bytes`` of tensor data + ``path``).

    Returns the files written, ``path`` last. Shards of earlier saves at ``path`` are removed once ``path``
    refers to the new ones.
    """
    path = Path(path)
    old = shard_files(path)
    if max_bytes is None:
        atomic_write_torch(path, obj)
        written = [path]
    else:
        data = max_bytes - FILE_OVERHEAD - TENSOR_OVERHEAD  # tensor bytes that fit one file
        if data <= 0:
            raise ValueError(f"max_bytes {max_bytes}: must exceed {FILE_OVERHEAD + TENSOR_OVERHEAD}")
        token = secrets.token_hex(4)
        shards: list[dict[str, torch.Tensor]] = [{}]
        used = [FILE_OVERHEAD]  # file bytes of each shard so far
        refs: dict[str, object] = {}
        for key, t in _tensors(obj):
            t = t.detach().cpu().contiguous()
            placed = []
            for n, piece in enumerate(_pieces(t, data)):
                size = piece.numel() * piece.element_size() + TENSOR_OVERHEAD
                if used[-1] + size > max_bytes and shards[-1]:
                    shards.append({})
                    used.append(FILE_OVERHEAD)
                k = key if n == 0 else f"{key}#{n}"
                shards[-1][k] = piece.clone()  # a view would save its whole parent storage
                used[-1] += size
                placed.append({SHARD: len(shards) - 1, KEY: k})
            refs[key] = placed[0] if len(placed) == 1 else {PIECES: placed}
        written = []
        for i, shard in enumerate(shards):
            shard_path = path.with_name(f"{path.name}.{token}.shard-{i:03d}.pt")
            atomic_write_torch(shard_path, shard)
            written.append(shard_path)
        skeleton = _replace(obj, refs)
        skeleton["__shards__"] = [p.name for p in written]
        atomic_write_torch(path, skeleton)  # the commit point: from here on path refers to the new shards
        written.append(path)
    for p in old:
        if p not in written:
            p.unlink(missing_ok=True)
    return written


def _restore(obj, shards: list[dict], where: Path):
    if isinstance(obj, dict) and SHARD in obj and KEY in obj and len(obj) == 2:
        try:
            return shards[obj[SHARD]][obj[KEY]]
        except (IndexError, KeyError):
            raise ValueError(f"{where}: shard {obj[SHARD]} has no tensor '{obj[KEY]}'") from None
    if isinstance(obj, dict) and PIECES in obj and len(obj) == 1:
        return torch.cat([_restore(p, shards, where) for p in obj[PIECES]], dim=0)
    if isinstance(obj, dict):
        return {k: _restore(v, shards, where) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_restore(v, shards, where) for v in obj)
    return obj


def load_checkpoint(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> object:
    """``torch.load(path)``, with a sharded checkpoint's tensors put back; a missing shard is a
    FileNotFoundError that names it."""
    path = Path(path)
    obj = torch.load(path, map_location=map_location, weights_only=False)
    if not isinstance(obj, dict) or "__shards__" not in obj:
        return obj
    names = obj.pop("__shards__")
    shards = []
    for name in names:
        shard_path = path.with_name(name)
        if not shard_path.is_file():
            raise FileNotFoundError(f"{path}: its shard {shard_path} is missing (it belongs beside the file)")
        shards.append(torch.load(shard_path, map_location=map_location, weights_only=True))
    return _restore(obj, shards, path)

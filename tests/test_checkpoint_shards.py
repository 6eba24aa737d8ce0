"""dexmani_warp.checkpoint_shards: bounded files, the same dict back, a new save never breaks the old one."""

import pytest
import torch

from dexmani_warp import checkpoint_shards as CS
from dexmani_warp.rl.runner import read_checkpoint

LIMIT = 40_000  # bytes per file


def _ckpt(scale: float = 1.0) -> dict:
    g = torch.Generator().manual_seed(0)
    return {
        "actor_state_dict": {"w": scale * torch.randn(60, 50, generator=g), "b": torch.zeros(50)},
        "optimizer_state_dict": {
            "state": {0: {"exp_avg": torch.randn(30, 40, generator=g), "step": torch.tensor(3.0)}}
        },
        "big": torch.randn(25_000, generator=g),  # 100 kB: cut into pieces
        "iter": 7,
        "infos": {"task": "cap", "list": [torch.ones(3), "x"]},
    }


def _equal(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(map(_equal, a, b))
    return a == b


def test_sharded_files_stay_under_the_limit_and_load_back_equal(tmp_path):
    path = tmp_path / "checkpoint.pt"
    ck = _ckpt()
    written = CS.save_checkpoint(path, ck, LIMIT)
    assert written[-1] == path and len(written) >= 5
    assert all(p.stat().st_size <= LIMIT for p in written)
    assert _equal(CS.load_checkpoint(path), ck)
    assert _equal(read_checkpoint(path), ck)
    # the settings are readable from the main file alone
    plain = torch.load(path, weights_only=False)
    assert plain["iter"] == 7 and plain["infos"]["task"] == "cap"


def test_one_file_without_a_limit(tmp_path):
    path = tmp_path / "checkpoint.pt"
    assert CS.save_checkpoint(path, _ckpt()) == [path]
    assert CS.shard_files(path) == [] and _equal(torch.load(path, weights_only=False), _ckpt())


def test_a_new_save_replaces_the_old_shards_only_after_it_committed(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    CS.save_checkpoint(path, _ckpt(1.0), LIMIT)
    first = set(CS.shard_files(path))
    real = CS.atomic_write_torch

    def fail_on_main(p, obj):
        if p == path:
            raise OSError(28, "No space left on device")
        real(p, obj)

    monkeypatch.setattr(CS, "atomic_write_torch", fail_on_main)
    with pytest.raises(OSError):
        CS.save_checkpoint(path, _ckpt(2.0), LIMIT)
    assert _equal(CS.load_checkpoint(path), _ckpt(1.0))  # the interrupted save broke nothing
    monkeypatch.setattr(CS, "atomic_write_torch", real)
    CS.save_checkpoint(path, _ckpt(3.0), LIMIT)
    assert _equal(CS.load_checkpoint(path), _ckpt(3.0))
    assert not first & set(CS.shard_files(path))  # the earlier shards (and the unreferenced ones) are gone
    assert len(CS.shard_files(path)) == len(torch.load(path, weights_only=False)["__shards__"])


def test_a_missing_shard_and_a_too_small_limit_are_named(tmp_path):
    path = tmp_path / "checkpoint.pt"
    CS.save_checkpoint(path, _ckpt(), LIMIT)
    gone = CS.shard_files(path)[1]
    gone.unlink()
    with pytest.raises(FileNotFoundError, match=gone.name):
        read_checkpoint(path)
    with pytest.raises(ValueError, match="max_bytes 100"):
        CS.save_checkpoint(tmp_path / "x.pt", _ckpt(), 100)

"""Two small generated recordings -> cached labels -> training batches with the contract's keys and shapes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dexmani_warp.human.dataset import HumanWindowDataset
from dexmani_warp.human.format import list_recordings
from dexmani_warp.human.labels import cache_path, load_labels
from dexmani_warp.human.shapes import get_object

B, H, S = 16, 8, 16
SHAPES = {
    "rgb": ((B, H, 3, S, S), torch.uint8),
    "tactile": ((B, H, 5), torch.float32),
    "m_t": ((B, 6), torch.float32),
    "d": ((B, 3), torch.float32),
    "v_pos": ((B, 6), torch.float32),
    "alpha": ((B,), torch.float32),
    "stationary": ((B,), torch.bool),
    "degenerate": ((B,), torch.bool),
    "fixed_contacts": ((B,), torch.bool),
    "m_future": ((B, 4, 6), torch.float32),
    "action": ((B, 20), torch.float32),
    "action_future": ((B, 4, 20), torch.float32),
    "a_dir": ((B, 20), torch.float32),
    "a_alpha": ((B,), torch.float32),
    "a_stationary": ((B,), torch.bool),
    "object_id": ((B,), torch.int64),
    "recording": ((B,), torch.int64),
    "t": ((B,), torch.int64),
}


@pytest.fixture(scope="module")
def ds(tiny_root):
    return HumanWindowDataset(tiny_root, image_size=S)


def test_batch_contract(ds, tiny_root):
    b = next(ds.batches(B, "cpu", generator=torch.Generator().manual_seed(0)))
    assert set(b) == set(SHAPES)
    for k, (shape, dtype) in SHAPES.items():
        assert tuple(b[k].shape) == shape and b[k].dtype == dtype, k
    assert all(cache_path(p).exists() for p in list_recordings(tiny_root))
    # d is the recording's turn axis with its sense: recording 0 turns about +z, recording 1 about -z
    sense = 1.0 - 2.0 * (b["recording"] % 2).float()
    torch.testing.assert_close(b["d"], torch.stack([0 * sense, 0 * sense, sense], -1))
    assert b["rgb"].float().std() > 5  # real images, not zeros
    assert set(b["tactile"].unique().tolist()) <= {0.0, 1.0}
    assert torch.all(b["t"] >= H - 1)


def test_windows_match_labels(ds):
    b = ds.gather(torch.arange(len(ds)))
    rec, t = b["recording"].numpy(), b["t"].numpy()
    for r in range(len(ds.files)):
        lab = load_labels(ds.files[r])
        sel = rec == r
        tr = t[sel]
        np.testing.assert_array_equal(b["m_t"][sel].numpy(), lab["m"][tr])
        dm = lab["m"][tr + 4] - lab["m"][tr]
        n = np.linalg.norm(dm, axis=1)
        np.testing.assert_allclose(b["v_pos"][sel].numpy(), dm / (n[:, None] + 1e-8), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["alpha"][sel].numpy(), np.log1p(n), rtol=1e-5)
        np.testing.assert_array_equal(b["m_future"][sel].numpy(), lab["m"][tr[:, None] + 4 * np.arange(1, 5)])
        np.testing.assert_array_equal(b["tactile"][sel][:, -1].numpy(), lab["contact"][tr])
        np.testing.assert_array_equal(b["tactile"][sel][:, 0].numpy(), lab["contact"][tr - H + 1])
        np.testing.assert_array_equal(b["action"][sel].numpy(), lab["q"][tr])
        c = lab["contact"]
        fixed = np.all([np.all(c[tr + k] == c[tr], -1) for k in range(1, 5)], 0)
        np.testing.assert_array_equal(b["fixed_contacts"][sel].numpy(), fixed)
        T = len(lab["m"])
        assert tr.min() == H - 1 and tr.max() == T - 17  # full history and future (stride 4 x horizon 4)
    assert 0.1 < b["fixed_contacts"].float().mean() < 1.0  # windows with one contact set exist
    nonstat = ~b["a_stationary"]
    torch.testing.assert_close(b["a_dir"][nonstat].norm(dim=1), torch.ones(int(nonstat.sum())))


def test_epoch_covers_every_window_once(ds):
    seen = torch.cat([b["t"] * 10 + b["recording"] for b in ds.batches(100, shuffle=True)])
    assert len(seen) == len(ds) and len(seen.unique()) == len(ds)
    one = ds[3]
    assert one["rgb"].shape == (H, 3, S, S) and one["m_t"].shape == (6,)


def test_objects_filter_and_resize(tiny_root, ds):
    names = {int(o) for o in ds.gather(torch.arange(len(ds)))["object_id"].unique()}
    assert len(names) == 2
    only = HumanWindowDataset(tiny_root, image_size=8, objects=["cap_r30"])
    b = only.gather(torch.arange(len(only)))
    assert b["object_id"].unique().tolist() == [get_object("cap_r30").object_id] and b["rgb"].shape[-1] == 8
    with pytest.raises(ValueError, match="no recording"):
        HumanWindowDataset(tiny_root, image_size=8, objects=["teapot"])
    with pytest.raises(ValueError, match="history"):
        HumanWindowDataset(tiny_root, image_size=8, history=0)

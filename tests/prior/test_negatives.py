import math

import pytest
import torch

from dexmani_warp.prior.config import NegativeMix
from dexmani_warp.prior.negatives import (
    KIND_FRAME,
    KIND_MISMATCHED,
    KIND_RANDOM,
    KIND_REVERSED,
    negative_kinds,
    random_rotations,
    rotate_manipulability,
    sample_negatives,
    unvech,
    vech,
)

MIX = NegativeMix()  # 1 reversed, 3 random, 2 mismatched, 2 frame


def unit(b, d, seed=0):
    x = torch.randn(b, d, generator=torch.Generator().manual_seed(seed))
    return x / x.norm(dim=1, keepdim=True)


def test_kinds_and_composition():
    kinds = negative_kinds(MIX)
    assert kinds.tolist() == [KIND_REVERSED] + [KIND_RANDOM] * 3 + [KIND_MISMATCHED] * 2 + [KIND_FRAME] * 2
    assert MIX.total == 8


@pytest.mark.parametrize("dd", [6, 20])
def test_negatives_per_kind(dd):
    b = 64
    v = unit(b, dd)
    valid = torch.ones(b, dtype=torch.bool)
    valid[:10] = False
    neg = sample_negatives(v, MIX, valid=valid, generator=torch.Generator().manual_seed(1))
    kinds = negative_kinds(MIX)
    assert neg.shape == (b, 8, dd)
    assert torch.allclose(neg.norm(dim=-1), torch.ones(b, 8), atol=1e-5)
    assert torch.equal(neg[:, kinds == KIND_REVERSED, :], -v[:, None])
    # mismatched: each is either another valid row's v+ (never the row itself) or a fresh random direction
    mis = neg[:, kinds == KIND_MISMATCHED].reshape(-1, dd)
    dist = (mis[:, None] - v[None]).norm(dim=-1)  # [b*2, b]
    row = torch.arange(b).repeat_interleave(2)
    hit = dist.min(1).values < 1e-6
    assert hit.float().mean() > 0.9
    donor = dist.argmin(1)[hit]
    assert bool(valid[donor].all()) and bool((donor != row[hit]).all())
    # random: not equal to any v+ and roughly isotropic
    rnd = neg[:, kinds == KIND_RANDOM].reshape(-1, dd)
    assert torch.cdist(rnd, v).min() > 1e-3
    assert rnd.mean(0).abs().max() < 0.25
    # frame: same norm, differs from v+
    fr = neg[:, kinds == KIND_FRAME]
    assert ((fr - v[:, None]).norm(dim=-1) > 1e-4).float().mean() > 0.95


def test_frame_negative_is_a_frame_rotation_of_manipulability():
    v = unit(32, 6)
    rot = random_rotations(32, "cpu", torch.Generator().manual_seed(2))
    assert torch.allclose(rot @ rot.transpose(1, 2), torch.eye(3).expand(32, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(rot), torch.ones(32), atol=1e-5)
    moved = rotate_manipulability(v, rot)
    # invariants of a similarity transform: trace and eigenvalues of the symmetric matrix
    tr = lambda x: x[:, :3].sum(1)  # noqa: E731
    assert torch.allclose(tr(moved), tr(v), atol=1e-5)
    ev = lambda x: torch.linalg.eigvalsh(unvech(x))  # noqa: E731
    assert torch.allclose(ev(moved), ev(v), atol=1e-5)
    assert torch.allclose(vech(unvech(v)), v) and math.isclose(float(unvech(v[:1]).norm()), 1.0, rel_tol=1e-5)


def test_action_frame_negative_permutes_fingers():
    v = unit(16, 20)
    neg = sample_negatives(v, NegativeMix(0, 0, 0, 2), generator=torch.Generator().manual_seed(3))
    assert torch.equal(neg[:, :, :4], v[:, None, :4].expand(-1, 2, -1))  # thumb block kept
    blocks = neg[:, :, 4:].reshape(16, 2, 4, 4)
    orig = v[:, 4:].reshape(16, 1, 4, 4)
    assert not torch.equal(blocks, orig.expand_as(blocks))
    # the multiset of finger blocks is unchanged
    assert torch.allclose(blocks.sum(2), orig.sum(2).expand(-1, 2, -1), atol=1e-6)


def test_bad_dim():
    with pytest.raises(ValueError, match="descriptor dim"):
        sample_negatives(unit(4, 5), MIX)

import math

import torch

from dexmani_warp.prior.losses import direction_loss, info_nce, masked_mean, reconstruction_loss


def test_info_nce_hand_computed():
    e = torch.tensor([[0.0, 1.0, 2.0], [1.0, 0.0, 0.0]])
    # row 0, tau 1: -log(1 / (1 + e^-1 + e^-2)); row 1: -log(e^-1 / (e^-1 + 2))
    r0 = math.log(1 + math.exp(-1) + math.exp(-2))
    r1 = -math.log(math.exp(-1) / (math.exp(-1) + 2))
    assert math.isclose(float(info_nce(e, 1.0)), (r0 + r1) / 2, rel_tol=1e-6)
    # tau 0.1, second row excluded: logits [-1, 0, -3] -> 1 + log(e^-1 + 1 + e^-3)
    e2 = torch.tensor([[0.1, 0.0, 0.3], [9.0, 0.0, 0.0]])
    w = torch.tensor([1.0, 0.0])
    want = 1 + math.log(math.exp(-1) + 1 + math.exp(-3))
    assert math.isclose(float(info_nce(e2, 0.1, w)), want, rel_tol=1e-6)


def test_info_nce_excluded_rows_and_gradient_direction():
    e = torch.tensor([[0.5, 0.2, 0.9]], requires_grad=True)
    info_nce(e, 0.1).backward()
    assert e.grad[0, 0] > 0 and e.grad[0, 1] < 0  # push the positive down, the strongest negative up
    assert float(info_nce(e.detach(), 0.1, torch.zeros(1))) == 0.0


def test_masked_terms():
    assert float(masked_mean(torch.tensor([1.0, 3.0]), torch.tensor([0.0, 1.0]))) == 3.0
    pred, tgt = torch.zeros(1, 4, 2), torch.ones(1, 4, 2)
    tgt[0, 0] = 5.0  # an unmasked token with a huge error must not count
    masked = torch.tensor([[False, True, True, False]])
    assert float(reconstruction_loss(pred, tgt, masked)) == 1.0
    v = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    assert float(direction_loss(v, v, torch.ones(2))) < 1e-6
    assert math.isclose(float(direction_loss(-v, v, torch.tensor([1.0, 0.0]))), 2.0, rel_tol=1e-6)

"""Robot and human tactile binarisation on the Warp CPU device."""

import numpy as np
import pytest
import torch

from dexmani_warp.tactile import human_tactile_binary, robot_tactile_binary

F32_THRESH = np.float32(0.01)


def test_robot_threshold_is_exact():
    above = np.nextafter(F32_THRESH, np.float32(1.0))
    below = np.nextafter(F32_THRESH, np.float32(0.0))
    f = torch.tensor(
        [[0.0, below, F32_THRESH, above, 5.0], [-1.0, 0.02, 0.005, 0.01, 1e-3]], dtype=torch.float32
    )
    got = robot_tactile_binary(f)
    assert got.dtype == torch.bool and got.shape == (2, 5)
    assert got.tolist() == [[False, False, False, True, True], [False, True, False, False, False]]
    assert robot_tactile_binary(f, threshold=0.0).tolist() == (f > 0).tolist()


def test_robot_noise_is_seeded_and_deterministic():
    f = torch.zeros(512, 5)
    a = robot_tactile_binary(f, noise_std=0.1, threshold=0.0, seed=3, step=7)
    assert torch.equal(a, robot_tactile_binary(f, noise_std=0.1, threshold=0.0, seed=3, step=7))
    assert torch.equal(
        a,
        robot_tactile_binary(
            f, noise_std=0.1, threshold=0.0, seed=3, step=torch.tensor([7], dtype=torch.int32)
        ),
    )
    assert not torch.equal(a, robot_tactile_binary(f, noise_std=0.1, threshold=0.0, seed=3, step=8))
    assert not torch.equal(a, robot_tactile_binary(f, noise_std=0.1, threshold=0.0, seed=4, step=7))
    # no noise: the seed and step are irrelevant
    g = torch.rand(64, 5) * 0.02
    assert torch.equal(robot_tactile_binary(g, seed=1, step=2), robot_tactile_binary(g, seed=9, step=5))


def test_robot_noise_has_the_requested_sigma():
    """P(force + N(0, sigma) > c) over 40k draws matches the normal tail at c = 0, sigma, 2 sigma."""
    f = torch.zeros(8192, 5)
    for c, tail in ((0.0, 0.5), (0.1, 0.158655), (0.2, 0.022750)):
        frac = robot_tactile_binary(f, noise_std=0.1, threshold=c, seed=11, step=1).float().mean().item()
        assert abs(frac - tail) <= 0.01, (c, frac)
    shifted = robot_tactile_binary(f + 0.1, noise_std=0.1, threshold=0.1, seed=11, step=1)
    assert abs(shifted.float().mean().item() - 0.5) <= 0.01


def test_robot_out_argument_is_written_in_place():
    f = torch.tensor([[0.0, 0.02, 0.0, 0.02, 0.0]])
    out = torch.zeros(1, 5, dtype=torch.bool)
    res = robot_tactile_binary(f, out=out)
    assert res.data_ptr() == out.data_ptr() and out.tolist() == [[False, True, False, True, False]]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"normal_force": torch.zeros(4, 4)}, "normal_force: expected shape"),
        ({"normal_force": torch.full((2, 5), float("nan"))}, "normal_force: contains NaN"),
        ({"noise_std": -0.1}, "noise_std: must be"),
        ({"step": -1}, "step: expected"),
        ({"step": torch.tensor([1], dtype=torch.int64)}, "step: expected a one-element int32"),
        ({"step": torch.zeros(1, dtype=torch.int32, device="meta")}, "step: is on meta"),
        ({"seed": 2**40}, "seed: expected"),
        ({"out": torch.zeros(2, 5)}, "out: expected"),
    ],
)
def test_robot_bad_input_names_the_argument(kwargs, match):
    args = {"normal_force": torch.zeros(2, 5), **kwargs}
    with pytest.raises((ValueError, TypeError), match=match):
        robot_tactile_binary(args.pop("normal_force"), **args)


def _finger_map(rng, n_taxel=256):
    perm = rng.permutation(n_taxel)
    return [perm[i * 20 : (i + 1) * 20 - i].tolist() for i in range(5)]  # disjoint, uneven sizes


def test_human_matches_reference(ref, rng):
    taxels = rng.integers(0, 256, (300, 256), dtype=np.uint8)
    taxels[rng.random(taxels.shape) < 0.7] = 0
    fmap = _finger_map(rng)
    binary, force, tau = human_tactile_binary(taxels, fmap)
    b_ref, f_ref, tau_ref = ref.human_binary(taxels, fmap)
    assert force.dtype == torch.float32 and binary.dtype == torch.bool and binary.shape == (300, 5)
    assert np.array_equal(force.numpy(), f_ref)  # integer sums: exact in float32
    assert tau == pytest.approx(tau_ref, rel=1e-12)
    assert np.array_equal(binary.numpy(), b_ref)
    b2, _, tau2 = human_tactile_binary(torch.from_numpy(taxels), fmap, ratio=0.5, percentile=50.0)
    assert tau2 == pytest.approx(0.5 * np.percentile(f_ref, 50.0), rel=1e-12)
    assert np.array_equal(b2.numpy(), f_ref > tau2)


def test_human_threshold_by_hand():
    """20 frames; only the thumb presses, with f = 0, 10, ..., 190: P95 over all 100 values is the
    interpolated 95th of [0 x 80, 0..190], tau = 0.15 P95 and contacts are f > tau."""
    taxels = np.zeros((20, 256), np.uint8)
    taxels[:, 0] = np.arange(20) * 5
    taxels[:, 1] = np.arange(20) * 5
    fmap = [[0, 1], [2], [3, 4], [], [255]]
    binary, force, tau = human_tactile_binary(taxels, fmap)
    assert force[:, 0].tolist() == [10.0 * t for t in range(20)] and not force[:, 1:].any()
    values = np.sort(np.concatenate([np.zeros(80), 10.0 * np.arange(20)]))
    pos = 0.95 * 99  # numpy's linear percentile
    want = 0.15 * (values[int(pos)] + (pos - int(pos)) * (values[int(pos) + 1] - values[int(pos)]))
    assert tau == pytest.approx(want)
    assert binary[:, 0].tolist() == [10.0 * t > want for t in range(20)] and not binary[:, 1:].any()


@pytest.mark.parametrize(
    "taxels, fmap, match",
    [
        (np.zeros((4, 256), np.float32), None, "taxels: expected dtype uint8"),
        (np.zeros((4, 2, 128), np.uint8), None, "taxels: expected shape"),
        (np.zeros((0, 256), np.uint8), None, "taxels: the recording has no frames"),
        (None, [[0], [1], [2], [3]], "finger_taxels: expected 5"),
        (None, [[0], [1], [2, 256], [3], [4]], r"finger_taxels\[2\]: indices"),
        (None, [[0], [1.5], [2], [3], [4]], r"finger_taxels\[1\]: expected a flat list"),
    ],
)
def test_human_bad_input_names_the_argument(taxels, fmap, match):
    taxels = np.zeros((4, 256), np.uint8) if taxels is None else taxels
    fmap = [[0], [1], [2], [3], [4]] if fmap is None else fmap
    with pytest.raises((ValueError, TypeError), match=match):
        human_tactile_binary(taxels, fmap)


def test_relative_noise_scales_with_the_force():
    """sigma = noise_std + noise_rel * f: at f = 1 N with noise_rel 0.1 the tail at f + 0.1 is 15.9 %."""
    f = torch.ones(8192, 5)
    frac = robot_tactile_binary(f, noise_rel=0.1, threshold=1.1, seed=4, step=2).float().mean().item()
    assert abs(frac - 0.158655) <= 0.01
    zero = robot_tactile_binary(torch.zeros(8192, 5), noise_rel=0.1, threshold=0.0, seed=4, step=2)
    assert not zero.any()  # no force, no relative noise

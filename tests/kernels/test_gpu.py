"""CUDA code paths (skipped without a GPU): device outputs, CPU/GPU agreement, tactile graph capture."""

import numpy as np
import pytest
import torch
import warp as wp

from dexmani_warp.interop import init_warp, warp_stream
from dexmani_warp.manipulability import candidate_manipulability_change, contact_manipulability
from dexmani_warp.tactile import human_tactile_binary, robot_tactile_binary

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")


def test_manipulability_on_cuda_matches_cpu(ref, rng):
    B, K, D = 256, 9, 24
    p, J, J_cand, u = (torch.from_numpy(x) for x in ref.random_grasp(rng, B, D, K=K))
    act = torch.from_numpy(rng.random((B, 5)) < 0.75)
    cpu = [*contact_manipulability(p, J, act), *candidate_manipulability_change(p, J, J_cand, u, act)]
    gpu_in = [x.cuda() for x in (p, J, J_cand, u, act)]
    gpu = [
        *contact_manipulability(gpu_in[0], gpu_in[1], gpu_in[4]),
        *candidate_manipulability_change(*gpu_in),
    ]
    for g in gpu:
        assert g.device.type == "cuda"
    M_c, m_c, ma_c, v_c, ok_c = cpu
    M_g, m_g, ma_g, v_g, ok_g = (g.cpu() for g in gpu)
    for c, g in ((M_c, M_g), (m_c, m_g), (ma_c, ma_g)):
        torch.testing.assert_close(g, c, rtol=1e-4, atol=1e-4)
    assert (ok_c == ok_g).float().mean() > 0.99  # may differ only at the stationary threshold
    # v_hat = dm / (|dm| + eps) amplifies float32 rounding of m by 1/|dm|: compare it where |dm| > 1e-2 (an
    # error of 1e-5 in m then moves v_hat by at most ~1e-3).
    big = ok_c & ok_g & ((ma_c - m_c[:, None]).norm(dim=-1) > 1e-2)
    assert big.any()
    torch.testing.assert_close(v_g[big], v_c[big], rtol=1e-3, atol=2e-3)


def test_tactile_on_cuda_matches_cpu(rng):
    f = torch.from_numpy(rng.uniform(0.0, 0.02, (1024, 5)).astype(np.float32))
    assert torch.equal(robot_tactile_binary(f.cuda()).cpu(), robot_tactile_binary(f))
    noisy_gpu = robot_tactile_binary(f.cuda(), noise_std=0.1, seed=5, step=3).cpu()
    noisy_cpu = robot_tactile_binary(f, noise_std=0.1, seed=5, step=3)
    assert (noisy_gpu == noisy_cpu).float().mean() > 0.999  # same counter-based draws
    taxels = torch.from_numpy(rng.integers(0, 256, (128, 256), dtype=np.uint8))
    fmap = [list(range(i * 10, i * 10 + 6)) for i in range(5)]
    b_gpu, f_gpu, tau_gpu = human_tactile_binary(taxels.cuda(), fmap)
    b_cpu, f_cpu, tau_cpu = human_tactile_binary(taxels, fmap)
    assert torch.equal(f_gpu.cpu(), f_cpu) and torch.equal(b_gpu.cpu(), b_cpu) and tau_gpu == tau_cpu


def test_robot_tactile_is_graph_capturable():
    """Capture one noisy binarisation; bumping the device step counter between replays changes the noise."""
    init_warp()
    dev = torch.device("cuda")
    f = torch.zeros(512, 5, device=dev)
    step = torch.zeros(1, dtype=torch.int32, device=dev)
    out = torch.empty(512, 5, dtype=torch.bool, device=dev)
    kw = {"noise_std": 0.1, "threshold": 0.0, "seed": 2, "step": step, "out": out, "validate": False}
    robot_tactile_binary(f, **kw)  # load the module before capture
    stream = torch.cuda.Stream(dev)
    with torch.cuda.stream(stream), wp.ScopedStream(warp_stream(dev)):
        with wp.ScopedCapture() as cap:
            robot_tactile_binary(f, **kw)
        results = []
        for _ in range(2):
            wp.capture_launch(cap.graph)
            results.append(out.clone())
            step += 1
    stream.synchronize()
    eager = [robot_tactile_binary(f, noise_std=0.1, threshold=0.0, seed=2, step=s) for s in (0, 1)]
    assert torch.equal(results[0], eager[0]) and torch.equal(results[1], eager[1])
    assert not torch.equal(results[0], results[1])

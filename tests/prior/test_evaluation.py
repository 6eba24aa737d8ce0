import math

import torch
from script_loader import load_script

from dexmani_warp.commands import evaluate_prior as evaluate_prior_command
from dexmani_warp.prior.evaluation import energy_landscape, evaluate_prior, landscape_basis
from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.synthetic import SyntheticWindows, synthetic_batch


def test_landscape_marks_the_demonstrated_direction(tiny):
    cfg = tiny("dexmani")
    model = PriorModel(cfg).eval()
    b = synthetic_batch(cfg, 8)
    v = b["v_pos"][0]
    basis = landscape_basis(v, b["v_pos"])
    assert torch.allclose(basis @ basis.T, torch.eye(3), atol=1e-5) and torch.allclose(basis[0], v, atol=1e-6)
    z = model.encode(b["rgb"][:1], b["tactile"][:1])
    theta, phi, e = energy_landscape(model, z, b["m_t"][:1], b["d"][:1], basis, resolution=11)
    assert e.shape == (11, 21) and math.isclose(float(theta[10]), 0.0, abs_tol=1e-6)
    with torch.no_grad():
        direct = model.energy(torch.stack([v, -v])[None], z, b["m_t"][:1], b["d"][:1])[0]
    assert torch.allclose(e[5, 10], direct[0], atol=1e-5)  # centre = v+
    assert torch.allclose(e[5, 0], direct[1], atol=1e-5) and torch.allclose(e[5, -1], direct[1], atol=1e-5)


def test_evaluate_metrics(tiny):
    cfg = tiny("dexmani")
    m = evaluate_prior(PriorModel(cfg), SyntheticWindows(cfg, 40), batch_size=16)
    assert m["frames"] == 40 and 0 < m["valid_frames"] <= 40
    for k in ("rank_acc", "reversed_acc", "random_neg_acc"):
        assert 0.0 <= m[k] <= 1.0
    assert {"energy_gap", "magnitude_mae"} <= set(m)
    m_vt = evaluate_prior(PriorModel(tiny("vt")), SyntheticWindows(cfg, 16), batch_size=16)
    assert "rank_acc" not in m_vt and m_vt["frames"] == 16


def test_evaluate_cli_and_bench_smoke(tiny, tmp_path, capsys):
    import json

    from dexmani_warp.prior.frozen import export_frozen

    export_frozen(PriorModel(tiny("dexmani")), tmp_path / "frozen.pt")
    assert evaluate_prior_command.main([str(tmp_path / "frozen.pt"), "--synthetic", "32"]) == 0
    report = json.loads((tmp_path / "eval.json").read_text())
    assert report["variant"] == "dexmani" and (tmp_path / "landscape.png").stat().st_size > 1000
    assert load_script("bench/prior.py").main(["--tiny", "--json"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert json.loads(line)["encode_ms"] > 0

import json

import pytest
import torch

from dexmani_warp.prior.frozen import load_frozen_prior
from dexmani_warp.prior.synthetic import SyntheticWindows
from dexmani_warp.prior.trainer import RunSettings, Trainer, warmup_cosine


def test_schedule():
    assert warmup_cosine(0, 100, 10) == pytest.approx(0.1)
    assert warmup_cosine(9, 100, 10) == pytest.approx(1.0)
    assert warmup_cosine(55, 100, 10) == pytest.approx(0.5)
    assert warmup_cosine(100, 100, 10) == pytest.approx(0.0)


def test_train_budget_resume_and_export(tiny, tmp_path):
    cfg = tiny("dexmani", epochs=3, batch_size=32)
    train, val = SyntheticWindows(cfg, 96), SyntheticWindows(cfg, 32, seed=1)
    out = tmp_path / "run"
    t = Trainer(cfg, train, val, RunSettings(out, max_minutes=0.0, progress=False))
    assert t.fit() == "budget"  # stops after the first step
    assert (t.step, t.epoch, t.batch_in_epoch) == (1, 0, 1)
    assert (out / "ckpt.pt").exists() and (out / "frozen.pt").exists()
    with pytest.raises(FileExistsError, match="--resume"):
        Trainer(cfg, train, val, RunSettings(out, progress=False))
    with pytest.raises(ValueError, match="lr: saved"):
        Trainer(cfg.replace(lr=1.0), train, val, RunSettings(out, resume=True, progress=False))
    t2 = Trainer(cfg, train, val, RunSettings(out, resume=True, progress=False))
    assert t2.step == 1 and torch.equal(t2.model.context.m_std, t.model.context.m_std)
    assert t2.fit() == "done"
    assert (t2.epoch, t2.step) == (3, 9)  # 3 epochs x 3 steps, resumed mid-epoch
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["epoch"] == 3 and 0.0 <= metrics["rank_acc"] <= 1.0 and "magnitude_mae" in metrics
    prior = load_frozen_prior(out / "frozen.pt", expect_variant="dexmani")
    assert torch.allclose(prior.context.m_mean, t2.model.context.m_mean)
    assert (out / "tb").is_dir()


def test_pretrain_cli_synthetic(tmp_path, capsys):
    from dexmani_warp.commands import pretrain as mod

    rc = mod.main(
        [
            "--variant",
            "vt",
            "--synthetic",
            "64",
            "--out",
            str(tmp_path / "r"),
            "--epochs",
            "1",
            "--batch-size",
            "32",
            "--image-size",
            "16",
            "--no-progress",
        ]
    )
    assert rc == 0 and (tmp_path / "r" / "frozen.pt").exists()
    assert "done: epoch 1/1" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        mod.main(["--out", str(tmp_path / "x")])  # neither --data nor --synthetic

"""train/pretrain.py on recordings: a bad one stops the run by name (or is skipped and listed); run folders
are refused without --resume / --overwrite and not left behind by a run that failed."""

import pathlib
import shutil

import h5py
import numpy as np
import pytest
import torch

from dexmani_warp.cli import run_main
from dexmani_warp.human.dataset import HumanWindowDataset
from dexmani_warp.human.format import RecordingFormatError, list_recordings

torch.set_num_threads(1)
ROOT = pathlib.Path(__file__).resolve().parents[2]
SMALL = ["--epochs", "1", "--batch-size", "16", "--image-size", "16", "--no-progress", "--eval-batches", "1"]


@pytest.fixture(autouse=True)
def _single_process(monkeypatch):
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)


def _pretrain():
    from dexmani_warp.commands import pretrain

    return pretrain


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """Three small recordings, the middle one with NaN keypoints at frame 7."""
    from dexmani_warp.human.synth import SynthConfig, generate_dataset

    root = tmp_path_factory.mktemp("human")
    generate_dataset(
        SynthConfig(recordings=3, frames_min=40, frames_max=40, image_size=16), root, progress=False
    )
    bad = list_recordings(root)[1]
    with h5py.File(bad, "a") as f:
        kp = f["keypoints"][()]
        kp[7, 3] = np.nan
        f["keypoints"][...] = kp
    return root, bad


def test_dataset_checks_every_recording_or_skips_and_lists(data):
    root, bad = data
    with pytest.raises(RecordingFormatError, match=f"{bad}: field 'keypoints': frame 7: NaN"):
        HumanWindowDataset(root, image_size=16, history=2)
    with pytest.warns(UserWarning, match="1 bad recordings skipped"):
        ds = HumanWindowDataset(root, image_size=16, history=2, skip_bad=True)
    assert len(ds.files) == 2 and bad not in ds.files
    assert [p for p, _ in ds.skipped] == [bad] and "frame 7" in ds.skipped[0][1]


def test_pretrain_stops_at_a_bad_recording_by_name_or_skips_it(data, tmp_path, capsys):
    root, bad = data
    mod = _pretrain()
    out = tmp_path / "run"
    argv = ["--variant", "vt", "--data", str(root), "--out", str(out), *SMALL]
    assert run_main(mod.main, argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}: field 'keypoints': frame 7: NaN" in err
    assert not out.exists()  # failed before its first checkpoint: no folder left
    assert mod.main([*argv, "--skip-bad"]) == 0
    printed = capsys.readouterr().out
    assert "--skip-bad: 1 bad recording(s) left out:" in printed
    assert f"skipped {bad}: field 'keypoints': frame 7: NaN" in printed
    assert (out / "frozen.pt").is_file()


def test_pretrain_refuses_an_existing_run_before_loading_data(tmp_path, capsys):
    mod = _pretrain()
    out = tmp_path / "run"
    argv = ["--variant", "vt", "--synthetic", "32", "--out", str(out), *SMALL]
    assert mod.main(argv) == 0
    before = (out / "ckpt.pt").read_bytes()
    with pytest.raises(SystemExit, match="pass --resume to continue it, --overwrite to replace it"):
        mod.main(argv)
    assert (out / "ckpt.pt").read_bytes() == before
    assert mod.main([*argv, "--overwrite"]) == 0  # replaced: a fresh run
    assert "done: epoch 1/1" in capsys.readouterr().out
    assert not list(tmp_path.glob("run.replaced-*"))
    fresh = tmp_path / "fresh"
    assert mod.main([*argv[:5], str(fresh), *SMALL, "--resume"]) == 0  # --resume with no run: starts
    with pytest.raises(SystemExit, match="--data .*: no such folder"):
        mod.main(["--data", str(tmp_path / "none"), "--out", str(tmp_path / "x")])
    shutil.rmtree(out)

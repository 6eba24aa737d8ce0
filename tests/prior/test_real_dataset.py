"""The prior trains on the real HumanWindowDataset (tiny synthetic recordings) with the documented keys."""

import pytest
import torch

from dexmani_warp.prior.data import object_ids, split_objects, window_dataset
from dexmani_warp.prior.model import PriorModel
from dexmani_warp.prior.trainer import RunSettings, Trainer


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    from dexmani_warp.human.synth import SynthConfig, generate_dataset

    root = tmp_path_factory.mktemp("human")
    cfg = SynthConfig(recordings=3, frames_min=40, frames_max=40, image_size=16)
    generate_dataset(cfg, root, progress=False)
    return root


def test_split_and_train_on_recordings(tiny, recordings, tmp_path):
    ids = object_ids(recordings)
    train_ids, val_ids = split_objects(ids)
    assert len(ids) == 3 and len(val_ids) == 1 and set(train_ids) | set(val_ids) == set(ids)
    with pytest.raises(ValueError, match="not in the data"):
        split_objects(ids, [999])
    cfg = tiny("dexmani", batch_size=16, epochs=1)
    train, val = window_dataset(recordings, cfg, train_ids), window_dataset(recordings, cfg, val_ids)
    batch = next(train.batches(8, shuffle=False))
    loss, terms = PriorModel(cfg).losses(batch)
    assert torch.isfinite(loss) and {"energy", "pred", "magnitude", "rec_image"} <= set(terms)
    t = Trainer(cfg, train, val, RunSettings(tmp_path / "run", progress=False))
    assert t.fit() == "done" and t.metrics["frames"] == len(val)
    assert (tmp_path / "run" / "frozen.pt").exists()

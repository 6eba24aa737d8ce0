"""Training the prior's heads over a frozen encoder: each window's z is computed once.

``train/pretrain.py --encoder-from FROZEN`` takes the visual-tactile encoder of an earlier frozen prior, keeps
it fixed and trains the context, prediction, direction, magnitude and energy heads on new demonstrations (the
reconstruction loss has nothing left to train). The encoder is then a constant function of each window, so
its z is computed once here and an epoch costs the heads alone: on two CPU cores a step of 1024 windows of
the default preset drops from about 45 s (encoder and decoder, masked and unmasked passes) to well under a
second, after one encoding pass over the data. Use it where a full pretraining is out of reach, or to retrain
the energy on new labels while keeping z (and so the RL-side encoder) the same.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch
from tqdm import tqdm

from .frozen import file_sha256

IMAGE_KEYS = ("rgb", "tactile")  # the encoder's inputs: not needed once z is known
ENCODER_FIELDS = ("image_size", "patch", "history", "dim", "depth", "heads", "mlp_ratio")  # what z depends on


def load_encoder(model: torch.nn.Module, path: str | os.PathLike) -> dict:
    """Copy the encoder weights of the frozen prior at ``path`` into ``model.encoder`` and freeze them.

    Returns ``{"path", "sha256"}`` of the source (recorded in the run's exports). A prior whose encoder has
    another shape (``ENCODER_FIELDS`` of its config) is refused by field.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"--encoder-from {path}: no such frozen prior")
    payload = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(payload, dict) or "state_dict" not in payload or "config" not in payload:
        raise ValueError(f"--encoder-from {path}: not a frozen prior (no state_dict / config)")
    own = model.cfg.to_dict()
    for k in ENCODER_FIELDS:
        if payload["config"].get(k) != own[k]:
            got = payload["config"].get(k)
            raise ValueError(f"--encoder-from {path}: its encoder has {k}={got!r}, this config {own[k]!r}")
    enc = {
        k.removeprefix("encoder."): v for k, v in payload["state_dict"].items() if k.startswith("encoder.")
    }
    model.encoder.load_state_dict(enc, strict=True)
    model.encoder.requires_grad_(False)
    return {"path": str(path), "sha256": file_sha256(path)}


class CachedZWindows:
    """The windows of ``data`` with the encoder's z [n, dim] in place of their images.

    ``data`` has ``batches(batch_size, device, shuffle, generator)`` (``HumanWindowDataset``,
    ``SyntheticWindows``); every field but ``rgb`` and ``tactile`` is kept on the CPU, with ``z`` added, and
    served with the same interface. ``encode(rgb, tactile) -> z`` is called once per window (no grad).
    """

    def __init__(self, data, encode, batch_size: int, device, progress: bool = True):
        fields: dict[str, list[torch.Tensor]] = {}
        n = len(data)
        bar = tqdm(total=n, desc="encoding windows", unit="win", disable=not progress, dynamic_ncols=True)
        with torch.no_grad():
            for batch in data.batches(batch_size, device, shuffle=False):
                z = encode(batch["rgb"], batch["tactile"].float()).float()
                for k, v in batch.items():
                    if k not in IMAGE_KEYS:
                        fields.setdefault(k, []).append(v.cpu())
                fields.setdefault("z", []).append(z.cpu())
                bar.update(z.shape[0])
        bar.close()
        self.data = {k: torch.cat(v) for k, v in fields.items()}
        self.n = n
        if self.data["z"].shape[0] != n:
            raise ValueError(f"data: batches yielded {self.data['z'].shape[0]} windows, len() says {n}")

    def __len__(self) -> int:
        return self.n

    def gather(self, idx: torch.Tensor, device="cpu") -> dict[str, torch.Tensor]:
        """Windows ``idx`` [B] as tensors on ``device``."""
        return {k: v[idx].to(device) for k, v in self.data.items()}

    def batches(self, batch_size: int, device="cpu", shuffle: bool = True, generator=None):
        """One epoch of batches of ``batch_size`` windows (the permutation ``batches`` of the data draws)."""
        order = torch.randperm(self.n, generator=generator) if shuffle else torch.arange(self.n)
        for i in range(0, self.n, batch_size):
            yield self.gather(order[i : i + batch_size], device)

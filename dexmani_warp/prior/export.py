"""Frozen prior for RL: export the encoder, context encoder (with its m normalisation), energy and
magnitude heads plus the config to one ``.pt`` file, and load it back with one call.

File format (``torch.save`` of a dict, loaded with ``weights_only=True``)::

    {"format": "dexmani_warp.prior.frozen", "version": 1, "config": PriorConfig.to_dict(),
     "state_dict": {"encoder.*", "context.*", "energy_head.*", "magnitude.*"}, "meta": {...}}
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import torch
from torch import nn

from dexmani_warp.atomic import atomic_write_torch

from .config import PriorConfig
from .encoder import VisualTactileEncoder
from .energy import ContextEncoder, EnergyHead, ScalarHead

FORMAT = "dexmani_warp.prior.frozen"
VERSION = 1
KEPT = ("encoder.", "context.", "energy_head.", "magnitude.")
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


def default_prior_path(variant: str = "dexmani") -> Path:
    """Where ``train/pretrain.py --install-default`` puts the shipped prior of ``variant``."""
    return PRETRAINED_DIR / f"{variant}.pt"


def atomic_torch_save(obj, path: str | os.PathLike) -> None:
    """torch.save to a temp file in the same folder, then os.replace (never a half-written file)."""
    atomic_write_torch(path, obj)


class FrozenPrior(nn.Module):
    """Inference-only prior: ``encode`` once per env, ``energy`` over [B, K] candidates in one call."""

    def __init__(self, cfg: PriorConfig):
        super().__init__()
        self.config = cfg
        self.encoder = VisualTactileEncoder(cfg)
        hid = cfg.context_hidden
        self.context = ContextEncoder(cfg.dim, cfg.descriptor_dim, hid) if cfg.has_context else None
        self.energy_head = EnergyHead(hid, cfg.descriptor_dim, cfg.energy_hidden) if cfg.has_energy else None
        self.magnitude = ScalarHead(hid) if cfg.has_context and cfg.weights.magnitude > 0 else None

    @property
    def z_dim(self) -> int:
        return self.config.dim

    @property
    def descriptor_dim(self) -> int:
        return self.config.descriptor_dim

    @property
    def has_energy(self) -> bool:
        return self.energy_head is not None

    def _autocast(self, device: torch.device):
        on = self.config.amp and device.type == "cuda"
        return torch.autocast("cuda", dtype=torch.bfloat16, enabled=on)

    def compile_encoder(self, **compile_kw) -> FrozenPrior:
        """Run ``encode`` through ``torch.compile(encoder, **compile_kw)`` (fused kernels; the first call per
        input shape compiles). If compiling fails at that call, ``encode`` warns and stays eager."""
        object.__setattr__(self, "_compiled", torch.compile(self.encoder, **compile_kw))  # not a submodule
        return self

    @torch.no_grad()
    def encode(self, rgb: torch.Tensor, tactile: torch.Tensor) -> torch.Tensor:
        """rgb [B,H,3,S,S] uint8, tactile [B,H,5] (bool or {0,1}) -> z [B, z_dim] float32."""
        compiled = getattr(self, "_compiled", None)
        with self._autocast(rgb.device):
            if compiled is not None:
                self.encoder.check_inputs(rgb, tactile)  # a clear error before any compile error
                try:
                    return compiled(rgb, tactile.float()).z.float()
                except Exception as err:  # noqa: BLE001 - any compiler failure: fall back, loudly
                    object.__setattr__(self, "_compiled", None)
                    warnings.warn(
                        f"torch.compile of the frozen encoder failed ({type(err).__name__}: {err}); "
                        "encoding eagerly",
                        RuntimeWarning,
                        stacklevel=2,
                    )
            return self.encoder(rgb, tactile.float()).z.float()

    def _check_context(self, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> None:
        b = z.shape[0]
        for name, x, dim in (("z", z, self.z_dim), ("m", m, self.descriptor_dim), ("d", d, 3)):
            if tuple(x.shape) != (b, dim):
                raise ValueError(f"{name}: expected shape [{b},{dim}], got {list(x.shape)}")

    @torch.no_grad()
    def energy(self, v: torch.Tensor, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        """v [B,K,Dd] unit directions, z [B,z_dim], m [B,Dd], d [B,3] -> E [B,K] float32 (lower = better)."""
        if self.energy_head is None:
            raise RuntimeError(
                f"prior variant {self.config.variant!r} has no energy model (has_energy=False)"
            )
        self._check_context(z, m, d)
        if v.dim() != 3 or v.shape[0] != z.shape[0] or v.shape[2] != self.descriptor_dim:
            raise ValueError(f"v: expected shape [{z.shape[0]},K,{self.descriptor_dim}], got {list(v.shape)}")
        return self.energy_head(v, self.context(z, m, d))  # float32 (heads never autocast)

    @torch.no_grad()
    def magnitude_of(self, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        """Predicted alpha_hat = log(1 + |Δm|) [B]."""
        if self.magnitude is None:
            raise RuntimeError(f"prior variant {self.config.variant!r} has no magnitude head")
        self._check_context(z, m, d)
        return self.magnitude(self.context(z, m, d))


def export_frozen(model: nn.Module, path: str | os.PathLike, meta: dict | None = None) -> Path:
    """Write the frozen parts of a ``PriorModel`` (decoder and training heads dropped) atomically."""
    cfg: PriorConfig = model.cfg
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items() if k.startswith(KEPT)}
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "config": cfg.to_dict(),
        "state_dict": state,
        "meta": dict(meta or {}),
    }
    atomic_torch_save(payload, path)
    return Path(path)


def _mismatch(path, field: str, want, got) -> ValueError:
    return ValueError(
        f"{path}: prior was trained with {field}={got!r} but the caller expects {field}={want!r}"
    )


def load_frozen_prior(
    path: str | os.PathLike,
    expect_variant: str | None = None,
    expect_image_size: int | None = None,
    device: str | torch.device = "cpu",
    *,
    expect_history: int | None = None,
    expect_descriptor_dim: int | None = None,
) -> FrozenPrior:
    """Load a frozen prior (eval mode, no grad); raise a clear error on any ``expect_*`` mismatch."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no frozen prior there (run train/pretrain.py, see docs/prior.md)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - pickle / zip / EOF errors of a damaged file all mean the same
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise ValueError(f"{path}: not a readable frozen prior (truncated or corrupted: {first})") from e
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(
            f"{path}: not a frozen prior (format field {payload.get('format')!r}, want {FORMAT!r})"
        )
    if payload.get("version") != VERSION:
        raise ValueError(
            f"{path}: frozen prior version {payload.get('version')!r}, this code reads {VERSION}"
        )
    cfg = PriorConfig.from_dict(payload["config"])
    for field, want, got in (
        ("variant", expect_variant, cfg.variant),
        ("image_size", expect_image_size, cfg.image_size),
        ("history", expect_history, cfg.history),
        ("descriptor_dim", expect_descriptor_dim, cfg.descriptor_dim),
    ):
        if want is not None and want != got:
            raise _mismatch(path, field, want, got)
    prior = FrozenPrior(cfg)
    prior.load_state_dict(payload["state_dict"], strict=True)
    prior.requires_grad_(False)
    return prior.to(device).eval()

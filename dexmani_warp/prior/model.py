"""The pretraining model: encoder F_eta + MAE decoder + context heads (prediction, direction, magnitude,
energy), with the variant-specific loss of one batch.

Batch keys are those of ``HumanWindowDataset.batches`` (docs/architecture.md). Variants differ only in which
descriptor the context and targets use (manipulability ``m_t``/``v_pos``/``alpha``/``m_future`` or human
action ``action``/``a_dir``/``a_alpha``/``action_future``) and in the loss weights of the config.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .config import PriorConfig
from .decoder import MaskedDecoder
from .encoder import VisualTactileEncoder, normalize_rgb, patchify
from .energy import ContextEncoder, EnergyHead, ScalarHead, mlp
from .losses import direction_loss, info_nce, magnitude_loss, prediction_loss, reconstruction_loss
from .negatives import sample_negatives


@dataclass
class Targets:
    """Variant-resolved supervision: m [B,Dd] context descriptor, v_pos [B,Dd], alpha [B], valid [B] bool
    (counts in the directional terms), future [B,horizon,Dd]."""

    m: torch.Tensor
    v_pos: torch.Tensor
    alpha: torch.Tensor
    valid: torch.Tensor
    future: torch.Tensor


def select_targets(cfg: PriorConfig, batch: dict[str, torch.Tensor]) -> Targets:
    """Pick the manipulability or human-action fields of a dataset batch for ``cfg.variant``."""
    try:
        if cfg.uses_action:
            return Targets(
                batch["action"],
                batch["a_dir"],
                batch["a_alpha"],
                ~batch["a_stationary"].bool(),
                batch["action_future"],
            )
        invalid = batch["stationary"].bool() | batch["degenerate"].bool()
        if cfg.fixed_contacts_only:
            invalid = invalid | ~batch["fixed_contacts"].bool()
        return Targets(batch["m_t"], batch["v_pos"], batch["alpha"], ~invalid, batch["m_future"])
    except KeyError as e:
        raise KeyError(f"batch: missing key {e} needed by variant {cfg.variant!r}") from None


class PriorModel(nn.Module):
    """Full pretraining model; ``export.export_frozen`` keeps encoder + context + magnitude + energy."""

    def __init__(self, cfg: PriorConfig):
        super().__init__()
        self.cfg = cfg
        w, dd, hid = cfg.weights, cfg.descriptor_dim, cfg.context_hidden
        self.encoder = VisualTactileEncoder(cfg)
        self.decoder = MaskedDecoder(cfg)
        self.context = ContextEncoder(cfg.dim, dd, hid) if cfg.has_context else None
        self.predictor = mlp([hid, hid, cfg.horizon * dd]) if cfg.has_context and w.pred > 0 else None
        self.direction = mlp([hid, hid, dd]) if cfg.has_context and w.direction > 0 else None
        self.magnitude = ScalarHead(hid) if cfg.has_context and w.magnitude > 0 else None
        self.energy_head = EnergyHead(hid, dd, cfg.energy_hidden) if cfg.has_energy else None

    # ------------------------------------------------------------------ inference pieces
    @property
    def config(self) -> PriorConfig:
        return self.cfg

    def encode(self, rgb: torch.Tensor, tactile: torch.Tensor) -> torch.Tensor:
        """rgb [B,H,3,S,S] uint8, tactile [B,H,5] -> z [B, dim] (unmasked)."""
        return self.encoder(rgb, tactile).z

    def energy(self, v: torch.Tensor, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        """v [B,K,Dd] unit, z [B,dim], m [B,Dd], d [B,3] -> E [B,K]."""
        if self.energy_head is None:
            raise RuntimeError(f"variant {self.cfg.variant!r} has no energy model")
        return self.energy_head(v, self.context(z, m, d))

    def magnitude_of(self, z: torch.Tensor, m: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        """alpha_hat [B] = predicted log(1 + |Δm|)."""
        if self.magnitude is None:
            raise RuntimeError(f"variant {self.cfg.variant!r} has no magnitude head")
        return self.magnitude(self.context(z, m, d))

    # ------------------------------------------------------------------ training
    def losses(
        self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Total weighted loss (scalar) and its detached terms / batch metrics for logging.

        A batch with ``z`` (a frozen encoder's output) skips the encoder and the reconstruction terms."""
        cfg, w = self.cfg, self.cfg.weights
        z_given = batch.get("z")  # a frozen encoder's z [B, dim] (cached_z.py): only the heads train
        if z_given is None:
            rgb, tactile = batch["rgb"], batch["tactile"].float()
            enc = self.encoder(rgb, tactile, mask=True, generator=generator)
            img_pred, tac_pred = self.decoder(enc)
            l_img = reconstruction_loss(img_pred, patchify(normalize_rgb(rgb), cfg.patch), enc.masked_v)
            l_tac = reconstruction_loss(tac_pred, tactile.flatten(1), enc.masked_c)
            total = w.rec * (w.image * l_img + w.tactile * l_tac)
            terms = {"rec_image": l_img, "rec_tactile": l_tac}
        else:
            total, terms = z_given.new_zeros(()), {}
        if self.context is not None:
            tg = select_targets(cfg, batch)
            if z_given is not None:
                z = z_given
            else:  # RL encodes unmasked inputs, so by default the heads train on an unmasked pass too
                z = self.encoder(rgb, tactile).z if cfg.heads_on_unmasked else enc.z
            h = self.context(z, tg.m, batch["d"])
            valid = tg.valid.float()
            terms["valid_frac"] = valid.mean()
            if self.predictor is not None:
                pred = self.predictor(h).reshape(-1, cfg.horizon, cfg.descriptor_dim)
                terms["pred"] = prediction_loss(pred, self.context.normalize(tg.future))
                total = total + w.pred * terms["pred"]
            if self.direction is not None:
                terms["direction"] = direction_loss(self.direction(h), tg.v_pos, valid)
                total = total + w.direction * terms["direction"]
            if self.magnitude is not None:
                terms["magnitude"] = magnitude_loss(self.magnitude(h), tg.alpha)
                total = total + w.magnitude * terms["magnitude"]
            if self.energy_head is not None:
                v_neg = sample_negatives(tg.v_pos.float(), cfg.negatives, valid=tg.valid, generator=generator)
                e = self.energy_head(torch.cat([tg.v_pos.float()[:, None], v_neg], 1), h)
                terms["energy"] = info_nce(e, cfg.tau, valid)
                total = total + w.energy * terms["energy"]
                terms["rank_acc"] = (
                    (e[:, 1:].min(1).values > e[:, 0]).float() * valid
                ).sum() / valid.sum().clamp_min(1)
        terms["total"] = total
        return total, {k: v.detach() for k, v in terms.items()}

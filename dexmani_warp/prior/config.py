"""Typed configuration of the visual-tactile encoder and energy prior, with variants and presets.

Values follow the DexMani supplement (Tables "visual-tactile pretraining", "VTM", "energy pretraining").
Two presets: ``paper`` (224², patch 16, dim 384, 400 epochs, batch 1024) and ``default`` (64², patch 16,
dim 192, sized to pretrain in ~15 min on one H100 and to encode 8192 envs in a few ms during RL).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

VARIANTS = ("dexmani", "vt", "vtm", "vta", "vta-e")
PRESETS = ("default", "paper")
MANIP_DIM = 6  # Mandel vech of log M_omega
ACTION_DIM = 20  # human joint angles (architecture.md, "Human data")


@dataclass(frozen=True)
class NegativeMix:
    """How the K structured negatives are composed (counts sum to K)."""

    reversed: int = 1  # -v+
    random: int = 3  # uniform on the unit sphere
    mismatched: int = 2  # v+ of another (valid) sample in the batch
    frame: int = 2  # v+ expressed in a wrong coordinate frame (rotated wrist frame / permuted fingers)

    @property
    def total(self) -> int:
        return self.reversed + self.random + self.mismatched + self.frame


@dataclass(frozen=True)
class LossWeights:
    """Weights of L_pre = rec + pred + direction + magnitude + energy (supplement tables)."""

    rec: float = 1.0  # lambda_rec
    image: float = 1.0  # lambda_v inside L_rec
    tactile: float = 10.0  # lambda_c inside L_rec
    pred: float = 1.0  # future-descriptor prediction (manipulability / action loss weight)
    direction: float = 0.0  # cosine regression of v+ (VTM / VTA: 0.2)
    magnitude: float = 0.1  # L1 on alpha (lambda_alpha; VTM: 0.1)
    energy: float = 0.1  # InfoNCE (lambda_E; VTM / VTA: 0)


@dataclass(frozen=True)
class PriorConfig:
    """Everything that defines a prior; stored in checkpoints and frozen exports."""

    variant: str = "dexmani"
    # --- inputs
    # S, pixels (square RGB frames): the robot camera's size; with patch 16 that is 168 tokens for 8 frames
    # (1608 at the paper's 224), so encoding 8192 envs stays within tens of ms (docs/prior.md)
    image_size: int = 64
    patch: int = 16  # P, pixels (the paper preset's too)
    history: int = 8  # H frames, oldest first (docs/architecture.md, "Numerical defaults")
    delta: int = 4  # Delta frames for v+ = (m_{t+Delta} - m_t)/|.| (docs/architecture.md)
    horizon: int = 4  # future descriptors predicted by L_pred
    stride: int = 4  # frames between predicted future descriptors
    # --- encoder F_eta
    # fusion / encoder embedding dim d = d_en; 192 x 3 layers is sized for a pretraining of ~15 minutes on one
    # GPU (the paper preset: 384 x 6)
    dim: int = 192
    depth: int = 3
    heads: int = 4  # even: torch's fused inference path skips odd head counts
    mlp_ratio: float = 4.0
    dropout: float = 0.0
    # --- MAE decoder (discarded after pretraining)
    decoder_dim: int = 96  # a light decoder: it only has to reconstruct, and is dropped from the export
    decoder_depth: int = 2
    decoder_heads: int = 4
    mask_image: float = 0.75  # gamma_v
    mask_tactile: float = 0.5  # gamma_c
    heads_on_unmasked: bool = True  # context heads see z of a second, unmasked pass (as RL does)
    # --- energy / heads
    context_hidden: int = 256
    energy_hidden: int = 256
    num_negatives: int = 8  # K (docs/architecture.md, "Numerical defaults")
    negatives: NegativeMix = field(default_factory=NegativeMix)
    tau: float = 0.1  # InfoNCE temperature (docs/architecture.md, "Numerical defaults")
    # manipulability variants: the directional terms (energy, direction, magnitude) use only windows whose
    # contact set stays fixed over (t, t + delta]: a robot candidate keeps the current contact set (paper
    # Eq. 9), so a change across a contact switch (|dm| ~ 8 against ~0.3 without) is not one it can make
    fixed_contacts_only: bool = True
    weights: LossWeights = field(default_factory=LossWeights)
    # --- optimisation
    epochs: int = 100  # paper: 400 (the default preset is also capped by --max-minutes)
    batch_size: int = 1024  # the global batch (split over torchrun ranks); the paper preset's too
    lr: float = 1.5e-4  # the paper preset's too
    weight_decay: float = 0.05
    warmup_epochs: float = 3.0
    grad_clip: float = 1.0
    amp: bool = True  # bf16 autocast, applied on CUDA only
    seed: int = 0

    def __post_init__(self) -> None:
        def bad(name: str, msg: str) -> None:
            raise ValueError(f"PriorConfig.{name}={getattr(self, name)!r}: {msg}")

        if self.variant not in VARIANTS:
            bad("variant", f"must be one of {VARIANTS}")
        if self.image_size <= 0 or self.image_size % self.patch:
            bad("image_size", f"must be a positive multiple of patch={self.patch}")
        for name in ("history", "dim", "depth", "heads", "decoder_dim", "decoder_depth", "horizon"):
            if getattr(self, name) <= 0:
                bad(name, "must be positive")
        if self.dim % self.heads:
            bad("dim", f"must be divisible by heads={self.heads}")
        if self.decoder_dim % self.decoder_heads:
            bad("decoder_dim", f"must be divisible by decoder_heads={self.decoder_heads}")
        for name in ("mask_image", "mask_tactile"):
            if not 0.0 <= getattr(self, name) < 1.0:
                bad(name, "must be in [0, 1)")
        if self.negatives.total != self.num_negatives:
            bad("num_negatives", f"must equal the negative mix total {self.negatives.total}")
        if self.tau <= 0:
            bad("tau", "must be > 0")

    # --- derived facts used by the model, the trainer and the RL side
    @property
    def uses_action(self) -> bool:
        """VTA and VTA-E replace manipulability by human joint angles."""
        return self.variant in ("vta", "vta-e")

    @property
    def descriptor_dim(self) -> int:
        """Dimension of m (context) and v (candidate directions): 6 or 20."""
        return ACTION_DIM if self.uses_action else MANIP_DIM

    @property
    def has_energy(self) -> bool:
        return self.variant in ("dexmani", "vta-e")

    @property
    def has_context(self) -> bool:
        """vt learns only the encoder (reconstruction); the others also learn context heads."""
        return self.variant != "vt"

    @property
    def num_patches(self) -> int:
        return (self.image_size // self.patch) ** 2

    @property
    def num_tokens(self) -> int:
        return self.history * (self.num_patches + 5)

    def replace(self, **changes) -> PriorConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict) -> PriorConfig:
        d = dict(d)
        known = {f.name for f in dataclasses.fields(PriorConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"PriorConfig: unknown field(s) {unknown}")
        if isinstance(d.get("negatives"), dict):
            d["negatives"] = NegativeMix(**d["negatives"])
        if isinstance(d.get("weights"), dict):
            d["weights"] = LossWeights(**d["weights"])
        return PriorConfig(**d)


def variant_weights(variant: str) -> LossWeights:
    """Loss weights per variant (supplement): vt rec only; vtm/vta + pred 1.0, dir 0.2, mag 0.1, energy 0."""
    if variant == "vt":
        return LossWeights(pred=0.0, direction=0.0, magnitude=0.0, energy=0.0)
    if variant in ("vtm", "vta"):
        return LossWeights(pred=1.0, direction=0.2, magnitude=0.1, energy=0.0)
    if variant in ("dexmani", "vta-e"):
        return LossWeights(pred=1.0, direction=0.0, magnitude=0.1, energy=0.1)
    raise ValueError(f"variant={variant!r}: must be one of {VARIANTS}")


# The field defaults above *are* the default preset; the paper preset overrides the sizes.
PAPER_PRESET = dict(
    image_size=224, patch=16, dim=384, heads=6, depth=6, decoder_dim=192, decoder_heads=6, decoder_depth=2,
    context_hidden=512, energy_hidden=512, epochs=400, batch_size=1024, warmup_epochs=5.0,
    heads_on_unmasked=False,  # a second, unmasked 1608-token pass at batch 1024 does not fit 80 GB
)  # fmt: skip


def make_config(preset: str = "default", variant: str = "dexmani", **overrides) -> PriorConfig:
    """Build a config from a preset and a variant; ``overrides`` replace any field (e.g. ``epochs=2``)."""
    if preset not in PRESETS:
        raise ValueError(f"preset={preset!r}: must be one of {PRESETS}")
    base = dict(PAPER_PRESET) if preset == "paper" else {}
    base.update(variant=variant, weights=variant_weights(variant))
    base.update(overrides)
    return PriorConfig(**base)

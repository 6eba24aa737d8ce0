"""dexmani_warp.prior: visual-tactile encoder, manipulability-evolution energy prior, variants, frozen export.

RL side::

    prior = load_frozen_prior(path, expect_variant="dexmani", expect_image_size=64, device="cuda")
    z = prior.encode(rgb, tactile)          # [B,H,3,S,S] uint8, [B,H,5] -> [B, prior.z_dim]
    E = prior.energy(v, z, m, d)            # [B,K,Dd], [B,z_dim], [B,Dd], [B,3] -> [B,K]
"""

from .config import VARIANTS, LossWeights, NegativeMix, PriorConfig, make_config
from .frozen import FrozenPrior, default_prior_path, export_frozen, load_frozen_prior
from .model import PriorModel

__all__ = [
    "VARIANTS",
    "FrozenPrior",
    "LossWeights",
    "NegativeMix",
    "PriorConfig",
    "PriorModel",
    "default_prior_path",
    "export_frozen",
    "load_frozen_prior",
    "make_config",
]

"""dexmani_warp: DexMani on NVIDIA Warp and Newton.

Human-derived manipulability guidance for dexterous rotation: Warp kernels for contact-conditioned
rotational manipulability, Newton task environments, a visual-tactile energy prior and residual PPO.
"""

__version__ = "0.1.0"

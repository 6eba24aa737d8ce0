"""Process facts of a ``torchrun`` launch, shared by prior pretraining and RL training.

:class:`DistInfo` reads ``RANK`` / ``LOCAL_RANK`` / ``WORLD_SIZE`` (world size 1 when launched plainly) and
picks the device of this process. It lives below both users (``prior.distributed``, ``rl.runner``) so that
neither imports the other.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class DistInfo:
    """Process-group facts read from the ``torchrun`` environment (world_size 1 when launched plainly)."""

    rank: int = 0
    local_rank: int = 0
    world_size: int = 1

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @staticmethod
    def from_env() -> DistInfo:
        return DistInfo(
            rank=int(os.getenv("RANK", "0")),
            local_rank=int(os.getenv("LOCAL_RANK", "0")),
            world_size=int(os.getenv("WORLD_SIZE", "1")),
        )

    def device(self, requested: str | None = None) -> str:
        """The device this process trains on: ``cuda:LOCAL_RANK`` when CUDA is there, else CPU."""
        if requested in (None, "auto"):
            requested = "cuda" if torch.cuda.is_available() else "cpu"
        if requested.startswith("cuda") and self.is_distributed:
            return f"cuda:{self.local_rank}"
        return requested

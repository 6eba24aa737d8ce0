"""Juqiao 256-slot right-glove layout and the per-recording fingertip contact rule (paper supplement §1).

Layout facts (the glove's JQGY-YL-11/-31 V1.1 specification): 16x16 = 256 slots, 162 active. Each digit
has 12 pressure taxels in 4 rows x 3 columns, row 0 at the fingertip; the palm has 72; each digit one bend
sensor. The fingertip region S_i used for contact is rows 0-1 (6 taxels). Slots here are 0-based (spec id -
1). Contact: f_i,t = sum of S_i, tau_r = 0.15 * P95 over all (i, t) of the recording, c_i,t = f_i,t > tau_r;
the computation is ``dexmani_warp.tactile.human_tactile_binary`` (shared with the rest of the project).
"""

from __future__ import annotations

import numpy as np

from .kinematics import FINGERS

_RIGHT_1BASED = {
    "thumb": [240, 239, 238, 256, 255, 254, 16, 15, 14, 32, 31, 30],
    "index": [237, 236, 235, 253, 252, 251, 13, 12, 11, 29, 28, 27],
    "middle": [234, 233, 232, 250, 249, 248, 10, 9, 8, 26, 25, 24],
    "ring": [231, 230, 229, 247, 246, 245, 7, 6, 5, 23, 22, 21],
    "little": [228, 227, 226, 244, 243, 242, 4, 3, 2, 20, 19, 18],
}
_RIGHT_BEND_1BASED = {"thumb": 47, "index": 44, "middle": 41, "ring": 38, "little": 35}
_RIGHT_PALM_1BASED = (
    list(range(61, 49, -1)) + list(range(80, 65, -1)) + list(range(96, 81, -1))
    + list(range(112, 97, -1)) + list(range(128, 113, -1))
)  # fmt: skip

#: per digit, [4,3] 0-based slots (row 0 = fingertip, columns thumb-side -> little-side)
FINGER_GRID = np.array([_RIGHT_1BASED[f] for f in FINGERS], dtype=np.int64).reshape(5, 4, 3) - 1
#: the fingertip regions S_i (rows 0-1), 5 lists of 6 slots
FINGERTIP_TAXELS: tuple[tuple[int, ...], ...] = tuple(
    tuple(int(s) for s in g[:2].ravel()) for g in FINGER_GRID
)
BEND_TAXELS = np.array([_RIGHT_BEND_1BASED[f] for f in FINGERS], dtype=np.int64) - 1
PALM_TAXELS = np.array(_RIGHT_PALM_1BASED, dtype=np.int64) - 1
ACTIVE_TAXELS = np.sort(np.concatenate([FINGER_GRID.ravel(), BEND_TAXELS, PALM_TAXELS]))
FULL_SCALE_N = 350.0  # uint8 255 ~ 350 N (spec)

DEFAULT_RATIO = 0.15
DEFAULT_PERCENTILE = 95.0


def fingertip_contacts(
    taxels: np.ndarray,
    *,
    finger_taxels=FINGERTIP_TAXELS,
    ratio: float = DEFAULT_RATIO,
    percentile: float = DEFAULT_PERCENTILE,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Binary fingertip contacts of one recording.

    taxels [T,256] uint8 -> (contact [T,5] bool, force [T,5] float32 summed region response, tau_r float).
    """
    from dexmani_warp.tactile import human_tactile_binary

    tx = np.asarray(taxels)
    if tx.ndim != 2 or tx.shape[1] != 256 or tx.dtype != np.uint8:
        raise ValueError(f"taxels: expected uint8 [T,256], got {tx.dtype} {list(tx.shape)}")
    binary, force, tau = human_tactile_binary(
        tx, [list(s) for s in finger_taxels], ratio=ratio, percentile=percentile
    )
    to_np = (lambda a: a.detach().cpu().numpy()) if hasattr(binary, "detach") else np.asarray
    return to_np(binary).astype(bool), to_np(force).astype(np.float32), float(tau)


def taxel_image(frame: np.ndarray) -> np.ndarray:
    """One taxel frame [256] -> the spec's 16x16 grid (row-major slots) for plotting."""
    return np.asarray(frame).reshape(16, 16)

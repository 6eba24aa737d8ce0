"""Per-frame labels of a recording and their on-disk cache (``<recording>.labels.npz`` next to the file).

Per frame t: binary fingertip contacts c_t [5] (tactile rule), joint angles q_t [20] (the human "action"),
fingertip positions [5,3] and Jacobians [5,3,20] in the wrist frame, m_t = vech(log M_w) [6] from the shared
kernel ``dexmani_warp.manipulability.contact_manipulability``, and the degenerate flag (fewer than two
contacts). Window quantities (v_pos, alpha, stationary) are built from these in
:mod:`dexmani_warp.human.dataset`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from dexmani_warp.atomic import atomic_path

from . import kinematics as K
from .format import FORMAT_VERSION, RecordingFile
from .glove import fingertip_contacts

LABELS_VERSION = 1


@dataclass(frozen=True)
class LabelConfig:
    """Label settings (the defaults of docs/architecture.md, "Numerical defaults")."""

    eps_m: float = 1e-3
    lambda_g: float = 1e-4
    ratio: float = 0.15  # tau_r = ratio * P_percentile
    percentile: float = 95.0
    chunk: int = 8192  # frames per manipulability launch

    def key(self) -> str:
        d = asdict(self)
        d.pop("chunk")
        d.update(labels_version=LABELS_VERSION, format_version=FORMAT_VERSION)
        return json.dumps(d, sort_keys=True)


def frame_labels(keypoints: np.ndarray, taxels: np.ndarray, cfg: LabelConfig = LabelConfig()) -> dict:
    """Labels of one recording from world keypoints [T,21,3] m and taxels [T,256] uint8.

    Returns numpy arrays: contact [T,5] bool, force [T,5] float32, tau float, q [T,20] float32 rad,
    tips [T,5,3] float32 m, m [T,6] float32, degenerate [T] bool.
    """
    contact, force, tau = fingertip_contacts(taxels, ratio=cfg.ratio, percentile=cfg.percentile)
    m, tips, q = manipulability_from_keypoints(keypoints, contact, cfg)
    return {
        "contact": contact,
        "force": force,
        "tau": np.float64(tau),
        "q": q.astype(np.float32),
        "tips": tips.astype(np.float32),
        "m": m,
        "degenerate": contact.sum(1) < 2,
    }


def manipulability_from_keypoints(
    keypoints: np.ndarray, contact: np.ndarray, cfg: LabelConfig = LabelConfig()
):
    """m [T,6] float32 (shared kernel), tips [T,5,3], q [T,20] (wrist frame) of keypoints [T,21,3]."""
    from dexmani_warp.manipulability import contact_manipulability

    kw = K.to_wrist(keypoints)
    q = K.joint_angles(kw)
    tips, J = K.fingertip_jacobians(kw, q)
    T = kw.shape[0]
    m = np.zeros((T, 6), np.float32)
    for s in range(0, T, cfg.chunk):
        e = min(T, s + cfg.chunk)
        _, m_c = contact_manipulability(
            torch.from_numpy(tips[s:e].astype(np.float32)),
            torch.from_numpy(J[s:e].astype(np.float32)),
            torch.from_numpy(np.ascontiguousarray(contact[s:e])),
            eps_m=cfg.eps_m,
            lambda_g=cfg.lambda_g,
        )
        m[s:e] = m_c.cpu().numpy()
    return m, tips, q


def cache_path(recording) -> Path:
    p = Path(recording)
    return p.with_name(p.stem + ".labels.npz")


def _source_key(path: Path, cfg: LabelConfig) -> str:
    st = path.stat()
    return hashlib.sha1(f"{cfg.key()}|{st.st_size}|{st.st_mtime_ns}".encode()).hexdigest()


def load_labels(recording, cfg: LabelConfig = LabelConfig(), *, refresh: bool = False) -> dict:
    """Labels of the recording file, from the cache when it matches (config, version, file size and mtime),
    else computed and cached atomically."""
    path = Path(recording)
    cp = cache_path(path)
    key = _source_key(path, cfg)
    if cp.exists() and not refresh:
        try:
            with np.load(cp) as z:
                if str(z["key"]) == key:
                    return {k: z[k] for k in z.files if k != "key"}
        except (OSError, ValueError, KeyError):
            pass  # unreadable or stale cache: recompute
    with RecordingFile(path) as rf:
        lab = frame_labels(rf.keypoints[()], rf.taxels[()], cfg)
    with atomic_path(cp) as tmp, open(tmp, "wb") as f:
        np.savez(f, key=np.array(key), **lab)
    return lab


def direction(x_now: np.ndarray, x_next: np.ndarray, *, eps: float = 1e-8, stationary: float = 1e-4):
    """Normalised change of a descriptor: (dir [N,D] = dx/(|dx|+eps), alpha [N] = log(1+|dx|),
    stationary [N] = |dx| < stationary)."""
    dx = x_next - x_now
    n = np.linalg.norm(dx, axis=-1)
    return dx / (n[..., None] + eps), np.log1p(n), n < stationary

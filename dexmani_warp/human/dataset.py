"""Windows of human demonstrations for pretraining: :class:`HumanWindowDataset` (keys: docs/architecture.md).

All recordings are loaded once into flat tensors (RGB camera 0 as [F,3,S,S] uint8, labels from the cache);
a batch is a handful of index gathers, done on the target device after one copy, so batch 1024 costs
well under a millisecond of indexing on a GPU. Windows are anchored at every frame t with a full history
(t >= H-1) and a full future (t + max(delta, stride*horizon) < T).

Each recording is checked before use (``RecordingFile.check``: shapes, dtypes, NaN / Inf, ranges), and so
are its cached labels (shapes, finiteness). A bad recording raises RecordingFormatError naming file, field
and frame; with ``skip_bad=True`` it is left out and listed in ``dataset.skipped``.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from dexmani_warp.cli import add_device, run_main

from .format import RecordingFile, RecordingFormatError, list_recordings
from .labels import LabelConfig, load_labels

LABEL_FIELDS = {"contact": 5, "m": 6, "q": 20, "degenerate": None}  # label -> width (None: [T])


def check_labels(path, lab: dict, T: int) -> None:
    """Shapes and finiteness of a recording's labels (from the cache or just computed)."""
    for k, width in LABEL_FIELDS.items():
        if k not in lab:
            raise RecordingFormatError(f"{path}: labels: field {k!r} missing")
        x = np.asarray(lab[k])
        want = (T,) if width is None else (T, width)
        if x.shape != want:
            raise RecordingFormatError(
                f"{path}: labels: field {k!r}: expected shape {list(want)}, got {list(x.shape)}"
            )
        if x.dtype.kind == "f" and not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x.reshape(T, -1)).all(1))
            raise RecordingFormatError(f"{path}: labels: field {k!r}: frame {bad[0]}: NaN or Inf")


class HumanWindowDataset(torch.utils.data.Dataset):
    """Windows over every recording (``*.h5``) under ``root``.

    Args:
        root: folder of recordings (label caches are written next to them).
        image_size: S of the served RGB [B,H,3,S,S]; stored frames of another size are resized once at load.
        history: H frames of RGB/tactile history (oldest first).
        delta: frames between m_t and m_{t+delta} for v_pos / alpha.
        horizon, stride: m_future / action_future at t + stride * (1..horizon).
        objects: keep only these object ids or names (None = all).
        stationary: |dm| below this marks the window stationary (also for the action analogue).
        eps: v = dm / (|dm| + eps).
        skip_bad: leave out recordings that fail their checks (listed in ``skipped``) instead of raising.
    """

    def __init__(
        self,
        root,
        *,
        image_size: int,
        history: int = 8,
        delta: int = 4,
        horizon: int = 4,
        stride: int = 4,
        objects: Sequence[int | str] | None = None,
        label_config: LabelConfig = LabelConfig(),
        stationary: float = 1e-4,
        eps: float = 1e-8,
        progress: bool = False,
        skip_bad: bool = False,
    ):
        for name, v in (
            ("image_size", image_size),
            ("history", history),
            ("delta", delta),
            ("stride", stride),
        ):
            if int(v) < 1:
                raise ValueError(f"{name}: must be >= 1, got {v}")
        if horizon < 0:
            raise ValueError(f"horizon: must be >= 0, got {horizon}")
        self.root, self.image_size, self.history = Path(root), int(image_size), int(history)
        self.delta, self.horizon, self.stride = int(delta), int(horizon), int(stride)
        self.stationary, self.eps = float(stationary), float(eps)
        self.files: list[Path] = []
        self.skipped: list[tuple[Path, str]] = []  # (recording, why) left out by skip_bad
        want = None if objects is None else {str(o) for o in objects}
        rgb, tac, m, q, deg, obj, rec, tt, anchors, axes = [], [], [], [], [], [], [], [], [], []
        offset, missing_rgb = 0, []
        future = max(self.delta, self.stride * self.horizon)
        for path in tqdm(list_recordings(root), desc="recordings", disable=not progress):
            try:
                item = self._load_one(path, want, future, label_config, missing_rgb)
            except RecordingFormatError as e:
                if not skip_bad:
                    raise
                self.skipped.append((path, str(e)))
                continue
            if item is None:
                continue
            frames, lab, obj_id, axis = item
            T = frames.shape[0]
            rgb.append(frames)
            axes.append(np.broadcast_to(axis.astype(np.float32), (T, 3)))
            tac.append(lab["contact"].astype(np.float32))
            m.append(lab["m"].astype(np.float32))
            q.append(lab["q"].astype(np.float32))
            deg.append(lab["degenerate"])
            r = len(self.files)
            self.files.append(path)
            obj.append(np.full(T, obj_id))
            rec.append(np.full(T, r))
            tt.append(np.arange(T))
            anchors.append(offset + np.arange(self.history - 1, T - future))
            offset += T
        if self.skipped:
            warnings.warn(
                f"{len(self.skipped)} bad recordings skipped (e.g. {self.skipped[0][1]})", stacklevel=2
            )
        if not self.files:
            raise ValueError(f"{root}: no recording matches objects={objects} with enough frames")
        if missing_rgb:
            warnings.warn(
                f"{len(missing_rgb)} recordings have no RGB (e.g. {missing_rgb[0]}); zeros", stacklevel=2
            )
        cat = lambda xs: torch.from_numpy(np.concatenate(xs))  # noqa: E731
        self._store = {
            "rgb": torch.cat(rgb),
            "tactile": cat(tac),
            "m": cat(m),
            "q": cat(q),
            "degenerate": cat(deg),
            "axis": cat(axes),
            "object_id": cat(obj).long(),
            "recording": cat(rec).long(),
            "t": cat(tt).long(),
        }
        self.anchors = cat(anchors).long()
        self._device_store: dict[str, dict] = {}

    def _load_one(self, path: Path, want, future: int, label_config: LabelConfig, missing_rgb: list):
        """(rgb [T,3,S,S] uint8, labels, object id, turn axis d [3]) of one checked recording, or None when
        it is not used."""
        with RecordingFile(path) as rf:
            if want is not None and str(rf.object_id) not in want and rf.object_name not in want:
                return None
            T = rf.num_frames
            if T < self.history + future:
                warnings.warn(
                    f"{path}: {T} frames < history + future ({self.history + future}); skipped", stacklevel=3
                )
                return None
            rf.check()  # NaN / Inf and ranges of keypoints and poses, before labels are made from them
            frames = self._load_rgb(rf, missing_rgb)
            obj_id, axis = rf.object_id, np.asarray(rf.axis, np.float64)
        lab = load_labels(path, label_config)
        check_labels(path, lab, T)
        return frames, lab, obj_id, axis

    def _load_rgb(self, rf: RecordingFile, missing: list) -> torch.Tensor:
        S = self.image_size
        if not rf.cameras:
            missing.append(rf.path)
            return torch.zeros(rf.num_frames, 3, S, S, dtype=torch.uint8)
        x = torch.from_numpy(rf.rgb(rf.cameras[0])[()]).permute(0, 3, 1, 2).contiguous()
        if x.shape[-1] != S or x.shape[-2] != S:
            parts = []
            for c in x.split(512):
                y = F.interpolate(
                    c.float(), size=(S, S), mode="bilinear", antialias=True, align_corners=False
                )
                parts.append(y.round().clamp(0, 255).to(torch.uint8))
            x = torch.cat(parts)
        return x

    @property
    def num_frames(self) -> int:
        return int(self._store["m"].shape[0])

    def __len__(self) -> int:
        return int(self.anchors.shape[0])

    def _on(self, device) -> dict:
        key = str(torch.device(device))
        if key not in self._device_store:
            self._device_store[key] = {k: v.to(device) for k, v in self._store.items()}
            self._device_store[key]["anchors"] = self.anchors.to(device)
        return self._device_store[key]

    def gather(self, idx: torch.Tensor, device="cpu") -> dict[str, torch.Tensor]:
        """Batch of windows ``idx`` [B] (positions in 0..len-1) as tensors on ``device``."""
        s = self._on(device)
        a = s["anchors"][idx.to(device)]
        hist = a[:, None] + torch.arange(-self.history + 1, 1, device=a.device)
        fut = a[:, None] + self.stride * torch.arange(1, self.horizon + 1, device=a.device)
        m_t, m_n = s["m"][a], s["m"][a + self.delta]
        q_t, q_n = s["q"][a], s["q"][a + self.delta]
        dm, dq = m_n - m_t, q_n - q_t
        ndm, ndq = dm.norm(dim=-1), dq.norm(dim=-1)
        # the contact set of every frame in (t, t + delta] equals frame t's: the kind of change a robot
        # candidate makes (it keeps the current contact set, paper Eq. 9)
        steps = a[:, None] + torch.arange(1, self.delta + 1, device=a.device)
        tac = s["tactile"]
        fixed = (tac[steps] == tac[a][:, None]).all(-1).all(-1)
        return {
            "rgb": s["rgb"][hist],
            "tactile": s["tactile"][hist],
            "m_t": m_t,
            "d": s["axis"][a],  # the recording's turn axis with its sense, wrist frame
            "fixed_contacts": fixed,
            "v_pos": dm / (ndm[:, None] + self.eps),
            "alpha": torch.log1p(ndm),
            "stationary": ndm < self.stationary,
            "degenerate": s["degenerate"][a] | s["degenerate"][a + self.delta],
            "m_future": s["m"][fut],
            "action": q_t,
            "action_future": s["q"][fut],
            "a_dir": dq / (ndq[:, None] + self.eps),
            "a_alpha": torch.log1p(ndq),
            "a_stationary": ndq < self.stationary,
            "object_id": s["object_id"][a],
            "recording": s["recording"][a],
            "t": s["t"][a],
        }

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"window {i} out of range for {len(self)} windows")
        return {k: v[0] for k, v in self.gather(torch.tensor([i % len(self)])).items()}

    def batches(
        self, batch_size: int, device="cpu", shuffle: bool = True, generator: torch.Generator | None = None,
        drop_last: bool = False,
    ) -> Iterator[dict[str, torch.Tensor]]:  # fmt: skip
        """One epoch of batches of ``batch_size`` windows on ``device``."""
        if batch_size < 1:
            raise ValueError(f"batch_size: must be >= 1, got {batch_size}")
        n = len(self)
        order = torch.randperm(n, generator=generator) if shuffle else torch.arange(n)
        stop = n - n % batch_size if drop_last else n
        for s in range(0, stop, batch_size):
            yield self.gather(order[s : s + batch_size], device)


def main(argv=None) -> None:
    """Throughput check: ``python -m dexmani_warp.human.dataset data/human --batch 1024 --device cuda``."""
    import argparse
    import time

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("root", nargs="?", default="data/human")
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--image-size", type=int, default=64)
    add_device(ap, resolve=True)
    ap.add_argument("--batches", type=int, default=50)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    ds = HumanWindowDataset(a.root, image_size=a.image_size, progress=True)
    t_load = time.perf_counter() - t0
    it = ds.batches(a.batch, a.device, generator=torch.Generator().manual_seed(0))
    next(it)  # first batch moves the storage to the device
    sync = torch.cuda.synchronize if str(a.device).startswith("cuda") else (lambda: None)
    sync()
    t0, n = time.perf_counter(), 0
    for _ in range(a.batches):
        try:
            next(it)
        except StopIteration:
            it = ds.batches(a.batch, a.device)
            next(it)
        n += 1
    sync()
    dt = (time.perf_counter() - t0) / n
    dev = torch.cuda.get_device_name() if str(a.device).startswith("cuda") else "cpu"
    print(f"{len(ds.files)} recordings, {ds.num_frames} frames, {len(ds)} windows; load {t_load:.1f} s")
    print(f"device {dev}: batch {a.batch} x H{ds.history} x {a.image_size}px in {dt * 1e3:.2f} ms")


if __name__ == "__main__":
    sys.exit(run_main(main))

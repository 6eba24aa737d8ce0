"""Frozen prior for RL: export the encoder, context encoder (with its m normalisation), energy and
magnitude heads plus the config to one ``.pt`` file, and load it back with one call.

File format (``torch.save`` of a dict, loaded with ``weights_only=True``)::

    {"format": "dexmani_warp.prior.frozen", "version": 1, "config": PriorConfig.to_dict(),
     "state_dict": {"encoder.*", "context.*", "energy_head.*", "magnitude.*"}, "meta": {...}}
"""

from __future__ import annotations

import hashlib
import os
import warnings
from collections import OrderedDict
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
MAX_GRAPHS = 4  # captured encoder graphs kept per prior (input buffer sets: training env, evaluation envs)
# CPU: samples per encoder pass. A batch is encoded in chunks of this many samples (each sample's z depends on
# that sample alone), so that a layer's activations (16 MB at most) stay within the allocator's reused memory,
# where one pass over 256 envs writes 130 MB MLP activations into freshly mapped pages: 256 envs encode in
# 6.7 s instead of 9.5 s (8: 7.0 s, 16: 7.2 s, 64: 8.1 s; loaded 2-core CPU, one thread), the same z bit for
# bit there. CUDA: one pass
CPU_CHUNK = 32


def default_prior_path(variant: str = "dexmani") -> Path:
    """Where ``train/pretrain.py --install-default`` puts the shipped prior of ``variant``."""
    return PRETRAINED_DIR / f"{variant}.pt"


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a file (hex): names a prior exactly where two share a file name."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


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
        self._capture = True  # CUDA: replay encode as a graph on inputs it has seen (capture_encoder)
        self.cpu_chunk: int | None = CPU_CHUNK  # CPU: samples per encoder pass; None: the whole batch at once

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
        # no autocast weight cache: a CUDA graph must not record casts into a cache that is freed after it
        on = self.config.amp and device.type == "cuda"
        return torch.autocast("cuda", dtype=torch.bfloat16, enabled=on, cache_enabled=False)

    def compile_encoder(self, **compile_kw) -> FrozenPrior:
        """Run ``encode`` through ``torch.compile(encoder.z, **compile_kw)`` (fused kernels; the first call
        per input shape compiles). If compiling fails at that call, ``encode`` warns and stays eager."""
        object.__setattr__(self, "_compiled", torch.compile(self.encoder.z, **compile_kw))  # not a submodule
        self._graphs.clear()
        return self

    def capture_encoder(self, enabled: bool = True) -> FrozenPrior:
        """On CUDA, replay ``encode`` as a captured CUDA graph for inputs it has already seen (default on).

        The second call with the same input tensors (same storage, shape, strides: the frame-history ring
        buffers of ``rl/frame_history.py``) warms up and records one graph of the whole (compiled or eager)
        encoder; later calls on them replay it. A graph reads its inputs' memory when replayed, so the result
        is the encoder of the inputs' current contents. Off, or on CPU: plain calls.
        """
        self._capture = bool(enabled)
        self._graphs.clear()
        return self

    @property
    def _graphs(self) -> OrderedDict:
        g = self.__dict__.get("_graph_cache")
        if g is None:
            g = self.__dict__["_graph_cache"] = OrderedDict()
        return g

    def _apply(self, fn, *args, **kwargs):  # .to() / .cuda() / .half() move the weights a graph reads
        self._graphs.clear()
        return super()._apply(fn, *args, **kwargs)

    def _z(self, rgb: torch.Tensor, tactile: torch.Tensor, time_index: torch.Tensor | None) -> torch.Tensor:
        """z [B, z_dim] float32: compiled if asked (falling back to eager, loudly, if that fails)."""
        compiled = getattr(self, "_compiled", None)
        with self._autocast(rgb.device):
            if compiled is not None:
                try:
                    return compiled(rgb, tactile.float(), time_index).float()
                except Exception as err:  # noqa: BLE001 - any compiler failure: fall back, loudly
                    object.__setattr__(self, "_compiled", None)
                    warnings.warn(
                        f"torch.compile of the frozen encoder failed ({type(err).__name__}: {err}); "
                        "encoding eagerly",
                        RuntimeWarning,
                        stacklevel=3,
                    )
            c, b = self.cpu_chunk, rgb.shape[0]
            if rgb.is_cuda or not c or b <= c:
                return self.encoder.z(rgb, tactile.float(), time_index).float()
            tac = tactile.float()
            return torch.cat(
                [self.encoder.z(rgb[i : i + c], tac[i : i + c], time_index).float() for i in range(0, b, c)]
            )

    def _graph_replay(self, rgb, tactile, time_index) -> torch.Tensor | None:
        """The captured graph's z for these inputs (recorded at their second call), or None: call plainly."""
        if not (self._capture and rgb.is_cuda) or torch.is_grad_enabled():
            return None
        key = tuple(
            (t.data_ptr(), tuple(t.shape), t.stride(), t.dtype) if t is not None else None
            for t in (rgb, tactile, time_index)
        )
        graphs = self._graphs
        entry = graphs.get(key)
        if entry is None:
            seen = self.__dict__.setdefault("_graph_seen", set())
            if key not in seen:  # first sighting: plain call (inputs that never come back cost no capture)
                if len(seen) > 16:
                    seen.clear()
                seen.add(key)
                return None
            try:
                entry = graphs[key] = _capture(lambda: self._z(rgb, tactile, time_index), rgb.device)
            except Exception as err:  # noqa: BLE001 - no graph on this machine: stay with plain calls, loudly
                self._capture = False
                graphs.clear()
                warnings.warn(
                    f"CUDA graph capture of the frozen encoder failed ({type(err).__name__}: {err}); "
                    "encoding without a graph",
                    RuntimeWarning,
                    stacklevel=3,
                )
                return None
            while len(graphs) > MAX_GRAPHS:  # each graph keeps its own memory pool (activations)
                graphs.popitem(last=False)
        graph, out = entry
        graph.replay()
        return out.clone()  # the graph's output buffer is overwritten by its next replay

    @torch.no_grad()
    def encode(
        self, rgb: torch.Tensor, tactile: torch.Tensor, time_index: torch.Tensor | None = None
    ) -> torch.Tensor:
        """rgb [B,H,3,S,S] uint8, tactile [B,H,5] (bool or {0,1}) -> z [B, z_dim] float32.

        ``time_index`` [H] int (device): the time step (0 = oldest) of each stored frame, for frames kept in
        a ring buffer (``rl/frame_history.py``); None: stored oldest first.
        """
        self.encoder.check_inputs(rgb, tactile, time_index)  # a clear error before any compile error
        z = self._graph_replay(rgb, tactile, time_index)
        return z if z is not None else self._z(rgb, tactile, time_index)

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


def _capture(fn, device: torch.device) -> tuple[torch.cuda.CUDAGraph, torch.Tensor]:
    """Record ``fn()`` (no host sync, static inputs) as a CUDA graph -> (graph, its output buffer).

    Warm-up calls on a side stream first (cuBLAS / cuDNN handles, compilation and autotuning happen
    outside the capture), as torch's CUDA-graph recipe prescribes; the graph is replayed once so that the
    output holds the current inputs' result.
    """
    side = torch.cuda.Stream(device)
    side.wait_stream(torch.cuda.current_stream(device))
    with torch.cuda.stream(side):
        for _ in range(2):
            fn()
    torch.cuda.current_stream(device).wait_stream(side)
    graph = torch.cuda.CUDAGraph()
    with torch.cuda.graph(graph, capture_error_mode="thread_local"):  # other threads' CUDA calls are theirs
        out = fn()
    graph.replay()
    return graph, out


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

"""Evaluate a pretrained prior on held-out recordings and draw the energy landscape of one frame.

    python train/evaluate_prior.py runs/prior/dexmani --data data/human   # the run's held-out objects
    python train/evaluate_prior.py runs/prior/dexmani/frozen.pt --data data/human --objects 8,9 --out figs/

CKPT is a run folder, its ``ckpt.pt`` or a ``frozen.pt``. Prints rank accuracy, accuracy against the reversed
direction, the mean energy gap random-minus-positive and the magnitude MAE; writes ``eval.json`` and
``landscape.png`` (energy over a 2-D sphere of unit directions through v+, v+ and -v+ marked) to ``--out``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import torch

from dexmani_warp.atomic import atomic_path, atomic_write_json
from dexmani_warp.cli import add_device, add_out
from dexmani_warp.prior.config import PriorConfig
from dexmani_warp.prior.data import object_ids, parse_ids, split_objects, window_dataset
from dexmani_warp.prior.evaluation import energy_landscape, evaluate_prior, landscape_basis
from dexmani_warp.prior.frozen import FORMAT, load_frozen_prior
from dexmani_warp.prior.model import PriorModel, select_targets


def load_any(path: Path, device: str):
    """A FrozenPrior (frozen.pt) or a PriorModel (ckpt.pt / run folder), in eval mode."""
    if path.is_dir():
        path = path / ("ckpt.pt" if (path / "ckpt.pt").exists() else "frozen.pt")
    if not path.is_file():
        raise SystemExit(f"CKPT {path}: not found")
    payload = torch.load(path, map_location="cpu", weights_only=False)
    if isinstance(payload, dict) and payload.get("format") == FORMAT:
        return load_frozen_prior(path, device=device)
    if not isinstance(payload, dict) or "model" not in payload or "config" not in payload:
        raise SystemExit(f"CKPT {path}: neither a frozen prior nor a pretrain checkpoint")
    model = PriorModel(PriorConfig.from_dict(payload["config"]))
    model.load_state_dict(payload["model"])
    return model.to(device).eval()


def plot_landscape(prior, data, device: str, frame: int, path: Path) -> dict:
    """Energy landscape of window ``frame`` (among the valid ones) of ``data``; returns facts about it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = prior.config
    batch = next(iter(data.batches(1024, device, shuffle=False)))
    tg = select_targets(cfg, batch)
    valid = torch.nonzero(tg.valid).squeeze(1)
    if valid.numel() == 0:
        raise SystemExit("no valid (non-stationary, non-degenerate) frame to draw")
    i = int(valid[min(frame, valid.numel() - 1)])
    with torch.no_grad():
        z = prior.encode(batch["rgb"][i : i + 1], batch["tactile"][i : i + 1].float())
    basis = landscape_basis(tg.v_pos[i].float(), tg.v_pos[valid].float())
    theta, phi, e = energy_landscape(prior, z, tg.m[i : i + 1], batch["d"][i : i + 1], basis)
    e = e.cpu()
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=120)
    im = ax.imshow(e.numpy(), origin="lower", aspect="auto", cmap="viridis", extent=[-180, 180, -90, 90])
    ax.plot([0], [0], marker="*", ms=14, color="red", mec="white", label="demonstrated v+")
    ax.plot([180, -180], [0, 0], marker="X", ms=9, ls="", color="orange", mec="k", label="reversed -v+")
    amin = torch.nonzero(e == e.min())[0]
    ax.plot(
        [math.degrees(theta[amin[1]])],
        [math.degrees(phi[amin[0]])],
        marker="o",
        ls="",
        mfc="none",
        mec="w",
        ms=10,
        label="min energy",
    )
    ax.set_xlabel("θ (deg) in plane (v+, u1)")
    ax.set_ylabel("φ (deg) toward u2")
    ax.set_title(
        f"{cfg.variant}: E(v | c) for window {i} (object {int(batch['object_id'][i])}, "
        f"t {int(batch['t'][i])})",
        fontsize=9,
    )
    fig.colorbar(im, ax=ax, label="energy (lower = more human-like)")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
    r, c = e.shape[0] // 2, e.shape[1] // 2
    return {
        "window": i,
        "energy_at_pos": float(e[r, c]),
        "energy_at_rev": float(e[r, 0]),
        "energy_min": float(e.min()),
        "angle_min_to_pos_deg": math.degrees(
            math.acos(max(-1.0, min(1.0, float(math.cos(phi[amin[0]]) * math.cos(theta[amin[1]])))))
        ),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("ckpt", type=Path, help="run folder, ckpt.pt or frozen.pt")
    p.add_argument("--data", type=Path, help="recordings folder")
    p.add_argument(
        "--objects", default=None, help="object ids to evaluate (default: the run's held-out split)"
    )
    p.add_argument(
        "--synthetic", type=int, default=0, metavar="N", help="N synthetic windows instead of --data"
    )
    add_out(p, "folder for eval.json + landscape.png (default: CKPT's)", type=Path)
    p.add_argument("--frame", type=int, default=0, help="index among valid windows for the landscape")
    p.add_argument("--batch-size", type=int, default=512)
    p.add_argument("--max-batches", type=int, default=0, help="0 = all")
    add_device(p, "auto")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if a.device == "auto" else a.device
    prior = load_any(a.ckpt, device)
    cfg = prior.config
    if a.synthetic:
        from dexmani_warp.prior.synthetic import SyntheticWindows

        data, objs = SyntheticWindows(cfg, a.synthetic, seed=12345), "synthetic"
    elif a.data is not None:
        try:
            objs = parse_ids(a.objects, "--objects") if a.objects else split_objects(object_ids(a.data))[1]
        except (ValueError, FileNotFoundError) as e:
            raise SystemExit(f"--data {a.data}: {e}") from None
        if not objs:
            raise SystemExit(f"--data {a.data}: no held-out objects; pass --objects")
        data = window_dataset(a.data, cfg, objs)
    else:
        raise SystemExit("--data: required (or --synthetic N)")
    metrics = evaluate_prior(
        prior, data, batch_size=a.batch_size, device=device, max_batches=a.max_batches or None
    )
    out = a.out or (a.ckpt if a.ckpt.is_dir() else a.ckpt.parent)
    out.mkdir(parents=True, exist_ok=True)
    report = {"ckpt": str(a.ckpt), "variant": cfg.variant, "objects": objs, **metrics}
    if cfg.has_energy:
        report["landscape"] = plot_landscape(prior, data, device, a.frame, out / "landscape.png")
    print(f"{cfg.variant} on objects {objs}: " + ", ".join(f"{k} {v:.4g}" for k, v in metrics.items()))
    if "landscape" in report:
        print(f"landscape: {out / 'landscape.png'} {report['landscape']}")
    atomic_write_json(out / "eval.json", report, indent=2)
    return 0

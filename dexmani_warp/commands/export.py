"""Export a trained policy for deployment: TorchScript ``policy.pt`` and ONNX ``policy.onnx`` (opset 18).

    python train/export.py runs/cap_leap_dexmani/checkpoint.pt --out exported/
    python train/export.py runs/cap_leap_ppo/checkpoint.pt --out exported/ --no-onnx

Everything the networks depend on (task, hand, method, guidance, PPO preset, prior) comes from the
checkpoint that ``train/run.py`` wrote; ``--prior`` only points at the frozen prior when its file moved.
Residual methods (dexmani, vta-e) export with their guidance inside the graph: input the actor's observation
groups concatenated and the candidate noise xi [N, K, A]. Plain MLP actors (ppo; vt / vtm / vta, whose z
comes from the frozen encoder outside the graph) export as obs [N, F] -> action [N, A]. The input layout
is printed and written to ``export.json`` beside the files.
"""

from __future__ import annotations

import argparse
import os

import torch

from dexmani_warp.atomic import atomic_write_json
from dexmani_warp.cli import add_debug_flag, add_out, add_verbose_flag, quiet_startup
from dexmani_warp.runs import OutputError, check_writable

EXPORT_FILES = ("policy.pt", "policy.onnx", "export.json")  # what an export writes into --out


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="checkpoint.pt of a train/run.py run (or the run folder)")
    add_out(p, "folder for policy.pt / policy.onnx / export.json", required=True)
    p.add_argument(
        "--prior", default=None, help="frozen prior .pt (default: the path recorded in the checkpoint)"
    )
    p.add_argument("--no-onnx", action="store_true", help="TorchScript only")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an earlier export in --out (default: refuse it)"
    )
    add_verbose_flag(p)
    add_debug_flag(p)
    return p.parse_args(argv)


def export_checkpoint(checkpoint: str, out: str, *, prior: str | None = None, onnx: bool = True) -> dict:
    """Rebuild the actor of ``checkpoint`` (CPU, one env) and export it; -> export.json's content."""
    from dexmani_warp.registry import guided_methods
    from dexmani_warp.rl.build import build_from_checkpoint
    from dexmani_warp.rl.deploy import deployment_module, dummy_inputs, export_mlp_policy, export_policy
    from dexmani_warp.rl.residual_actor import ResidualActor

    changes = {"prior": prior} if prior else {}
    built, _ = build_from_checkpoint(checkpoint, num_envs=1, device="cpu", **changes)
    actor = built.runner.alg.get_policy()
    obs = built.train_env.get_observations()
    if isinstance(actor, ResidualActor):
        groups, sizes = list(actor.export_groups), list(actor.export_sizes)
        paths = export_policy(actor, out, onnx=onnx)
        xi = dummy_inputs(deployment_module(actor))[1]
        inputs = {"obs": [[g, n] for g, n in zip(groups, sizes)], "xi": [int(xi.shape[1]), int(xi.shape[2])]}
    else:
        groups = list(actor.obs_groups)
        paths = export_mlp_policy(actor, out, onnx=onnx)
        inputs = {"obs": [[g, int(obs[g].shape[-1])] for g in groups]}
    cfg = built.cfg
    meta = {
        "checkpoint": os.path.abspath(checkpoint),
        "task": cfg.task,
        "hand": cfg.hand,
        "method": cfg.method,
        "guidance": cfg.guidance if cfg.method in guided_methods() else None,
        "inputs": inputs,
        "actions": int(built.env.num_actions),
        "files": {k: os.path.basename(v) for k, v in paths.items()},
    }
    atomic_write_json(os.path.join(out, "export.json"), meta, indent=1)
    return meta


def main(argv=None) -> int:
    args = parse_args(argv)
    quiet_startup(args.verbose)
    torch.set_num_threads(1)
    ckpt = args.checkpoint
    if os.path.isdir(ckpt):
        ckpt = os.path.join(ckpt, "checkpoint.pt")
    from dexmani_warp.rl.runner import read_checkpoint

    read_checkpoint(ckpt)  # readable, before the env is built (one-line error otherwise)
    try:
        check_writable(args.out)
    except OutputError as err:
        raise SystemExit(f"--out: {err}") from None
    earlier = sorted(f for f in EXPORT_FILES if os.path.exists(os.path.join(args.out, f)))
    if earlier and not args.overwrite:
        raise SystemExit(
            f"--out {args.out}: holds an earlier export ({', '.join(earlier)}); pass --overwrite to replace "
            "it or choose another --out"
        )
    os.makedirs(args.out, exist_ok=True)
    meta = export_checkpoint(ckpt, args.out, prior=args.prior, onnx=not args.no_onnx)
    layout = ", ".join(f"{g}[{n}]" for g, n in meta["inputs"]["obs"])
    print(f"{meta['method']} policy of {meta['task']} / {meta['hand']}; input obs = {layout}")
    if "xi" in meta["inputs"]:
        k, a = meta["inputs"]["xi"]
        print(f"input xi = standard-normal candidate noise [N, {k}, {a}] from the caller's RNG")
    for k, v in meta["files"].items():
        print(f"{k}: {os.path.join(args.out, v)}")
    return 0

"""Regenerate ``assets_usd/hands/<name>.usda`` for every built-in hand from its authored URDF.

python -m dexmani_warp.hands.build_assets [--out-dir assets_usd/hands] [--only leap allegro]
"""

from __future__ import annotations

import argparse
import os
import sys

from tqdm import tqdm

from dexmani_warp.cli import run_main
from dexmani_warp.convert_urdf import convert
from dexmani_warp.hands.loader import assets_dir
from dexmani_warp.hands.registry import BUILTIN


def build(out_dir: str | None = None, only: list[str] | None = None) -> list[str]:
    """Convert the built-in hands (all, or ``only``) into ``out_dir``; returns the written paths."""
    out_dir = out_dir or os.path.join(assets_dir(), "hands")
    names = only or sorted(BUILTIN)
    unknown = sorted(set(names) - set(BUILTIN))
    if unknown:
        raise SystemExit(f"--only: unknown hands {unknown}; known: {sorted(BUILTIN)}")
    written = []
    for name in tqdm(names, desc="hands", unit="hand"):
        meta = BUILTIN[name]
        written.append(convert(meta.urdf_path, os.path.join(out_dir, f"{name}.usda"), meta))
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m dexmani_warp.hands.build_assets", description=__doc__.split("\n")[0]
    )
    p.add_argument("--out-dir", help="output folder (default: assets_usd/hands)")
    p.add_argument("--only", nargs="+", help="hand names to build (default: all built-in hands)")
    args = p.parse_args(argv)
    for path in build(args.out_dir, args.only):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))

"""How far a pressed, swept fingertip turns every cap (seen + unseen) under each contact model.

    python bench/cap_grip.py                                          # elliptic defaults vs pyramidal
    python bench/cap_grip.py --variants "" cone=pyramidal,impratio=1 cone=elliptic,impratio=1

The probe (``dexmani_warp.objects.grip``): a 9 mm sphere pressed ~2 N into the cap's side and driven 1 rad
about the cap axis for 1 s. Prints the cap angle per cap for each ``SimCfg`` override set (CPU, a few
seconds each): a contact model that grips less turns the caps less.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from dexmani_warp.cli import add_device, run_main


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--variants",
        nargs="*",
        default=["", "cone=pyramidal,impratio=1,njmax=300"],
        metavar="F=V[,F=V]",
        help="SimCfg override sets, one row each ('' = defaults)",
    )
    p.add_argument("--seconds", type=float, default=1.0, help="sweep duration [s]")
    add_device(p, "cpu")
    a = p.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    from dexmani_warp.tasks.base import make_solver
    from dexmani_warp.tasks.cfg import sim_cfg_from_strings

    from dexmani_warp.objects.grip import cap_twist_angles
    from dexmani_warp.objects.loader import load_manifest

    entries = load_manifest("cap", "seen") + load_manifest("cap", "unseen")
    names = [e.name for e in entries]
    print("| settings | mean [rad] | min [rad] | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 3) + "|")
    for v in a.variants:
        sim = sim_cfg_from_strings([x for x in v.split(",") if x])
        ang = cap_twist_angles(entries, sim, make_solver, a.seconds, a.device)
        vals = np.array([ang[n] for n in names])
        cells = " | ".join(f"{x:.3f}" for x in vals)
        print(f"| {v or 'defaults'} | {vals.mean():.3f} | {vals.min():.3f} | {cells} |", flush=True)


if __name__ == "__main__":
    sys.exit(run_main(main))

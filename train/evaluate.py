"""Evaluate a trained policy by the paper's protocol: exact episodes per object, seeds, quality metrics.

    python train/evaluate.py runs/cap_leap_dexmani                              # paper: 1000 x 3, mean action
    python train/evaluate.py runs/cap_leap_ppo/checkpoint.pt --policy both --seeds 3
    python train/evaluate.py RUN --episodes-per-object 2 --seeds 1 --num-envs 4  # small, on a CPU

The same command is installed as ``dexmani-evaluate``; its code is ``dexmani_warp.commands.evaluate``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.evaluate import main

if __name__ == "__main__":
    sys.exit(run_main(main))

"""Plot training curves written by train/run.py: success rate and mean angle reached per episode vs env-steps.

    python train/plot_curves.py runs/cap_leap_ppo [runs/other ...] --out curves.png

The same command is installed as ``dexmani-plot-curves``; its code is ``dexmani_warp.commands.plot_curves``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.plot_curves import main

if __name__ == "__main__":
    sys.exit(run_main(main))

"""Evaluate a pretrained prior on held-out recordings and draw the energy landscape of one frame.

    python train/evaluate_prior.py runs/prior/dexmani --data data/human   # the run's held-out objects
    python train/evaluate_prior.py runs/prior/dexmani/frozen.pt --data data/human --objects 8,9 --out figs/

The same command is installed as
``dexmani-evaluate-prior``; its code is ``dexmani_warp.commands.evaluate_prior``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.evaluate_prior import main

if __name__ == "__main__":
    sys.exit(run_main(main))

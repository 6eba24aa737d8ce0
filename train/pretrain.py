"""Pretrain the visual-tactile encoder and energy prior (one variant) on human recordings.

    python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani
    python train/pretrain.py --variant dexmani --data data/human --out runs/prior/dexmani \\
        --resume --max-minutes 9

The same command is installed as ``dexmani-pretrain``; its code is ``dexmani_warp.commands.pretrain``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.pretrain import main

if __name__ == "__main__":
    sys.exit(run_main(main))

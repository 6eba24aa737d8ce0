"""Record a rollout video of a trained policy: a few worlds side by side, object angle and success overlaid.

    python train/record.py runs/cap_leap_dexmani                  # -> runs/cap_leap_dexmani/rollout.mp4
    python train/record.py runs/cap_leap_dexmani/checkpoint.pt --split unseen --num-envs 4 --out unseen.mp4
    python train/record.py runs/rotate_leap_ppo --out rotate.gif --size 200 --every 2   # a GIF for a page

The same command is installed as ``dexmani-record``; its code is ``dexmani_warp.commands.record``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.record import main

if __name__ == "__main__":
    sys.exit(run_main(main))

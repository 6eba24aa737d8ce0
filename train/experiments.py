"""Queue the paper's experiments: one run folder per (method, task, hand, guidance, training seed).

    python train/experiments.py decisive                          # PPO, DexMani, -zero, -shuffled: LEAP cap
    python train/experiments.py table1 --parallel 2               # two runs at once on this GPU
    python train/experiments.py table1 --print > jobs.txt         # one command line per pending run
    python train/experiments.py ablation --only cap_leap_dexmani_zero_s1   # one run (skips / resumes itself)

The same command is installed as ``dexmani-experiments``; its code is ``dexmani_warp.commands.experiments``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.experiments import main

if __name__ == "__main__":
    sys.exit(run_main(main))

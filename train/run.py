"""Train a rotation policy with any method (PPO, VT, VTM, VTA, VTA-E, DexMani) and evaluate it.

    python train/run.py --task faucet --hand xhand                          # DexMani with the shipped prior
    python train/run.py --method dexmani --guidance zero                    # an ablation of the guidance
    python train/run.py --method vta --prior runs/prior/vta/frozen.pt       # a baseline with a given prior
    python train/run.py                                                      # no GPU: small CPU configuration
    python train/run.py --out runs/cap_leap --resume --max-minutes 8        # continue a run (same curve)
    torchrun --nproc_per_node=G train/run.py ...                            # G processes, --num-envs each

The same command is installed as ``dexmani-train``; its code is ``dexmani_warp.commands.train``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.train import main

if __name__ == "__main__":
    sys.exit(run_main(main))

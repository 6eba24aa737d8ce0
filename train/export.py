"""Export a trained policy for deployment: TorchScript ``policy.pt`` and ONNX ``policy.onnx`` (opset 18).

    python train/export.py runs/cap_leap_dexmani/checkpoint.pt --out exported/
    python train/export.py runs/cap_leap_ppo/checkpoint.pt --out exported/ --no-onnx

The same command is installed as ``dexmani-export``; its code is ``dexmani_warp.commands.export``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.export import main

if __name__ == "__main__":
    sys.exit(run_main(main))

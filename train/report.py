"""The paper's Tables 1-4 filled with this project's numbers, its learning curves and its energy landscape.

    python train/report.py results/ --out docs/results.md        # + docs/results.json, docs/results_figures/
    python train/report.py results/ --out /tmp/r.md --eval-tag 2x1  # evaluations of another protocol

The same command is installed as ``dexmani-report``; its code is ``dexmani_warp.commands.report``.
"""

import sys

from dexmani_warp.cli import run_main
from dexmani_warp.commands.report import main

if __name__ == "__main__":
    sys.exit(run_main(main))

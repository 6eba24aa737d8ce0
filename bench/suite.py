"""The benchmark suite: run the bench/*.py scripts on this machine and record each step in results/.

    python bench/suite.py throughput                                     # LEAP + cap, 8192 worlds
    python bench/suite.py throughput --device cpu --tiny                 # a CPU smoke run (seconds)

Its code, presets and ``--help``: ``dexmani_warp.benchmarks.suite`` (installed as ``dexmani-bench-suite``).
"""

from __future__ import annotations

import sys

from dexmani_warp.benchmarks.suite import main

if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

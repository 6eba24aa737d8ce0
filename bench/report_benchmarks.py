"""docs/benchmarks.md and the README's status table, generated from the measurement record in results/.

    python bench/report_benchmarks.py            # rewrite docs/benchmarks.md and the README block
    python bench/report_benchmarks.py --check    # exit 1 when either is out of date (what the tests run)

Its code and ``--help`` text: ``dexmani_warp.benchmarks.report`` (installed as ``dexmani-report-benchmarks``).
"""

from __future__ import annotations

import sys

from dexmani_warp.benchmarks.report import main

if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

"""docs/benchmarks.md and the README's status table, generated from the measurement record in results/.

    python bench/report_benchmarks.py            # rewrite docs/benchmarks.md and the README block
    python bench/report_benchmarks.py --check    # exit 1 when either is out of date (what the tests run)
    python bench/report_benchmarks.py --results /tmp/r --out /tmp/b.md --readme /tmp/README.md

Reads every ``result.json`` under ``--results`` (schema: ``dexmani_warp/results.py``). A figure is keyed by
what was measured (kind, hand, task, envs, card) and by its settings, written as the ``--sim`` overrides that
give them on today's code (each row stores its complete ``SimCfg``), so a row run before a default changed
keeps its meaning. Each table shows the latest figure per key (the repeats of its run, newest date last wins)
and, under "earlier", the older figures of the same key. The README block (between the ``status:begin`` /
``status:end`` marker comments) is a short summary: one headline figure per row, each at one setting.
"""

from __future__ import annotations

import sys

from dexmani_warp.benchmarks.report import main

if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

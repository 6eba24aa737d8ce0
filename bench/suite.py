"""The benchmark suite: run the bench/*.py scripts on this machine and record each step in results/.

    python bench/suite.py throughput            # LEAP + cap, 8192 worlds: the defaults, with resets in every
                                                # step, and the paper protocol (a few minutes)
    python bench/suite.py grid                  # every hand on cap and every task on LEAP at 8192; peaks
    python bench/suite.py accuracy              # the dt check at scale (256 worlds, 100 steps, 1/960 ref)
    python bench/suite.py profile               # step profile + kernel trace, guidance, vision, kernels
    python bench/suite.py train                 # PPO (86 iterations) and DexMani (30) on LEAP + cap
    python bench/suite.py signal                # the guidance's signal on LEAP + cap, rotate, faucet
    python bench/suite.py signal --checkpoint runs/cap_leap_ppo/checkpoint.pt --prior runs/prior/frozen.pt
    python bench/suite.py all --out results/2026-12-20_h100_all
    python bench/suite.py throughput --sim njmax=200 tolerance=1e-6      # the same steps on other settings
    python bench/suite.py throughput --device cpu --tiny                 # a CPU smoke run (seconds)

Needs only the project installed (editable) and this checkout (the steps run bench/*.py and train/run.py from
it, each in its own process, on ``--device``). A step's figures come from the files it writes (its own
``result.json`` through ``--result``, the throughput rows of ``rows.json``, a training's run folder), never
from its printed output (``dexmani_warp/benchmarks/suite_steps.py``). Every step ends as
``<out>/<step>/result.json`` (schema: ``dexmani_warp/results.py``), written atomically as it finishes, with
its log beside it when that is small; a step whose result.json exists is skipped, so rerunning the same
command after an interruption resumes (``--force`` reruns; on another day pass the same ``--out``). Training
steps resume their run folder (``--work``).
``--out`` defaults to ``results/<date>_<gpu>_<preset>`` in this checkout;
``python bench/report_benchmarks.py`` then regenerates docs/benchmarks.md and the README's status table from
results/.
"""

from __future__ import annotations

import sys

from dexmani_warp.benchmarks.suite import main

if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))

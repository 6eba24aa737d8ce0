"""The benchmarks: each measures on this machine and returns its figures as rows of the measurement record
(``dexmani_warp.results``); the scripts in ``bench/`` parse their flags, print the rows as tables and, with
``--result DIR``, write ``DIR/result.json`` (``record.write_result``). ``suite`` runs them, each in its own
process, and ``report`` turns ``results/`` into docs/benchmarks.md.

Modules: ``sim_throughput``, ``dt_accuracy``, ``sim_profile`` (+ ``trace_summary``), ``contact_peaks``,
``kernels`` (manipulability kernels), ``prior_cost``, ``guidance`` (+ ``guidance_vision``,
``guidance_iteration``), ``guidance_signal``, ``signal_ceiling``; the helpers ``stats``, ``timing`` and
``record``; ``suite`` (+ ``suite_steps``) and ``report`` (+ ``report_sections``).
"""

"""The commands: one module per command, each with ``main(argv=None) -> int``.

``train`` (with ``train_plan``), ``evaluate``, ``report`` (with ``report_runs``, ``report_tables``,
``report_figures``), ``experiments``, ``pretrain``, ``evaluate_prior``, ``record``, ``export`` and
``plot_curves``. Each is installed as ``dexmani-<command>`` (``pyproject.toml``) and run from the checkout as
``python train/<script>.py`` (``train/run.py`` for ``train``).
"""

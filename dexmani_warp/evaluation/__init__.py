"""Policy evaluation by the paper's protocol: exact episodes per object, seeds, quality metrics.

Per split (seen, unseen), per object and per evaluation seed, every object gets exactly
``EvalConfig.episodes_per_object`` finished episodes (each world has a fixed quota decided before the
rollout, so quick successes are not over-counted). Reported per object and per split as mean ± std over the
seeds: success rate, mean angle reached [rad], episode length [control steps], TCI about the task axis, LDLJ
and SPARC of the object's rotation (definitions: docs/evaluation.md). ``EvalConfig.quick()`` is the small
quota the training command runs after training on the CPU.

Modules, in the order a rollout uses them: ``config`` (EvalConfig), ``assembly`` (the checkpoint's policy),
``rollout`` (quotas and the rollout loop), ``landscape`` (the candidate-energy landscape of one state),
``aggregate`` (statistics over seeds, summaries), ``partial`` (results kept until the JSON is written),
``provenance`` (commit, device, versions) and ``protocol`` (``evaluate_run``, the entry point).
"""

from .aggregate import aggregate, jsonable, run_summary, summary_lines
from .assembly import TrainingAssembly
from .config import FORMAT, METRICS, POLICIES, QUALITY, QUICK, SPLITS, EvalConfig
from .partial import partial_results
from .protocol import evaluate_run, resolve_checkpoint
from .rollout import rollout, world_count, world_quotas

__all__ = [
    "FORMAT",
    "METRICS",
    "POLICIES",
    "QUALITY",
    "QUICK",
    "SPLITS",
    "EvalConfig",
    "TrainingAssembly",
    "aggregate",
    "evaluate_run",
    "jsonable",
    "partial_results",
    "resolve_checkpoint",
    "rollout",
    "run_summary",
    "summary_lines",
    "world_count",
    "world_quotas",
]

"""Evaluation protocol, adaptation reports, result files, thesis tables, plots (DESIGN §3, §5).

- `evaluate` — n deterministic episodes on held-out seeds (`eval_seed`) → `EvalResult`;
- `AdaptationReport` — source before/after, target after, deterioration, time per 10k steps;
  `method_summary` / `source_summary` turn reports into ``result.json`` method entries;
- `write_result` / `read_result` — atomic JSON with config, seeds, versions, machine;
- `thesis_tables` — Markdown Tables 5.3–5.6, ours with the thesis (`THESIS`) in brackets;
- `plot_success_curves`, `plot_embeddings_tsne` — PNG plots (Fig. 5.3, Fig. 5.7);
- `collapse_check` — the "no collapse once 95 % is reached" criterion;
- `aggregate` — mean ± std across seeds of a Hydra multirun folder
  (``python -m dtail.eval.aggregate FOLDER``).

matplotlib, scikit-learn and tqdm are imported only when a plot or progress bar is made.
See docs/evaluation.md.
"""

from __future__ import annotations

from dtail.eval.aggregate import AggregateResult, MetricStats, aggregate, flatten_metrics
from dtail.eval.evaluate import EvalResult, Policy, PolicyLike, evaluate
from dtail.eval.plots import plot_embeddings_tsne, plot_success_curves, validate_history
from dtail.eval.report import AdaptationReport, method_summary, source_summary
from dtail.eval.results import (
    RESULT_FORMAT,
    library_versions,
    machine_info,
    read_result,
    to_jsonable,
    write_result,
)
from dtail.eval.seeds import (
    CURVE_BASE_SEED_OFFSET,
    EVAL_SEED_OFFSET,
    EVAL_SEEDS_PER_RUN,
    TRAIN_SEED_LIMIT,
    check_train_seed,
    curve_base_seed,
    eval_seed,
)
from dtail.eval.stability import collapse_check
from dtail.eval.tables import EXPERIMENTS, METHODS, THESIS, format_value, thesis_tables

__all__ = [
    "CURVE_BASE_SEED_OFFSET",
    "EVAL_SEEDS_PER_RUN",
    "EVAL_SEED_OFFSET",
    "EXPERIMENTS",
    "METHODS",
    "RESULT_FORMAT",
    "THESIS",
    "TRAIN_SEED_LIMIT",
    "AdaptationReport",
    "AggregateResult",
    "EvalResult",
    "MetricStats",
    "Policy",
    "PolicyLike",
    "aggregate",
    "check_train_seed",
    "collapse_check",
    "curve_base_seed",
    "eval_seed",
    "evaluate",
    "flatten_metrics",
    "format_value",
    "library_versions",
    "machine_info",
    "method_summary",
    "plot_embeddings_tsne",
    "plot_success_curves",
    "read_result",
    "source_summary",
    "thesis_tables",
    "to_jsonable",
    "validate_history",
    "write_result",
]

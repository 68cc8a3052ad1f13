"""Aggregate a Hydra multirun folder of ``result.json`` files into mean ± std tables.

``aggregate(folder)`` reads every ``result.json`` below ``folder`` (recursively), groups the
method entries by (experiment, method) and computes, across seeds, the mean and the sample
standard deviation (ddof = 1; 0 for a single seed) of every numeric metric, nested dicts
flattened with dots (``source_before.success_rate``). Success rates are also given in percent
(``source_before.success_pct``). Domain- and task-adaptation results (chapters 3 and 4)
also give Tables 3.3 and 4.3 (`protocol_tables`: returns pooled over every episode of every
seed, success mean ± std over seeds). Command line::

    python -m dtail.eval.aggregate FOLDER [--out results.md] [--json aggregate.json]
        [--update-docs docs/results.md]

``--update-docs`` rewrites the generated block of a page with every thesis table the folder
has rows for (`dtail.eval.aggregate.docs`).

A result file is ``{"experiment", "seed", "methods": {method: entry}, ...}`` (the shape
`dtail.eval.method_summary` / `dtail.eval.source_summary` produce); files written by
`dtail.eval.write_result` keep the methods under ``"metrics"``, which is read the same way.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dtail.eval.aggregate.docs import tables_report, update_docs
from dtail.eval.aggregate.protocols import protocol_rows, protocol_tables
from dtail.eval.results import read_result
from dtail.eval.tables import METHODS, base_method, experiment_key, thesis_tables

__all__ = [
    "AggregateResult",
    "MetricStats",
    "aggregate",
    "flatten_metrics",
    "main",
    "protocol_rows",
    "protocol_tables",
    "tables_report",
    "update_docs",
]

#: Subtrees and leaves of a method entry that are not metrics.
_NOT_METRICS = frozenset({"physics", "config", "seed", "seeds", "deterministic"})
#: Metrics listed first in `AggregateResult.to_markdown` (the thesis's quantities).
_HEADLINE = (
    "source_before.success_pct",
    "source.success_pct",
    "source_after.success_pct",
    "target_before.success_pct",
    "target_after.success_pct",
    "deterioration_pp",
    "seconds_per_10k_steps",
    "wall_time_s",
    "env_steps",
)


def flatten_metrics(entry: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """The numeric leaves of ``entry`` keyed by dotted path; lists, strings, bools skipped.

    Every ``….success_rate`` also yields ``….success_pct`` (× 100).
    """
    flat: dict[str, float] = {}
    for key, value in entry.items():
        if key in _NOT_METRICS:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_metrics(value, prefix=f"{name}."))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            flat[name] = float(value)
            if key == "success_rate":
                flat[f"{prefix}success_pct"] = 100.0 * float(value)
    return flat


@dataclass(frozen=True)
class MetricStats:
    """One metric across seeds.

    Attributes:
        mean: the mean over seeds (NaN-free values only).
        std: the sample standard deviation (ddof = 1), 0 for one value.
        n: how many seeds had the metric.
        values: the per-seed values, in seed order.
    """

    mean: float
    std: float
    n: int
    values: tuple[float, ...]

    @classmethod
    def of(cls, values: Sequence[float]) -> MetricStats:
        """Stats of ``values`` (non-finite values are dropped)."""
        kept = tuple(float(v) for v in values if math.isfinite(v))
        if not kept:
            return cls(math.nan, math.nan, 0, ())
        arr = np.asarray(kept)
        std = float(arr.std(ddof=1)) if len(kept) > 1 else 0.0
        return cls(float(arr.mean()), std, len(kept), kept)

    def pair(self) -> tuple[float, float]:
        """``(mean, std)``."""
        return (self.mean, self.std)

    def __str__(self) -> str:
        if self.n == 0:
            return "—"
        magnitude = abs(self.mean)
        digits = 1 if magnitude >= 1 or magnitude == 0 else 3
        seeds = "seed" if self.n == 1 else "seeds"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f} ({self.n} {seeds})"


@dataclass(frozen=True)
class AggregateResult:
    """Mean ± std across seeds per (experiment, method) of a multirun folder.

    Attributes:
        folder: the folder that was read.
        files: the ``result.json`` files, sorted.
        seeds: (experiment, method) → the seeds found, sorted.
        metrics: (experiment, method) → metric → `MetricStats`, metrics in display order.
    """

    folder: Path
    files: tuple[Path, ...]
    seeds: dict[tuple[str, str], tuple[int, ...]]
    metrics: dict[tuple[str, str], dict[str, MetricStats]]

    def experiments(self) -> list[str]:
        """The experiments found, sorted."""
        return sorted({experiment for experiment, _ in self.metrics})

    def methods(self, experiment: str) -> list[str]:
        """The methods of ``experiment``: the thesis's methods first, then the others sorted."""
        found = {m for e, m in self.metrics if e == experiment}
        return [m for m in METHODS if m in found] + sorted(found - set(METHODS))

    def get(self, experiment: str, method: str, metric: str) -> MetricStats | None:
        """The stats of one metric, or ``None`` where it was not recorded."""
        return self.metrics.get((experiment, method), {}).get(metric)

    def to_markdown(self) -> str:
        """One table per experiment: metrics as rows, methods as columns,
        cells ``mean ± std (n seeds)``; success rates are shown in percent."""
        out = [f"Aggregated from {len(self.files)} result files under `{self.folder}`.", ""]
        for experiment in self.experiments():
            methods = self.methods(experiment)
            names: list[str] = []
            for method in methods:
                for name in self.metrics[(experiment, method)]:
                    if name not in names and not name.endswith(".success_rate"):
                        names.append(name)
            out += [
                f"## {experiment}",
                "",
                "| metric | " + " | ".join(methods) + " |",
                "|---|" + "---|" * len(methods),
            ]
            for name in names:
                cells = [str(self.get(experiment, m, name) or "—") for m in methods]
                out.append(f"| {name} | " + " | ".join(cells) + " |")
            seeds = sorted({s for m in methods for s in self.seeds[(experiment, m)]})
            out += ["", f"Seeds: {', '.join(map(str, seeds))}.", ""]
        return "\n".join(out)

    def thesis_rows(self) -> list[dict[str, Any]]:
        """Rows for `dtail.eval.thesis_tables` (experiments and methods of the thesis only)."""
        rows: list[dict[str, Any]] = []
        for (experiment, method), metrics in self.metrics.items():
            key = experiment_key(experiment)
            if key is None or base_method(method) not in METHODS:
                continue
            source = metrics.get("source_before.success_pct") or metrics.get("source.success_pct")
            row: dict[str, Any] = {"experiment": key, "method": method}
            for name, stats in (
                ("source_before", source),
                ("target_after", metrics.get("target_after.success_pct")),
                ("deterioration_pp", metrics.get("deterioration_pp")),
                ("seconds_per_10k_steps", metrics.get("seconds_per_10k_steps")),
            ):
                row[name] = None if stats is None or stats.n == 0 else stats.pair()
            rows.append(row)
        return rows

    def thesis_tables(self) -> str:
        """Tables 5.3–5.6 (`dtail.eval.thesis_tables`) from the aggregated means ± stds."""
        return thesis_tables(self.thesis_rows())

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able summary: ``{experiment: {method: {"seeds", "metrics": {name:
        {"mean", "std", "n", "values"}}}}}``."""
        out: dict[str, Any] = {"folder": str(self.folder), "files": [str(f) for f in self.files]}
        experiments: dict[str, Any] = {}
        for (experiment, method), metrics in self.metrics.items():
            experiments.setdefault(experiment, {})[method] = {
                "seeds": list(self.seeds[(experiment, method)]),
                "metrics": {
                    name: {
                        "mean": s.mean if s.n else None,
                        "std": s.std if s.n else None,
                        "n": s.n,
                        "values": list(s.values),
                    }
                    for name, s in metrics.items()
                },
            }
        out["experiments"] = experiments
        return out


def _methods_of(data: Mapping[str, Any], path: Path) -> Mapping[str, Any]:
    if isinstance(data.get("methods"), Mapping):
        return data["methods"]
    metrics = data.get("metrics")
    if isinstance(metrics, Mapping):
        if isinstance(metrics.get("methods"), Mapping):
            return metrics["methods"]
        if metrics and all(isinstance(v, Mapping) for v in metrics.values()):
            return metrics
        return {"(all)": metrics}
    raise ValueError(f"{path}: a result file needs a 'methods' (or 'metrics') object")


def _seed_of(data: Mapping[str, Any], path: Path) -> int:
    seed = data.get("seed")
    if seed is None:
        seeds = data.get("seeds")
        if isinstance(seeds, list) and len(seeds) == 1:
            seed = seeds[0]
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"{path}: a result file needs an integer 'seed', got {seed!r}")
    return seed


def aggregate(folder: str | Path) -> AggregateResult:
    """Read every ``result.json`` under ``folder`` and aggregate across seeds.

    Files of one experiment and seed pool their methods (runs of different rows made
    apart, copied into one folder).

    Raises:
        FileNotFoundError: ``folder`` does not exist or holds no ``result.json``.
        ValueError: a file without ``experiment`` / ``seed`` / ``methods``, or two files
            with the same method of the same experiment and seed (both named).
    """
    root = Path(folder)
    if not root.is_dir():
        raise FileNotFoundError(f"aggregate: {root} is not a folder")
    files = tuple(sorted(root.rglob("result.json")))
    if not files:
        raise FileNotFoundError(f"aggregate: no result.json under {root}")
    per_seed: dict[tuple[str, str], dict[int, dict[str, float]]] = {}
    origin: dict[tuple[str, int, str], Path] = {}
    for path in files:
        data = read_result(path)
        experiment = data.get("experiment")
        if not isinstance(experiment, str) or not experiment:
            raise ValueError(f"{path}: a result file needs an 'experiment' name")
        seed = _seed_of(data, path)
        for method, entry in _methods_of(data, path).items():
            if not isinstance(entry, Mapping):
                raise ValueError(f"{path}: method {method!r} must map to an object")
            # runs of different methods of one (experiment, seed) pool; the same method twice
            # is ambiguous
            key = (experiment, seed, str(method))
            if key in origin:
                raise ValueError(
                    f"aggregate: {origin[key]} and {path} both hold experiment "
                    f"{experiment!r} seed {seed}, method {str(method)!r}"
                )
            origin[key] = path
            per_seed.setdefault((experiment, str(method)), {})[seed] = flatten_metrics(entry)
    seeds: dict[tuple[str, str], tuple[int, ...]] = {}
    metrics: dict[tuple[str, str], dict[str, MetricStats]] = {}
    for group in sorted(per_seed):
        by_seed = dict(sorted(per_seed[group].items()))
        seeds[group] = tuple(by_seed)
        names: list[str] = []
        for flat in by_seed.values():
            names += [n for n in flat if n not in names]
        names.sort(key=lambda n: _HEADLINE.index(n) if n in _HEADLINE else len(_HEADLINE))
        metrics[group] = {
            n: MetricStats.of([flat[n] for flat in by_seed.values() if n in flat]) for n in names
        }
    return AggregateResult(folder=root, files=files, seeds=seeds, metrics=metrics)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dtail.eval.aggregate FOLDER [--out results.md] [--json aggregate.json]``."""
    import json

    parser = argparse.ArgumentParser(
        prog="python -m dtail.eval.aggregate",
        description="Aggregate the result.json files of a Hydra multirun folder into "
        "mean ± std tables (and the thesis's Tables 5.3-5.6).",
    )
    parser.add_argument("folder", type=Path, help="the multirun folder (searched recursively)")
    parser.add_argument("--out", type=Path, help="write the Markdown here instead of stdout")
    parser.add_argument("--json", type=Path, help="also write the aggregate as JSON here")
    parser.add_argument(
        "--update-docs",
        type=Path,
        metavar="PAGE",
        help="rewrite the generated tables block of this Markdown page (docs/results.md)",
    )
    args = parser.parse_args(argv)
    try:
        result = aggregate(args.folder)
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    text = result.to_markdown()
    if result.thesis_rows():
        text += "\n## Thesis tables\n\n" + result.thesis_tables()
    try:
        chapters_3_4 = protocol_tables(args.folder)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    if chapters_3_4:
        text += "\n## Tables 3.3 / 4.3\n\n" + chapters_3_4
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    else:
        print(text, end="")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result.to_dict(), indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    if args.update_docs is not None:
        try:
            update_docs(args.update_docs, tables_report(args.folder))
        except (FileNotFoundError, ValueError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        print(f"updated {args.update_docs}")
    return 0

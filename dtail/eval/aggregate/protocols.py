"""Tables 3.3 and 4.3 over the seeds of a multirun of the chapter-3/4 protocols
(`dtail.experiments.protocols`).

`protocol_rows(folder)` reads every domain- / task-adaptation ``result.json`` below
``folder`` and gives, per (experiment, method), the return over every evaluation episode of
every seed (mean ± std, pooled — the thesis's figures are a mean ± std over episodes) and the
success in percent (mean ± sample std over seeds; one seed: its value). The points of a sweep
(config key `variant`) are rows of their own, ``"<method> [<variant>]"``. `protocol_tables`
renders them with `dtail.eval.tables.table_3_3` / `table_4_3`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dtail.eval.results import read_result
from dtail.eval.tables import (
    DOMAIN_METHODS,
    TASK_METHODS,
    base_method,
    table_3_3,
    table_4_3,
)

__all__ = ["PROTOCOL_EVAL_KEY", "protocol_rows", "protocol_tables", "seed_lines"]

#: Protocol → the entry key of the evaluation its table reports.
PROTOCOL_EVAL_KEY: dict[str, str] = {"domain_adaptation": "learner", "task_adaptation": "target"}
_TABLES = {"domain_adaptation": DOMAIN_METHODS, "task_adaptation": TASK_METHODS}


def protocol_rows(folder: str | Path) -> dict[str, list[dict[str, Any]]]:
    """Protocol → table rows (``{"experiment", "method", "return", "success", "seeds",
    "episodes"}``) from the result files under `folder`; methods that are not rows of the
    thesis tables are left out (an experiment the thesis does not have is a column of its
    own).

    Raises:
        ValueError: a protocol result whose method entry has no evaluation; two files with
            the same method of the same column and seed.
    """
    found: dict[tuple[str, str, str], dict[int, Mapping[str, Any]]] = {}
    origin: dict[tuple[str, str, str, int], Path] = {}
    for path in sorted(Path(folder).rglob("result.json")):
        data = read_result(path)
        metrics = data.get("metrics")
        if not isinstance(metrics, Mapping):
            continue
        protocol = metrics.get("protocol")
        if protocol not in PROTOCOL_EVAL_KEY:
            continue
        config = data.get("config")
        given = (
            config.get("table_experiment") or config.get("experiment_name")
            if isinstance(config, Mapping)
            else None
        )
        column = str(given or data.get("experiment"))
        seed = data.get("seed")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ValueError(f"{path}: a result file needs an integer 'seed', got {seed!r}")
        for method, entry in (metrics.get("methods") or {}).items():
            res = entry.get(PROTOCOL_EVAL_KEY[protocol]) if isinstance(entry, Mapping) else None
            if not isinstance(res, Mapping) or "returns" not in res:
                raise ValueError(
                    f"{path}: method {method!r} has no {PROTOCOL_EVAL_KEY[protocol]!r} evaluation"
                )
            key = (protocol, column, str(method), int(seed))
            if key in origin:
                raise ValueError(
                    f"{origin[key]} and {path} both hold {column!r} seed {seed}, "
                    f"method {str(method)!r}"
                )
            origin[key] = path
            found.setdefault((protocol, column, str(method)), {})[int(seed)] = res
    rows: dict[str, list[dict[str, Any]]] = {}
    for (protocol, column, method), by_seed in sorted(found.items()):
        names = _TABLES[protocol]
        if base_method(method) not in names:
            continue
        runs = [by_seed[s] for s in sorted(by_seed)]
        returns = np.concatenate([np.asarray(r["returns"], dtype=np.float64) for r in runs])
        success = np.asarray([100.0 * float(r["success_rate"]) for r in runs])
        rows.setdefault(protocol, []).append(
            {
                "experiment": column,
                "method": method,
                "return": (float(returns.mean()), float(returns.std())),
                "success": (
                    float(success[0])
                    if len(success) == 1
                    else (float(success.mean()), float(success.std(ddof=1)))
                ),
                "seeds": sorted(by_seed),
                "episodes": int(returns.size),
            }
        )
    return rows


def protocol_tables(folder: str | Path) -> str:
    """Markdown for Tables 3.3 and 4.3 from the protocol results under `folder` ("" when
    there are none), each followed by the seeds of its rows."""
    out: list[str] = []
    for protocol, render in (("domain_adaptation", table_3_3), ("task_adaptation", table_4_3)):
        rows = protocol_rows(folder).get(protocol)
        if not rows:
            continue
        out.append(render(rows))
        out += seed_lines(
            [
                (r["experiment"], r["method"], f"seeds {r['seeds']}, {r['episodes']} episodes")
                for r in rows
            ]
        )
        out.append("")
    return "\n".join(out)


def seed_lines(rows: list[tuple[str, str, str]]) -> list[str]:
    """Markdown bullets saying what each row of a table pools: one bullet per experiment
    whose rows all pool the same (``"- exp: seeds [0, 1, 2], 300 episodes (every row)"``),
    else one per row."""
    by_experiment: dict[str, list[tuple[str, str]]] = {}
    for experiment, method, what in rows:
        by_experiment.setdefault(experiment, []).append((method, what))
    out = []
    for experiment, entries in by_experiment.items():
        if len({what for _, what in entries}) == 1:
            out.append(f"- {experiment}: {entries[0][1]} (every row)")
        else:
            out += [f"- {experiment} / {method}: {what}" for method, what in entries]
    return out

"""Markdown tables in the layout of the thesis's Tables 5.3–5.6 (DESIGN §5).

`thesis_tables(rows)` renders four tables — source success before adaptation (5.3), target
success after adaptation (5.4), source deterioration (5.5) and adaptation time (5.6) — with
one column per experiment (Pendulum→CartPole, WindowOpen→WindowClose, Door→Hammer) and one
row per method. Each cell shows our figure, ``"97.0 ± 1.2"`` for a (mean, std) pair, with the
thesis figure in brackets where the thesis has one; a missing figure is ``"—"``. The thesis
figures live in `THESIS`, the only place they are written down in code.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "EXPERIMENTS",
    "METHODS",
    "ORACLE_SUFFIX",
    "TABLES",
    "THESIS",
    "experiment_key",
    "format_value",
    "thesis_tables",
]

#: Experiment key → column header, in column order.
EXPERIMENTS: dict[str, str] = {
    "pendulum_cartpole": "Pendulum→CartPole",
    "windowopen_windowclose": "WindowOpen→WindowClose",
    "door_hammer": "Door→Hammer",
}

#: Methods, in row order. A method whose reported policy was chosen by the true success
#: appears as ``method + ORACLE_SUFFIX`` (DESIGN §4.4), a row of its own.
METHODS: tuple[str, ...] = (
    "DTAIL-GAN",
    "DTAIL-GAN (thesis)",
    "DTAIL-GAN + fine-tuning",
    "GAIL + fine-tuning",
    "BC",
    "BC + fine-tuning",
    "BC (joint)",
    "PPO + fine-tuning",
    "PPO",
)
ORACLE_SUFFIX = " [oracle selection]"

#: Table id → (row key read from the input rows, title, methods shown).
TABLES: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "5.3": ("source_before", "Source-task success before adaptation (%)", METHODS),
    "5.4": ("target_after", "Target-task success after adaptation (%)", METHODS[:-1]),
    "5.5": (
        "deterioration_pp",
        "Source-task deterioration after adaptation (percentage points, before − after)",
        METHODS[:-1],
    ),
    "5.6": (
        "seconds_per_10k_steps",
        "Adaptation time: ours in seconds per 10,000 env steps on this machine "
        "[thesis: seconds per epoch on a GTX 1080 Ti]",
        tuple(m for m in METHODS[:-1] if not m.startswith("BC")),
    ),
}

#: The thesis's figures (DESIGN §5): table → method → experiment → value.
THESIS: dict[str, dict[str, dict[str, float]]] = {
    "5.3": {
        "DTAIL-GAN": {"pendulum_cartpole": 100, "windowopen_windowclose": 94, "door_hammer": 87},
        "PPO": {"pendulum_cartpole": 100, "windowopen_windowclose": 97, "door_hammer": 91},
    },
    "5.4": {
        "DTAIL-GAN": {"pendulum_cartpole": 100, "windowopen_windowclose": 83, "door_hammer": 82},
    },
    "5.5": {
        "DTAIL-GAN": {"pendulum_cartpole": 18, "windowopen_windowclose": 32, "door_hammer": 44},
    },
    "5.6": {
        "DTAIL-GAN": {"pendulum_cartpole": 87, "windowopen_windowclose": 164, "door_hammer": 503},
    },
}

MISSING = "—"

Value = float | Sequence[float] | None


def experiment_key(name: str) -> str | None:
    """The `EXPERIMENTS` key of an experiment name, or ``None`` if it is none of them.

    Accepts the key itself or a config name with a ``dtail_`` prefix
    (``"dtail_pendulum_cartpole"`` → ``"pendulum_cartpole"``).
    """
    key = name.removeprefix("dtail_")
    return key if key in EXPERIMENTS else None


def _number(value: Any, what: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{what}: expected a number, got {value!r}")
    as_float = float(value)
    return as_float if math.isfinite(as_float) else None


def format_value(value: Value, *, digits: int = 1, what: str = "value") -> str:
    """``97.0`` for a number, ``97.0 ± 1.2`` for a (mean, std) pair, ``—`` for missing/NaN.

    Raises:
        ValueError: anything else (names ``what``).
    """
    to_list = getattr(value, "tolist", None)
    if callable(to_list):  # NumPy scalars and arrays
        value = to_list()
    if isinstance(value, Sequence) and not isinstance(value, str):
        if len(value) != 2:
            raise ValueError(f"{what}: expected a number or a (mean, std) pair, got {value!r}")
        mean, std = _number(value[0], what), _number(value[1], what)
        if mean is None:
            return MISSING
        if std is None:
            return f"{mean:.{digits}f}"
        return f"{mean:.{digits}f} ± {std:.{digits}f}"
    number = _number(value, what)
    return MISSING if number is None else f"{number:.{digits}f}"


def _thesis_figure(value: float) -> str:
    return f"{value:g}"


def _cell(ours: Value, thesis: float | None, *, what: str, suffix: str = "") -> str:
    text = format_value(ours, what=what)
    if text != MISSING:
        text += suffix
    if thesis is not None:
        text += f" [{_thesis_figure(thesis)}]"
    return text


def _index_rows(rows: Iterable[Mapping[str, Any]]) -> dict[tuple[str, str], Mapping[str, Any]]:
    indexed: dict[tuple[str, str], Mapping[str, Any]] = {}
    for i, row in enumerate(rows):
        for key in ("experiment", "method"):
            if key not in row:
                raise ValueError(f"thesis_tables: row {i} has no {key!r} key: {dict(row)!r}")
        experiment = experiment_key(str(row["experiment"]))
        if experiment is None:
            raise ValueError(
                f"thesis_tables: row {i} has experiment {row['experiment']!r}; "
                f"expected one of {list(EXPERIMENTS)}"
            )
        method = row["method"]
        if method.removesuffix(ORACLE_SUFFIX) not in METHODS:
            raise ValueError(
                f"thesis_tables: row {i} has method {method!r}; expected one of {list(METHODS)}"
            )
        if (experiment, method) in indexed:
            raise ValueError(f"thesis_tables: two rows for ({experiment!r}, {method!r})")
        indexed[(experiment, method)] = row
    return indexed


def thesis_tables(rows: Iterable[Mapping[str, Any]]) -> str:
    """Markdown for Tables 5.3, 5.4, 5.5 and 5.6, ours with the thesis in brackets.

    Args:
        rows: dicts ``{"experiment": "pendulum_cartpole" | "windowopen_windowclose" |
            "door_hammer" (a ``dtail_`` prefix is accepted), "method": one of `METHODS`,
            "source_before": %, "target_after": %, "deterioration_pp": pp,
            "seconds_per_10k_steps": s}``; each value a number, a (mean, std) pair or
            missing. ``"seconds_per_epoch"`` is shown (marked "s/epoch") where a row has no
            ``"seconds_per_10k_steps"``.

    Raises:
        ValueError: unknown experiment or method, two rows for one (experiment, method),
            a value that is neither a number nor a (mean, std) pair.
    """
    indexed = _index_rows(rows)
    out: list[str] = []
    for table, (key, title, methods) in TABLES.items():
        out += [
            f"### Table {table} — {title}",
            "",
            "| Method | " + " | ".join(EXPERIMENTS.values()) + " |",
            "|---|" + "---|" * len(EXPERIMENTS),
        ]
        shown = [m for m in methods if m in THESIS.get(table, {})]
        for m in methods:
            for label in (m, m + ORACLE_SUFFIX):
                if label not in shown and any(k[1] == label for k in indexed):
                    shown.append(label)
        shown.sort(key=lambda m: METHODS.index(m.removesuffix(ORACLE_SUFFIX)))
        for method in shown:
            cells = []
            for experiment in EXPERIMENTS:
                row = indexed.get((experiment, method), {})
                base = method.removesuffix(ORACLE_SUFFIX).removesuffix(" (thesis)")
                thesis = THESIS.get(table, {}).get(base, {}).get(experiment)
                what = f"{experiment} / {method} / {key}"
                value, suffix = row.get(key), ""
                if key == "seconds_per_10k_steps" and value is None:
                    value = row.get("seconds_per_epoch")
                    suffix = " s/epoch" if value is not None else ""
                cells.append(_cell(value, thesis, what=what, suffix=suffix))
            out.append(f"| {method} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(
        "Ours: mean ± std over seeds (deterministic evaluation episodes on held-out seeds, "
        "docs/evaluation.md); [thesis figure]; — not measured. Rows marked"
        f"{ORACLE_SUFFIX} chose their policy by the true success: an oracle, not an "
        "imitation result. BC and BC (joint) keep one network per task / train on both "
        "tasks at once, so their deterioration is 0 by construction."
    )
    return "\n".join(out) + "\n"

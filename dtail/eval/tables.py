"""Markdown tables in the layout of the thesis's Tables 5.3–5.6, 3.3 and 4.3 (DESIGN §5).

`thesis_tables(rows)` renders four tables — source success before adaptation (5.3), target
success after adaptation (5.4), source deterioration (5.5) and adaptation time (5.6) — with
one column per experiment (Pendulum→CartPole, WindowOpen→WindowClose, Door→Hammer) and one
row per method. Each cell shows our figure, ``"97.0 ± 1.2"`` for a (mean, std) pair, with the
thesis figure in brackets where the thesis has one; a missing figure is ``"—"``. The thesis
figures live in `THESIS`, the only place they are written down in code.

`table_3_3(rows)` (domain adaptation: learner-domain return, one column per pair of
domains) and `table_4_3(rows)` (task adaptation: target success and return) do the same for
chapters 3 and 4 (`dtail.experiments.protocols`); their thesis figures live in
`PROTOCOL_THESIS`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "ADROIT_DOMAIN_EXPERIMENTS",
    "DOMAIN_EXPERIMENTS",
    "DOMAIN_METHODS",
    "EXPERIMENTS",
    "METHODS",
    "ORACLE_SUFFIX",
    "PROTOCOL_GOALS",
    "PROTOCOL_THESIS",
    "TABLES",
    "TASK_EXPERIMENTS",
    "TASK_METHODS",
    "THESIS",
    "base_method",
    "entry_label",
    "experiment_key",
    "format_value",
    "table_3_3",
    "table_4_3",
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


def base_method(label: str) -> str:
    """The method of a table row's label: the label without `ORACLE_SUFFIX` and without a
    trailing ``" [<variant>]"`` (a sweep point, e.g. ``"DAIL-GAN [lam=0.1]"``)."""
    base = label.removesuffix(ORACLE_SUFFIX)
    if base.endswith("]") and " [" in base:
        base = base[: base.rindex(" [")]
    return base


def entry_label(method: str, entry: Mapping[str, Any], variant: object = None) -> str:
    """The row name of an entry: ``method``, ``"method [variant]"`` for a sweep point
    (config key `variant`, as the config holds it; None or empty: no label), then
    `ORACLE_SUFFIX` when its reported policy was chosen by the true success (DESIGN §4.4)."""
    label = f"{method} [{variant}]" if variant else method
    return label + ORACLE_SUFFIX if entry.get("selection") == "oracle" else label


def _shown(
    indexed: Mapping[tuple[str, str], Mapping[str, Any]],
    methods: Sequence[str],
    thesis: Mapping[str, Any],
) -> list[str]:
    """The rows of a table: its methods in order, each followed by its measured variants and
    oracle rows (sorted); a method the thesis has a figure for is shown even unmeasured."""
    shown: list[str] = []
    for m in methods:
        measured = sorted({label for _, label in indexed if base_method(label) == m})
        if m in thesis and m not in measured:
            shown.append(m)
        shown += measured
    return shown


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
        if base_method(method) not in METHODS:
            raise ValueError(
                f"thesis_tables: row {i} has method {method!r}; expected one of {list(METHODS)} "
                "(optionally followed by ' [<variant>]')"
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
        for method in _shown(indexed, methods, THESIS.get(table, {})):
            cells = []
            for experiment in EXPERIMENTS:
                row = indexed.get((experiment, method), {})
                base = base_method(method).removesuffix(" (thesis)")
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


# -- chapters 3 and 4: Tables 3.3 and 4.3 (dtail.experiments.protocols) ------------------

#: Table 3.3's experiments (domain adaptation, expert domain → learner domain), in column order.
DOMAIN_EXPERIMENTS: dict[str, str] = {
    "dail_pendulum_acrobot": "Pendulum→Acrobot",
    "dail_pendulum_cartpole": "Pendulum→CartPole",
    "dail_acrobot_cartpole": "Acrobot→CartPole",
}
#: Table 3.4's experiments (domain adaptation within an Adroit task: the same task in
#: changed physics), in column order. `table_3_3` renders their rows as Table 3.4.
ADROIT_DOMAIN_EXPERIMENTS: dict[str, str] = {
    "dail_door_friction4": "Door→Door (friction 4)",
    "dail_hammer_mass1": "Hammer→Hammer (mass 1)",
}
#: Table 3.3's rows. GAMA-PA: `dtail.baselines.GAMAPA` (zero-shot through maps learned on a
#: scripted alignment task set); GAIL and BC
#: run only where both domains have the same spaces, which none of these three pairs has;
#: "DAIL-GAN (untrained D)" is our control (D never trained: a constant positive reward).
DOMAIN_METHODS: tuple[str, ...] = (
    "DAIL-GAN",
    "DAIL-GAN (thesis)",
    "DAIL-GAN (untrained D)",
    "DAIL-GAN (ending only)",
    "GAMA-PA",
    "GAIL",
    "BC",
    "TRPO",
)
#: Table 4.3's experiments (task adaptation, source task → target task), in column order.
TASK_EXPERIMENTS: dict[str, str] = {
    "tail_pendulum_cartpole": "Pendulum→CartPole",
    "tail_windowopen_windowclose": "WindowOpen→WindowClose",
    "tail_door_hammer": "Door→Hammer",
}
#: Table 4.3's rows. NFQI + TA-TL is `dtail.baselines.NFQITATL` (RL transfer on the true
#: reward); "TAIL-GAN (untrained D)" is our control (no discriminator trained: a constant
#: positive reward).
TASK_METHODS: tuple[str, ...] = (
    "TAIL-GAN",
    "TAIL-GAN (literal)",
    "TAIL-GAN (untrained D)",
    "TAIL-GAN (ending only)",
    "PPO + fine-tuning",
    "BC",
    "NFQI + TA-TL",
)

Figure = float | tuple[float, float]

#: The thesis's figures of Tables 3.3 and 4.3 (DESIGN §5): table → method → experiment →
#: a number or a (mean, std) pair. "4.3" holds the target success (%), "4.3 return" the
#: target return.
PROTOCOL_THESIS: dict[str, dict[str, dict[str, Figure]]] = {
    "3.3": {
        "DAIL-GAN": {
            "dail_pendulum_acrobot": (-83.31, 32.61),
            "dail_pendulum_cartpole": (289.74, 171.21),
            "dail_acrobot_cartpole": (153.86, 81.79),
        },
        "GAMA-PA": {
            "dail_pendulum_acrobot": (-386.31, 49.20),
            "dail_pendulum_cartpole": (144.03, 89.09),
            "dail_acrobot_cartpole": (93.05, 88.97),
        },
        "TRPO": {
            "dail_pendulum_acrobot": (-63.18, 7.05),
            "dail_pendulum_cartpole": (497.13, 28.56),
            "dail_acrobot_cartpole": (497.13, 28.56),
        },
    },
    "3.4": {
        "DAIL-GAN": {"dail_door_friction4": (-33.51, 8.87), "dail_hammer_mass1": (-78.84, 19.28)},
        "GAMA-PA": {"dail_door_friction4": (-65.19, 0.77), "dail_hammer_mass1": (-252.52, 4.91)},
        "TRPO": {
            "dail_door_friction4": (2449.06, 1175.25),
            "dail_hammer_mass1": (17030.25, 4357.23),
        },
    },
    "4.3": {
        "TAIL-GAN": {
            "tail_pendulum_cartpole": 100,
            "tail_windowopen_windowclose": 85,
            "tail_door_hammer": 80,
        },
        "PPO + fine-tuning": {
            "tail_pendulum_cartpole": 100,
            "tail_windowopen_windowclose": 82,
            "tail_door_hammer": 76,
        },
        "NFQI + TA-TL": {
            "tail_pendulum_cartpole": 100,
            "tail_windowopen_windowclose": 77,
            "tail_door_hammer": 70,
        },
    },
    "4.3 return": {
        "TAIL-GAN": {
            "tail_pendulum_cartpole": 500.0,
            "tail_windowopen_windowclose": (2473.1, 619.1),
            "tail_door_hammer": (3351.7, 1957.3),
        },
        "NFQI + TA-TL": {
            "tail_pendulum_cartpole": 500.0,
            "tail_windowopen_windowclose": 1457.5,
            "tail_door_hammer": 2840.4,
        },
    },
}

#: The goals of issue 12 (ours must reach them), per table and experiment.
PROTOCOL_GOALS: dict[str, str] = {
    "3.3": "DAIL-GAN return ≥ −70 / ≥ 450 / ≥ 450",
    "3.4": "DAIL-GAN success ≥ 50 % on both shifts (issue 14)",
    "4.3": "TAIL-GAN target success 100 / ≥ 95 / ≥ 90 %",
}


def _figure_text(value: Figure) -> str:
    if isinstance(value, tuple):
        return f"{value[0]:g} ± {value[1]:g}"
    return f"{value:g}"


def _protocol_index(
    rows: Iterable[Mapping[str, Any]],
    experiments: Mapping[str, str],
    methods: Sequence[str],
    table: str,
) -> dict[tuple[str, str], Mapping[str, Any]]:
    indexed: dict[tuple[str, str], Mapping[str, Any]] = {}
    for i, row in enumerate(rows):
        for key in ("experiment", "method"):
            if key not in row:
                raise ValueError(f"table {table}: row {i} has no {key!r} key: {dict(row)!r}")
        experiment, method = str(row["experiment"]), str(row["method"])
        if not experiment:
            raise ValueError(f"table {table}: row {i} has an empty experiment name")
        if base_method(method) not in methods:
            raise ValueError(
                f"table {table}: row {i} has method {method!r}; expected one of {list(methods)} "
                "(optionally followed by ' [<variant>]')"
            )
        if (experiment, method) in indexed:
            raise ValueError(f"table {table}: two rows for ({experiment!r}, {method!r})")
        indexed[(experiment, method)] = row
    return indexed


def _columns(
    indexed: Mapping[tuple[str, str], Mapping[str, Any]], experiments: Mapping[str, str]
) -> dict[str, str]:
    """The thesis's columns, then a column per other experiment of the rows (a pair of
    domains or tasks the thesis does not have), headed by its name."""
    extra = {e: e for e, _ in indexed if e not in experiments}
    return {**experiments, **extra}


def _protocol_table(
    indexed: Mapping[tuple[str, str], Mapping[str, Any]],
    *,
    table: str,
    thesis_key: str,
    title: str,
    value_key: str,
    experiments: Mapping[str, str],
    methods: Sequence[str],
) -> list[str]:
    thesis = PROTOCOL_THESIS.get(thesis_key, {})
    out = [
        f"### Table {table} — {title}",
        "",
        "| Method | " + " | ".join(experiments.values()) + " |",
        "|---|" + "---|" * len(experiments),
    ]
    for method in _shown(indexed, methods, thesis):
        figures = thesis.get(base_method(method).removesuffix(" (thesis)"), {})
        cells = []
        for experiment in experiments:
            row = indexed.get((experiment, method), {})
            text = format_value(row.get(value_key), what=f"{experiment} / {method} / {value_key}")
            if experiment in figures:
                text += f" [{_figure_text(figures[experiment])}]"
            cells.append(text)
        out.append(f"| {method} | " + " | ".join(cells) + " |")
    return [*out, ""]


def table_3_3(rows: Iterable[Mapping[str, Any]]) -> str:
    """Markdown for Table 3.3 — the learner-domain return of domain adaptation, ours with
    the thesis in brackets — and, for the rows of `ADROIT_DOMAIN_EXPERIMENTS`, Table 3.4
    (the same within an Adroit task in changed physics).

    Args:
        rows: dicts ``{"experiment": a key of DOMAIN_EXPERIMENTS (another name is a column
            of its own, after the thesis's), "method": one of
            DOMAIN_METHODS (optionally followed by " [<variant>]" and ORACLE_SUFFIX),
            "return": (mean, std) or a number,
            "success": % (optional)}``.

    Raises:
        ValueError: an unknown method, two rows for one (experiment, method), a value that
            is neither a number nor a (mean, std) pair.
    """
    rows = list(rows)
    adroit = [r for r in rows if str(r.get("experiment")) in ADROIT_DOMAIN_EXPERIMENTS]
    others = [r for r in rows if str(r.get("experiment")) not in ADROIT_DOMAIN_EXPERIMENTS]
    out: list[str] = []
    goals = []
    for table, part, experiments in (
        ("3.3", others, DOMAIN_EXPERIMENTS),
        ("3.4", adroit, ADROIT_DOMAIN_EXPERIMENTS),
    ):
        if not part and (table == "3.4" or adroit):  # an empty Table 3.3 still shows
            continue
        indexed = _protocol_index(part, experiments, DOMAIN_METHODS, table)
        columns = _columns(indexed, experiments)
        out += _protocol_table(
            indexed,
            table=table,
            thesis_key=table,
            title="Return in the learner domain (mean ± std over evaluation episodes)",
            value_key="return",
            experiments=columns,
            methods=DOMAIN_METHODS,
        )
        if any("success" in r and r["success"] is not None for r in indexed.values()):
            out += _protocol_table(
                indexed,
                table=f"{table} (success)",
                thesis_key=f"{table} success",
                title="Success in the learner domain (%; not in the thesis)",
                value_key="success",
                experiments=columns,
                methods=DOMAIN_METHODS,
            )
        goals.append(f"Goal (Table {table}): {PROTOCOL_GOALS[table]}.")
    out.append(
        "Ours: return mean ± std over every evaluation episode (deterministic, held-out "
        "seeds; pooled over the seeds of an aggregate), success % (mean ± std over seeds); "
        "[thesis figure]; — not measured. TRPO learns from the learner domain's true reward "
        "(the upper bound). Controls: DAIL-GAN (untrained D) is DAIL-GAN whose F, G and D are "
        "never trained (a near-constant reward, the absorbing state's logit 0); DAIL-GAN "
        "(ending only) keeps them at init while D's absorbing-state logit learns whether "
        "the expert's episodes end — what that knowledge alone earns. A DAIL-GAN row is "
        "worth what it adds over both. GAIL and BC imitate the expert-domain demonstrations in the "
        "learner domain as they are: they run only where the two domains have the same "
        "observation and action spaces, which no pair of Table 3.3 has and both of Table "
        "3.4 have. GAMA-PA is zero-shot: "
        "BC in the expert domain through state and action maps learned by adversarial MDP "
        "alignment on a scripted alignment task set (docs/baselines.md). " + " ".join(goals)
    )
    return "\n".join(out) + "\n"


def table_4_3(rows: Iterable[Mapping[str, Any]]) -> str:
    """Markdown for Table 4.3 — the target task's success (%) and return after task
    adaptation, ours with the thesis in brackets.

    Args:
        rows: dicts ``{"experiment": a key of TASK_EXPERIMENTS (another name is a column
            of its own), "method": one of
            TASK_METHODS (optionally followed by " [<variant>]" and ORACLE_SUFFIX),
            "success": % or (mean, std),
            "return": (mean, std) or a number}``.

    Raises:
        ValueError: as `table_3_3`.
    """
    indexed = _protocol_index(rows, TASK_EXPERIMENTS, TASK_METHODS, "4.3")
    columns = _columns(indexed, TASK_EXPERIMENTS)
    out = _protocol_table(
        indexed,
        table="4.3",
        thesis_key="4.3",
        title="Target-task success (%)",
        value_key="success",
        experiments=columns,
        methods=TASK_METHODS,
    )
    out += _protocol_table(
        indexed,
        table="4.3 (return)",
        thesis_key="4.3 return",
        title="Target-task return (mean ± std over evaluation episodes)",
        value_key="return",
        experiments=columns,
        methods=TASK_METHODS,
    )
    out.append(
        "Ours: success % (mean ± std over seeds), return mean ± std over every evaluation "
        "episode (deterministic, held-out seeds; pooled over the seeds of an aggregate); "
        "[thesis figure]; — not measured. Controls: TAIL-GAN (untrained D) is TAIL-GAN whose "
        "networks are never trained (a near-constant reward, the absorbing state's logit "
        "0); TAIL-GAN (ending only) keeps them at init while the absorbing-state logits "
        "learn whether the demonstrations' episodes end. PPO + fine-tuning learns "
        "from the true rewards; so does NFQI + TA-TL (NFQI on the source, Target-Apprentice "
        "transfer guiding NFQI on the target's true reward; no demonstrations). Compare on "
        "success: the "
        "thesis's Hammer returns are on inconsistent scales between tables. "
        f"Goal (issue 12): {PROTOCOL_GOALS['4.3']}."
    )
    return "\n".join(out) + "\n"

"""The seed convention that keeps evaluation episodes disjoint from training episodes.

This is the one place the convention is defined (docs/evaluation.md):

- training, demonstration collection and anything else that learns uses seeds in
  ``[0, TRAIN_SEED_LIMIT)`` = ``[0, 1_000_000)``;
- evaluation episode ``i`` of a run with base seed ``seed`` is reset with
  ``eval_seed(seed, i) = EVAL_SEED_OFFSET + EVAL_SEEDS_PER_RUN * seed + i``
  = ``1_000_000 + 10_000 * seed + i``, for ``0 <= i < 10_000``.

So every evaluation seed is ≥ 1_000_000, two base seeds never share an evaluation episode,
and no evaluation episode reuses a training seed.

The final evaluation of an experiment with seed ``s`` uses base seed ``s``; evaluations during
training (success curves, the stability check) use ``curve_base_seed(s) = 10_000 + s``, so
curves never see the final evaluation's episodes (nothing is tuned on them).
"""

from __future__ import annotations

import numbers

__all__ = [
    "CURVE_BASE_SEED_OFFSET",
    "EVAL_SEEDS_PER_RUN",
    "EVAL_SEED_OFFSET",
    "TRAIN_SEED_LIMIT",
    "check_train_seed",
    "curve_base_seed",
    "eval_seed",
]

#: Training and collection seeds lie in ``[0, TRAIN_SEED_LIMIT)``.
TRAIN_SEED_LIMIT: int = 1_000_000
#: The smallest evaluation seed.
EVAL_SEED_OFFSET: int = 1_000_000
#: Evaluation episodes per base seed (``i`` must be below this).
EVAL_SEEDS_PER_RUN: int = 10_000
#: Base seeds of evaluations during training start here (final evaluations use 0, 1, ...).
CURVE_BASE_SEED_OFFSET: int = 10_000


def _as_int(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{what} must be an int, got {value!r} ({type(value).__name__})")
    return int(value)


def eval_seed(seed: int, i: int) -> int:
    """The reset seed of evaluation episode ``i`` for base seed ``seed``.

    ``eval_seed(seed, i) = 1_000_000 + 10_000 * seed + i``.

    Args:
        seed: the run's base seed (≥ 0), usually the experiment seed.
        i: the episode index, ``0 <= i < 10_000``.

    Raises:
        TypeError: ``seed`` or ``i`` is not an int.
        ValueError: ``seed < 0``, ``i < 0`` or ``i >= 10_000``.
    """
    seed = _as_int(seed, "seed")
    i = _as_int(i, "episode index i")
    if seed < 0:
        raise ValueError(f"evaluation base seed must be >= 0, got seed={seed}")
    if not 0 <= i < EVAL_SEEDS_PER_RUN:
        raise ValueError(
            f"evaluation episode index must be in [0, {EVAL_SEEDS_PER_RUN}), got i={i}; "
            f"more episodes per base seed would overlap the next base seed's"
        )
    return EVAL_SEED_OFFSET + EVAL_SEEDS_PER_RUN * seed + i


def check_train_seed(seed: int) -> int:
    """Return ``seed`` if it is a valid training/collection seed, else raise.

    Raises:
        TypeError: not an int.
        ValueError: outside ``[0, 1_000_000)`` — such a seed could collide with evaluation.
    """
    seed = _as_int(seed, "seed")
    if not 0 <= seed < TRAIN_SEED_LIMIT:
        raise ValueError(
            f"training seeds must be in [0, {TRAIN_SEED_LIMIT}) so they stay disjoint from "
            f"evaluation seeds (>= {EVAL_SEED_OFFSET}), got seed={seed}"
        )
    return seed


def curve_base_seed(seed: int) -> int:
    """The evaluation base seed for evaluations *during* training of experiment seed ``seed``.

    ``curve_base_seed(seed) = 10_000 + seed``: disjoint from the final evaluation's base seeds
    (the experiment seeds, below 10,000), and from training seeds through `eval_seed`.

    Raises:
        ValueError: ``seed`` outside ``[0, 10_000)``.
    """
    seed = _as_int(seed, "seed")
    if not 0 <= seed < CURVE_BASE_SEED_OFFSET:
        raise ValueError(
            f"experiment seeds must be in [0, {CURVE_BASE_SEED_OFFSET}) to have a curve base "
            f"seed, got seed={seed}"
        )
    return CURVE_BASE_SEED_OFFSET + seed

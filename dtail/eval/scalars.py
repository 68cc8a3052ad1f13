"""Per-bin means of a run's TensorBoard scalars: the "D's BCE in 100k-step bins" figures of
docs/results.md, from the event files a run leaves under ``<run dir>/tensorboard/<phase>``.

    python -m dtail.eval.scalars runs/x/tensorboard/tail --bin 100000 \\
        train/hammer/disc/loss train/hammer/align/feature_std

Without tags it lists the tags the log holds.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

__all__ = ["binned_scalars", "scalar_tags"]


def _accumulator(logdir: str | Path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    path = Path(logdir)
    if not path.exists():
        raise FileNotFoundError(f"no TensorBoard log at {path}")
    if path.is_dir() and not any(p.name.startswith("events.out.tfevents") for p in path.iterdir()):
        raise FileNotFoundError(f"{path} holds no events.out.tfevents.* file")
    acc = EventAccumulator(str(path), size_guidance={"scalars": 0})  # 0: keep every point
    acc.Reload()
    return acc


def scalar_tags(logdir: str | Path) -> list[str]:
    """The scalar tags the log at ``logdir`` (a folder of event files, or one file) holds."""
    return sorted(_accumulator(logdir).Tags()["scalars"])


def binned_scalars(
    logdir: str | Path, tags: Sequence[str], *, bin_steps: int
) -> dict[str, list[tuple[int, float]]]:
    """Each tag's mean over bins of ``bin_steps`` env steps.

    Returns:
        ``{tag: [(bin start, mean of the points in it), ...]}``, in step order; a bin with no
        point is left out.

    Raises:
        ValueError: ``bin_steps`` < 1, or a tag the log does not hold (the known ones named).
        FileNotFoundError: no event file at ``logdir``.
    """
    if bin_steps < 1:
        raise ValueError(f"bin_steps must be >= 1, got {bin_steps}")
    acc = _accumulator(logdir)
    known = set(acc.Tags()["scalars"])
    missing = [t for t in tags if t not in known]
    if missing:
        raise ValueError(f"tags not in the log: {missing}; it holds {sorted(known)}")
    out: dict[str, list[tuple[int, float]]] = {}
    for tag in tags:
        bins: dict[int, list[float]] = defaultdict(list)
        for event in acc.Scalars(tag):
            bins[event.step // bin_steps].append(float(event.value))
        out[tag] = [(b * bin_steps, sum(v) / len(v)) for b, v in sorted(bins.items())]
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """Print each tag's bin means, `` / ``-separated (or the tags, when none is given)."""
    parser = argparse.ArgumentParser(prog="python -m dtail.eval.scalars", description=__doc__)
    parser.add_argument("logdir", help="a folder of event files, e.g. <run>/tensorboard/tail")
    parser.add_argument("tags", nargs="*", help="scalar tags; none: list them")
    parser.add_argument("--bin", type=int, default=100_000, help="bin width in env steps")
    args = parser.parse_intermixed_args(argv)  # --bin anywhere, as the docstring shows
    if not args.tags:
        print("\n".join(scalar_tags(args.logdir)))
        return
    for tag, points in binned_scalars(args.logdir, args.tags, bin_steps=args.bin).items():
        print(tag, " / ".join(f"{mean:.3g}" for _, mean in points))


if __name__ == "__main__":
    main()

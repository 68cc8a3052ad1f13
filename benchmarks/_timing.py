"""Side-by-side timing helpers: every benchmark interleaves its candidates in one run and
reports medians over repeats, so machine noise hits all candidates alike."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def per_call_seconds(fn: Callable[[], object], *, min_time: float = 0.05) -> float:
    """Seconds per call of `fn`, timed over enough calls to last `min_time`."""
    fn()
    n = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= min_time:
            return dt / n
        n = max(n * 2, int(n * min_time / max(dt, 1e-9)))


def compare(
    candidates: dict[str, Callable[[], object]], *, repeats: int = 5, min_time: float = 0.05
) -> dict[str, float]:
    """Median seconds per call of each candidate, measured interleaved `repeats` times; the
    order of the candidates alternates between repeats so neither always runs first."""
    samples: dict[str, list[float]] = {k: [] for k in candidates}
    items = list(candidates.items())
    for r in range(repeats):
        for name, fn in items if r % 2 == 0 else reversed(items):
            samples[name].append(per_call_seconds(fn, min_time=min_time))
    return {k: statistics.median(v) for k, v in samples.items()}


def fmt(seconds: float) -> str:
    """Human-readable duration."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:8.1f} µs"
    if seconds < 1:
        return f"{seconds * 1e3:8.2f} ms"
    return f"{seconds:8.2f} s "


def report(
    title: str, times: dict[str, float], ours: str, targets: dict[str, float]
) -> list[dict[str, object]]:
    """Prints each candidate's time and its ratio to `ours` against the target; returns rows."""
    print(f"\n== {title}")
    rows = []
    for name, t in times.items():
        line = f"  {name:<34} {fmt(t)}"
        if name != ours:
            ratio = t / times[ours]
            target = targets.get(name)
            ok = "" if target is None else ("  OK" if ratio >= target else "  MISSED")
            tgt = "" if target is None else f" (target ≥ {target:g}×)"
            line += f"   {name} / {ours} = {ratio:6.2f}×{tgt}{ok}"
            rows.append(
                {
                    "benchmark": title,
                    "vs": name,
                    "ratio": ratio,
                    "target": target,
                    "ours_s": times[ours],
                    "theirs_s": t,
                }
            )
        print(line)
    return rows

"""Run a `benchmarks/` script from a test: load it as a module, call its `main` with argv."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCHMARKS = Path(__file__).parents[2] / "benchmarks"


def load_script(name: str) -> ModuleType:
    """`benchmarks/<name>.py` as a module (its `main` not run)."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_main(mod: ModuleType, *args: str) -> None:
    """`mod.main()` with `sys.argv` set to the script's name and `args`, restored after."""
    argv = sys.argv
    sys.argv = [f"{mod.__name__}.py", *args]
    try:
        mod.main()
    finally:
        sys.argv = argv

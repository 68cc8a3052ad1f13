"""Pool the rows of runs made apart into one folder that `aggregate` reads as one multirun.

A table assembled over several sessions takes each row from the run folder that measured it
(one folder per sweep). A *manifest* says which: a YAML list of ``{folder, methods}``
entries, folders relative to the manifest's own folder unless absolute::

    - folder: runs/ch3b
      methods: [DAIL-GAN, "DAIL-GAN (untrained D)"]
    - folder: runs/ch3
      methods: ["DAIL-GAN (thesis)", TRPO]

`pool(manifest, out)` copies every ``result.json`` below each folder into ``out`` keeping
only the listed methods (every other field as it was, plus ``"pooled_from"``: the source
file), so that ``python -m dtail.eval.aggregate OUT`` gives the tables. A method listed for
a folder that has none of it, or the same (experiment, seed, method) from two entries, is
an error naming both. Command line::

    python -m dtail.eval.aggregate.pool MANIFEST OUT
"""

from __future__ import annotations

import argparse
import copy
import json
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from dtail.eval.results import read_result

__all__ = ["load_manifest", "main", "pool"]


def load_manifest(path: str | Path) -> list[dict[str, Any]]:
    """The entries of a manifest file, folders resolved against the manifest's folder.

    Raises:
        FileNotFoundError: no manifest at `path`.
        ValueError: not a list of ``{folder: str, methods: [str, ...]}`` mappings.
    """
    import yaml

    page = Path(path)
    data = yaml.safe_load(page.read_text(encoding="utf-8"))
    if not isinstance(data, list) or not data:
        raise ValueError(f"{page}: a manifest is a non-empty list of {{folder, methods}}")
    entries = []
    for i, entry in enumerate(data):
        where = f"{page}: entry {i}"
        if not isinstance(entry, Mapping) or set(entry) != {"folder", "methods"}:
            raise ValueError(f"{where} must have exactly the keys 'folder' and 'methods'")
        folder, methods = entry["folder"], entry["methods"]
        if not isinstance(folder, str) or not folder:
            raise ValueError(f"{where}: 'folder' must be a path, got {folder!r}")
        if (
            not isinstance(methods, list)
            or not methods
            or not all(isinstance(m, str) and m for m in methods)
        ):
            raise ValueError(f"{where}: 'methods' must be a non-empty list of names")
        root = Path(folder) if Path(folder).is_absolute() else page.parent / folder
        entries.append({"folder": root, "methods": list(methods)})
    return entries


def _container(data: dict[str, Any]) -> dict[str, Any]:
    """The mapping of method → entry in a result file (the shapes `aggregate` reads)."""
    if isinstance(data.get("methods"), dict):
        return data["methods"]
    metrics = data.get("metrics")
    if isinstance(metrics, dict):
        if isinstance(metrics.get("methods"), dict):
            return metrics["methods"]
        return metrics
    raise ValueError("a result file needs a 'methods' (or 'metrics') object")


def pool(manifest: str | Path | Sequence[Mapping[str, Any]], out: str | Path) -> list[Path]:
    """Writes the pooled result files under `out` (which must not exist or be empty) and
    returns them.

    Args:
        manifest: a manifest file, or its entries (``{"folder", "methods"}``, folders
            relative to the current directory).
        out: the folder to write.

    Raises:
        FileNotFoundError: a manifest folder that does not exist or holds no result.
        FileExistsError: `out` exists and is not empty.
        ValueError: a bad manifest; a listed method found in no result file of its
            folder; the same (experiment, seed, method) from two entries.
    """
    if isinstance(manifest, str | Path):
        entries = load_manifest(manifest)
    else:
        entries = [{"folder": Path(e["folder"]), "methods": list(e["methods"])} for e in manifest]
    target = Path(out)
    if target.exists() and any(target.iterdir()):
        raise FileExistsError(f"pool: {target} exists and is not empty")
    staged: list[tuple[Path, dict[str, Any]]] = []
    origin: dict[tuple[str, Any, str], Path] = {}
    for i, entry in enumerate(entries):
        root: Path = entry["folder"]
        if not root.is_dir():
            raise FileNotFoundError(f"pool: entry {i}: {root} is not a folder")
        files = sorted(root.rglob("result.json"))
        if not files:
            raise FileNotFoundError(f"pool: entry {i}: no result.json under {root}")
        seen: set[str] = set()
        for path in files:
            data = read_result(path)
            kept = copy.deepcopy(data)
            methods = _container(kept)
            for name in list(methods):
                if name not in entry["methods"]:
                    del methods[name]
                    continue
                seen.add(name)
                key = (str(data.get("experiment")), data.get("seed"), name)
                if key in origin:
                    raise ValueError(
                        f"pool: {origin[key]} and {path} both give experiment {key[0]!r} "
                        f"seed {key[1]}, method {name!r}"
                    )
                origin[key] = path
            if methods:
                kept["pooled_from"] = str(path)
                staged.append((Path(f"{i:02d}-{root.name}") / path.relative_to(root), kept))
        missing = [m for m in entry["methods"] if m not in seen]
        if missing:
            raise ValueError(f"pool: entry {i}: no result under {root} has method(s) {missing}")
    written = []
    target.mkdir(parents=True, exist_ok=True)
    try:
        for rel, data in staged:
            dest = target / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
            written.append(dest)
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dtail.eval.aggregate.pool MANIFEST OUT``."""
    parser = argparse.ArgumentParser(
        prog="python -m dtail.eval.aggregate.pool",
        description="Copy the listed methods' result files of several run folders into one "
        "folder for python -m dtail.eval.aggregate.",
    )
    parser.add_argument("manifest", type=Path, help="YAML list of {folder, methods}")
    parser.add_argument("out", type=Path, help="the folder to write (new or empty)")
    args = parser.parse_args(argv)
    try:
        written = pool(args.manifest, args.out)
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {len(written)} result files under {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``python -m dtail.eval.aggregate FOLDER [--out results.md]`` (see `dtail.eval.aggregate`)."""

from dtail.eval.aggregate import main

raise SystemExit(main())

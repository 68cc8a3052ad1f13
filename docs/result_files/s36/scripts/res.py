"""Session 36: the [bcinit-dapg1-ret1-fresh-3M] rows, by session 35's res.py on this session's runs."""
import runpy
import sys
from pathlib import Path

sys.argv[1:] = ["runs/s36/fresh3m-ret1_s{s}"]
runpy.run_path(str(Path(__file__).parents[2] / "s35" / "scripts" / "res.py"), run_name="__main__")

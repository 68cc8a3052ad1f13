"""Session 36: session 35's fresh.py (docs/result_files/s35/scripts/fresh.py) writing under
runs/s36. python docs/result_files/s36/scripts/fresh.py <source.pt> <name> <seed> <total> <stop> key=value ..."""
import os
import runpy
from pathlib import Path

os.environ.setdefault("FRESH_OUT", "runs/s36")
runpy.run_path(str(Path(__file__).parents[2] / "s35" / "scripts" / "fresh.py"), run_name="__main__")

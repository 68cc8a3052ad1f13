import sys
from pathlib import Path

# the hand-written experts of tests/agents/controllers.py
sys.path.insert(0, str(Path(__file__).parents[1] / "agents"))

"""Issue 11's standing battery: the fuzz properties of `fuzz_entries.py` in a subprocess
(the interpreter must survive them), and a chaos run killed at five random points."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_fuzz_battery_in_a_subprocess_that_survives(tmp_path) -> None:
    # every property of fuzz_entries.py on a bounded, derandomized budget; a Rust abort or
    # segfault kills the child with a signal (negative return code), a PanicException or an
    # undocumented error fails a property (return code 1)
    env = {**os.environ, "DTAIL_FUZZ_EXAMPLES": os.environ.get("DTAIL_FUZZ_EXAMPLES", "40")}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            str(HERE / "fuzz_entries.py"),
            "-q",
            "-x",
            "-p",
            "no:cacheprovider",
            f"--basetemp={tmp_path / 'fuzz'}",
        ],
        cwd=tmp_path,  # not the checkout: `-m` puts the cwd first on sys.path
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode >= 0, (
        f"the interpreter died with signal {-proc.returncode}:\n{proc.stdout[-4000:]}"
    )
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout


def _dtail_cmd() -> list[str]:
    exe = Path(sys.executable).parent / "dtail"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dtail.cli"]


def _evaluations(folder: Path) -> dict:
    saved = json.loads((folder / "result.json").read_text())
    entry = saved["metrics"]["methods"]["DTAIL-GAN"]
    keys = ("source_before", "source_after", "target_after")
    return {k: (entry[k]["returns"], entry[k]["successes"]) for k in keys}


def test_chaos_five_sigkills_resume_to_the_uninterrupted_result(tmp_path) -> None:
    # a tiny `dtail` run is SIGKILLed at five random points — three while the source phase
    # trains, two while the adaptation trains — and rerun in the same folder each time; the
    # final evaluations equal those of a run that was never interrupted
    from controllers import collect  # tests/agents/controllers.py (on sys.path via conftest)

    from dtail.data import save_demos

    src = save_demos(collect("pendulum", 3, 0), tmp_path / "pendulum.npz")
    tgt = save_demos(collect("cartpole-continuous", 2, 50), tmp_path / "cartpole.npz")
    overrides = [
        "experiment=dtail_pendulum_cartpole",
        f"+demos.source_expert.path={src}",
        "demos.source_expert.kind=file",
        f"+demos.target_expert.path={tgt}",
        "demos.target_expert.kind=file",
        "budget.source_timesteps=1920",
        "budget.adapt_timesteps=1920",
        "checkpoint_every=1",
        "eval.episodes=2",
        'methods=["DTAIL-GAN"]',
        "agent.n_envs=2",
        "agent.n_steps=32",
        "agent.n_epochs=2",
        "agent.batch_size=32",
        "agent.disc_batch_size=64",
        "agent.aux_batch_size=32",
        "agent.aux_steps=1",
        "agent.eval_every=2",
        "agent.eval_episodes=1",
    ]

    def job(name: str) -> subprocess.Popen:
        run = [*_dtail_cmd(), *overrides, f"hydra.run.dir={tmp_path / name}"]
        return subprocess.Popen(
            run, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )

    straight = job("straight")  # the reference, in parallel with the chaos run
    folder = tmp_path / "killed"
    ckpt = folder / "checkpoints"
    rng = random.Random(11)
    kills = []
    for phase in ("source", "source", "source", "adapt", "adapt"):
        marker = ckpt / ("source.pt" if phase == "source" else "adapt.pt")
        old = marker.stat().st_mtime_ns if marker.exists() else None
        proc = job("killed")

        def training(marker: Path = marker, old: int | None = old) -> bool:
            # this process has written a checkpoint of the phase
            return marker.exists() and marker.stat().st_mtime_ns != old

        deadline = time.monotonic() + 300
        while not training() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, f"the run ended before its {phase} phase could be killed"
        # a random moment inside the phase, after this process's first checkpoint of it
        time.sleep(rng.uniform(0.0, 0.5))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        kills.append(phase)
        assert not (folder / "result.json").exists(), "killed after the run had finished"
    assert job("killed").wait(timeout=600) == 0
    assert straight.wait(timeout=600) == 0
    assert kills == ["source"] * 3 + ["adapt"] * 2
    assert _evaluations(folder) == _evaluations(tmp_path / "straight")

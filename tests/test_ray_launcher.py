"""The Ray launcher (`hydra/launcher=ray`, docs/cluster.md): a two-job sweep on a real local
Ray head started with the `ray` CLI, aggregated across its seeds; clear errors without Ray
and for an address that does not answer. The tests that need Ray skip when it is not
installed (`pip install 'dtail[ray]'`; the `test` extra installs it)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from dtail.cli import config_dir
from dtail.data import save_demos
from hydra_plugins.dtail_ray_launcher.ray_launcher import (
    RayLauncher,
    RayLauncherError,
    check_reachable,
    resolve_address,
)

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect  # the hand-written experts of the agent tests

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(**extra: str) -> dict[str, str]:
    """The environment of a subprocess: no PYTHONPATH (the installed package is used); Ray's
    token authentication (on by default from Ray 2.61) off for this loopback-only head and its
    clients (docs/cluster.md)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "RAY_ADDRESS")}
    env.update(RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_MODE="disabled", **extra)
    return env


def _tiny_sweep(demo_dir: Path, sweep_dir: Path) -> list[str]:
    """`dtail -m` over seeds 0,1 of the chapter-5 experiment, BC only, with tiny budgets and
    demonstrations written to files (no expert training, no demo cache)."""
    src = save_demos(collect("pendulum", 3, 0), demo_dir / "pendulum.npz")
    tgt = save_demos(collect("cartpole-continuous", 2, 50), demo_dir / "cartpole.npz")
    return [
        str(BIN / "dtail"),
        "-m",
        "experiment=dtail_pendulum_cartpole",
        f"+demos.source_expert.path={src}",
        "demos.source_expert.kind=file",
        f"+demos.target_expert.path={tgt}",
        "demos.target_expert.kind=file",
        'methods=["BC"]',
        "bc.epochs=2",
        "eval.episodes=2",
        "seed=0,1",
        "hydra/launcher=ray",
        f"hydra.sweep.dir={sweep_dir}",
    ]


def test_the_config_selects_this_launcher() -> None:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(
            config_name="config",
            overrides=["hydra/launcher=ray", "hydra.launcher.address=10.0.0.1:6379"],
            return_hydra_config=True,
        )
    launcher = instantiate(cfg.hydra.launcher)
    assert isinstance(launcher, RayLauncher)
    assert launcher.address == "10.0.0.1:6379"
    assert launcher.remote == {"num_cpus": 1} and "DTAIL_CACHE" in launcher.env_vars


def test_without_ray_the_error_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    launcher = RayLauncher()
    launcher.setup(
        hydra_context=object(),  # type: ignore[arg-type]
        task_function=lambda cfg: None,
        config=OmegaConf.create({"hydra": {}}),
    )
    with pytest.raises(RayLauncherError, match=r"pip install 'dtail\[ray\]'"):
        launcher.launch([["seed=0"]], initial_job_idx=0)


def test_address_comes_from_the_config_then_ray_address(monkeypatch) -> None:
    monkeypatch.setenv("RAY_ADDRESS", "10.1.2.3:6379")
    assert resolve_address(None) == "10.1.2.3:6379"
    assert resolve_address("127.0.0.1:7000") == "127.0.0.1:7000"
    assert resolve_address("local") is None
    monkeypatch.delenv("RAY_ADDRESS")
    assert resolve_address(None) is None


def test_unreachable_or_malformed_address_fails_fast_naming_it() -> None:
    port = _free_port()  # nothing listens there now
    with pytest.raises(RayLauncherError, match=rf"127\.0\.0\.1:{port}"):
        check_reachable(f"127.0.0.1:{port}", timeout_s=2.0)
    start = time.monotonic()
    # TEST-NET-1: never routed; the connection is refused or times out, either way quickly
    with pytest.raises(RayLauncherError, match=r"192\.0\.2\.1:6379.*within 0\.5 s"):
        check_reachable("ray://192.0.2.1:6379", timeout_s=0.5)
    assert time.monotonic() - start < 5.0
    with pytest.raises(RayLauncherError, match="not host:port"):
        check_reachable("just-a-host", timeout_s=0.5)
    with pytest.raises(RayLauncherError, match="connect_timeout_s"):
        RayLauncher(connect_timeout_s=0)
    with pytest.raises(RayLauncherError, match="init_timeout_s"):
        RayLauncher(init_timeout_s=-1)


def test_sweep_against_an_unreachable_ray_address_exits_naming_it(tmp_path) -> None:
    pytest.importorskip("ray")
    port = _free_port()
    cmd = [*_tiny_sweep(tmp_path, tmp_path / "sweep"), "hydra.launcher.connect_timeout_s=2"]
    start = time.monotonic()
    proc = subprocess.run(
        cmd,
        cwd=tmp_path,
        env=_env(RAY_ADDRESS=f"127.0.0.1:{port}"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0
    assert f"cannot reach the Ray cluster at '127.0.0.1:{port}'" in proc.stderr + proc.stdout
    assert time.monotonic() - start < 60
    assert not list((tmp_path / "sweep").rglob("result.json"))


def test_sweep_against_an_address_that_is_no_ray_head_times_out(tmp_path) -> None:
    pytest.importorskip("ray")
    with socket.socket() as server:  # accepts TCP connections, never speaks Ray's protocol
        server.bind(("127.0.0.1", 0))
        server.listen(16)
        address = f"127.0.0.1:{server.getsockname()[1]}"
        cmd = [*_tiny_sweep(tmp_path, tmp_path / "sweep"), "hydra.launcher.init_timeout_s=4"]
        start = time.monotonic()
        proc = subprocess.run(
            cmd,
            cwd=tmp_path,
            env=_env(RAY_ADDRESS=address),
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert proc.returncode != 0
    assert f"the Ray cluster at '{address}' did not accept the connection within 4 s" in (
        proc.stderr
    )
    assert time.monotonic() - start < 60


def _start_head(temp_dir: Path, port: int, log: Path) -> subprocess.Popen:
    """`ray start --head --block` on 127.0.0.1 in its own process group; waits until up."""
    head = subprocess.Popen(
        [
            str(BIN / "ray"),
            "start",
            "--head",
            "--node-ip-address=127.0.0.1",
            f"--port={port}",
            "--num-cpus=2",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--temp-dir={temp_dir}",
            "--block",
        ],
        cwd=temp_dir,
        env=_env(),
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while "Ray runtime started" not in log.read_text():
        if head.poll() is not None or time.monotonic() > deadline:
            _stop_head(head)
            pytest.fail(f"the Ray head did not start:\n{log.read_text()[-3000:]}")
        time.sleep(0.2)
    return head


def _stop_head(head: subprocess.Popen) -> None:
    """Ends the head's process group (only the processes this test started)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(head.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        head.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):  # its children may still be draining
        os.killpg(head.pid, signal.SIGKILL)
    head.wait(timeout=30)


def test_two_job_sweep_on_a_local_ray_head_aggregates_both_seeds(tmp_path) -> None:
    pytest.importorskip("ray")
    # a short folder: Ray's unix sockets live under --temp-dir (path length limit)
    temp_dir = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))
    port = _free_port()
    head = _start_head(temp_dir, port, tmp_path / "head.log")
    try:
        sweep = tmp_path / "sweep"
        proc = subprocess.run(
            _tiny_sweep(tmp_path, sweep),
            cwd=tmp_path,
            env=_env(RAY_ADDRESS=f"127.0.0.1:{port}"),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert f"Connecting to the Ray cluster at 127.0.0.1:{port}" in proc.stderr + proc.stdout
        for job in ("0", "1"):
            saved = json.loads((sweep / job / "result.json").read_text())
            assert saved["seed"] == int(job)
            assert "BC" in saved["metrics"]["methods"]
        agg = subprocess.run(
            [sys.executable, "-m", "dtail.eval.aggregate", str(sweep), "--json", "agg.json"],
            cwd=tmp_path,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert agg.returncode == 0, agg.stderr
        aggregated = json.loads((tmp_path / "agg.json").read_text())
        bc = aggregated["experiments"]["dtail_pendulum_cartpole"]["BC"]
        assert bc["seeds"] == [0, 1]
        assert bc["metrics"]["target_after.success_pct"]["n"] == 2
        # a job that exits (dtail's config check) ends the sweep with its message, as locally
        bad = [*_tiny_sweep(tmp_path, tmp_path / "bad"), 'methods=["Nope"]']
        start = time.monotonic()
        proc = subprocess.run(
            bad,
            cwd=tmp_path,
            env=_env(RAY_ADDRESS=f"127.0.0.1:{port}"),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode != 0
        assert "methods has unknown methods ['Nope']" in proc.stderr
        assert "WorkerCrashedError" not in proc.stderr
        assert time.monotonic() - start < 60
    finally:
        _stop_head(head)
        shutil.rmtree(temp_dir, ignore_errors=True)

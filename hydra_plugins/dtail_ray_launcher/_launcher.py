"""A Hydra `Launcher` that runs each job of a multirun as one Ray task (imported through
`hydra_plugins.dtail_ray_launcher.ray_launcher`).

``hydra/launcher=ray`` (``dtail/configs/hydra/launcher/ray.yaml``) selects it. The client
connects to a running cluster (``address`` or ``$RAY_ADDRESS``; a local Ray when neither is
set), submits one ``ray.remote`` task per job, each calling Hydra's ``run_job`` the way the
basic launcher does, and gathers the `JobReturn` objects in the order of the overrides. The
sweep folder is made absolute on the client, so every job writes under the same path (on a
cluster it must be a shared file system; docs/cluster.md). Ray is imported only when a sweep
is launched: without it the launcher fails naming ``pip install 'dtail[ray]'``.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

__all__ = ["RayLauncher", "RayLauncherError", "check_reachable", "resolve_address"]

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install 'dtail[ray]'"
LOCAL = "local"


class RayLauncherError(RuntimeError):
    """The Ray launcher cannot run the sweep (Ray missing, cluster unreachable, bad option)."""


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as err:
        raise RayLauncherError(
            f"hydra/launcher=ray needs Ray, which is not installed here ({err}); "
            f"install it with `{INSTALL_HINT}` (and dtail on every node of the cluster, "
            "docs/cluster.md)"
        ) from None
    return ray


def resolve_address(address: str | None) -> str | None:
    """The cluster to connect to: ``address``, else ``$RAY_ADDRESS``; ``None`` (or ``local``)
    means a Ray started on this machine for the sweep."""
    chosen = address if address not in (None, "") else os.environ.get("RAY_ADDRESS") or None
    if chosen is not None and chosen.strip().lower() == LOCAL:
        return None
    return chosen.strip() if chosen is not None else None


def _host_port(address: str) -> tuple[str, int] | None:
    """``host:port`` of an address (``ray://`` or bare); ``None`` for ``auto``."""
    if address == "auto":
        return None
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None:
        raise RayLauncherError(
            f"Ray address {address!r} is not host:port, ray://host:port or 'auto' "
            "(set hydra.launcher.address or RAY_ADDRESS)"
        )
    return parts.hostname, port


def check_reachable(address: str, timeout_s: float) -> None:
    """Fails within ``timeout_s`` seconds, naming ``address``, when nothing listens there.

    Raises:
        RayLauncherError: the address is malformed or no TCP connection could be opened.
    """
    target = _host_port(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout_s):
            pass
    except OSError as err:
        raise RayLauncherError(
            f"cannot reach the Ray cluster at {address!r} within {timeout_s:g} s ({err}); "
            "start it with `ray start --head` on the head node, or fix RAY_ADDRESS / "
            "hydra.launcher.address"
        ) from None


@dataclass(frozen=True)
class _JobExit:
    """A job that called `sys.exit` (dtail's config errors do): its exit code or message."""

    code: Any


def _run_one(
    hydra_context: HydraContext,
    sweep_config: DictConfig,
    task_function: TaskFunction,
    singleton_state: dict[Any, Any],
    env: dict[str, str],
    cwd: str | None,
) -> JobReturn | _JobExit:
    """Body of one Ray task: one Hydra job, run as the basic launcher runs it. A `SystemExit`
    is returned, not raised: raised, it would end the Ray worker, which Ray retries and then
    reports as a crash, losing the message."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.singleton import Singleton
    from hydra.core.utils import run_job, setup_globals

    setup_globals()
    Singleton.set_state(singleton_state)
    HydraConfig.instance().set_config(sweep_config)
    saved_env = {k: os.environ.get(k) for k in env}
    saved_cwd = os.getcwd()
    os.environ.update(env)
    if cwd is not None and os.path.isdir(cwd):
        os.chdir(cwd)  # relative paths mean what they mean on the client, where they exist
    try:
        return run_job(
            hydra_context=hydra_context,
            task_function=task_function,
            config=sweep_config,
            job_dir_key="hydra.sweep.dir",
            job_subdir_key="hydra.sweep.subdir",
        )
    except SystemExit as exit_:
        return _JobExit(exit_.code)
    finally:  # Ray reuses its worker processes
        os.chdir(saved_cwd)
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _plain(node: Any) -> dict[str, Any]:
    if node is None:
        return {}
    if isinstance(node, DictConfig):
        node = OmegaConf.to_container(node, resolve=True)
    if not isinstance(node, Mapping):
        raise RayLauncherError(f"Ray launcher option must be a mapping, got {node!r}")
    return dict(node)


class RayLauncher(Launcher):
    """Runs a Hydra multirun on Ray, one task per job, results in the order of the jobs.

    Args:
        address: ``host:port`` of a running head (``ray start --head``), ``ray://host:port``
            (Ray Client), ``auto``, or ``local``; ``None``: ``$RAY_ADDRESS``, else local.
        connect_timeout_s: how long to wait for the address to answer before failing.
        init_timeout_s: how long ``ray.init`` may take (an address that answers but is no
            Ray cluster would otherwise keep it retrying for minutes).
        init: extra ``ray.init`` keyword arguments (``runtime_env``, ``num_cpus`` of a local
            Ray, ...).
        remote: ``ray.remote`` options of each job (``num_cpus``, ``memory``, ...).
        env_vars: names of environment variables copied from the client into each job
            (those set on the client only).
        chdir_to_client_cwd: run each job in the client's working directory when that path
            exists on the worker's node (so relative paths resolve the same way).
        shutdown: disconnect from Ray when the sweep ends.
    """

    def __init__(
        self,
        *,
        address: str | None = None,
        connect_timeout_s: float = 15.0,
        init_timeout_s: float = 120.0,
        init: Mapping[str, Any] | None = None,
        remote: Mapping[str, Any] | None = None,
        env_vars: Sequence[str] = (),
        chdir_to_client_cwd: bool = True,
        shutdown: bool = True,
    ) -> None:
        for name, value in (
            ("connect_timeout_s", connect_timeout_s),
            ("init_timeout_s", init_timeout_s),
        ):
            if not value > 0:
                raise RayLauncherError(f"hydra.launcher.{name} must be > 0, got {value!r}")
        self.address = address
        self.connect_timeout_s = float(connect_timeout_s)
        self.init_timeout_s = float(init_timeout_s)
        self.init = _plain(init)
        self.remote = _plain(remote)
        self.env_vars = [str(v) for v in env_vars]
        self.chdir_to_client_cwd = bool(chdir_to_client_cwd)
        self.shutdown = bool(shutdown)
        self.config: DictConfig | None = None
        self.hydra_context: HydraContext | None = None
        self.task_function: TaskFunction | None = None

    def setup(
        self,
        *,
        hydra_context: HydraContext,
        task_function: TaskFunction,
        config: DictConfig,
    ) -> None:
        self.config = config
        self.hydra_context = hydra_context
        self.task_function = task_function

    def _connect(self, ray: Any) -> None:
        address = resolve_address(self.address)
        if ray.is_initialized():
            log.info("Ray is already initialized; using that connection")
            return
        kwargs = dict(self.init)
        kwargs.pop("address", None)
        if address is None:
            log.info("No Ray address (hydra.launcher.address, RAY_ADDRESS): starting a local Ray")
            if "RAY_ADDRESS" in os.environ:  # empty or "local": ray.init would read it
                os.environ.pop("RAY_ADDRESS")
        else:
            check_reachable(address, self.connect_timeout_s)
            log.info(f"Connecting to the Ray cluster at {address}")
        kwargs.setdefault("log_to_driver", True)
        where = f"at {address!r}" if address else "(local)"
        outcome: list[BaseException | None] = []

        def init() -> None:
            try:
                ray.init(address=address, **kwargs)
                outcome.append(None)
            except BaseException as err:
                outcome.append(err)

        # in a daemon thread: ray.init has no overall timeout of its own
        thread = threading.Thread(target=init, name="dtail-ray-init", daemon=True)
        thread.start()
        thread.join(self.init_timeout_s)
        if thread.is_alive():
            raise RayLauncherError(
                f"the Ray cluster {where} did not accept the connection within "
                f"{self.init_timeout_s:g} s (hydra.launcher.init_timeout_s): is a Ray head "
                "(`ray start --head`) of the same Ray and Python versions listening there?"
            )
        if outcome and outcome[0] is not None:
            err = outcome[0]
            raise RayLauncherError(f"cannot connect to the Ray cluster {where}: {err}") from err

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        """Submits every job, then waits for all of them; returns their results in order."""
        from hydra.core.singleton import Singleton
        from hydra.core.utils import configure_log, filter_overrides, setup_globals
        from omegaconf import open_dict

        assert self.config is not None
        assert self.hydra_context is not None
        assert self.task_function is not None
        ray = _import_ray()
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        sweep_dir = Path(str(self.config.hydra.sweep.dir)).absolute()
        sweep_dir.mkdir(parents=True, exist_ok=True)
        env = {k: os.environ[k] for k in self.env_vars if k in os.environ}
        cwd = os.getcwd() if self.chdir_to_client_cwd else None
        self._connect(ray)
        try:
            task = ray.remote(**self.remote)(_run_one) if self.remote else ray.remote(_run_one)
            log.info(f"Ray launcher: {len(job_overrides)} jobs, sweep output dir: {sweep_dir}")
            singleton_state = Singleton.get_state()
            refs = []
            for i, overrides in enumerate(job_overrides):
                idx = initial_job_idx + i
                log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
                sweep_config = self.hydra_context.config_loader.load_sweep_config(
                    self.config, list(overrides)
                )
                with open_dict(sweep_config):
                    # absolute: a relative folder would be taken from the worker's cwd
                    sweep_config.hydra.sweep.dir = str(sweep_dir)
                    sweep_config.hydra.job.id = f"ray_{idx}"
                    sweep_config.hydra.job.num = idx
                refs.append(
                    task.remote(
                        self.hydra_context,
                        sweep_config,
                        self.task_function,
                        singleton_state,
                        env,
                        cwd,
                    )
                )
            runs = list(ray.get(refs))
        finally:
            if self.shutdown:
                ray.shutdown()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        for i, run in enumerate(runs):
            if isinstance(run, _JobExit):  # as the basic launcher: the sweep exits with it
                log.error(f"job #{initial_job_idx + i} exited: {run.code}")
                raise SystemExit(run.code)
            assert isinstance(run, JobReturn)
        return runs

"""PPO + fine-tuning: one PPO model trained on a source task, then trained on a target task.

The "PPO + fine-tuning" row of the thesis tables (DESIGN.md §4.3, issue 4): the model is an
SB3 `PPO` over the zero-padded spaces of both tasks (`dtail.baselines.padding`), trained with
the **true** env reward — first on the source task, then, from the same weights, on the
target task. Nothing protects the source task during the second phase, so the baseline
measures how much plain fine-tuning forgets.

What carries over from the source phase to the target phase:

- every network weight (policy, value function, gSDE exploration parameters, log std);
- the Adam optimizer state (moments and step counts) — the optimizer object is the one the
  policy was built with, `set_env` does not touch it;
- nothing else: the rollout buffer is refilled, ``num_timesteps`` and the learning-rate /
  clip-range schedules restart at the start of each phase (``reset_num_timesteps=True`` on
  its first ``learn`` call), so a ``"lin_…"`` schedule decays over each phase separately;
- with ``normalize``, each task has its own `NativeVecNormalize` statistics: the source's
  are frozen when the target phase starts, and `predict` applies the statistics of the task
  it is asked about.
"""

from __future__ import annotations

import io
import json
import numbers
import time
import warnings
import zipfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

import dtail
from dtail._io import atomic_write
from dtail.baselines._hyperparams import PPOSettings, load_config, resolve_hyperparams
from dtail.baselines._normalize import (
    NativeVecNormalize,
    normalize_native,
    normalizer_state,
    restore_normalizer,
)
from dtail.baselines.padding import (
    _check_box_action_space,
    _check_box_observation_space,
    make_padded_vec_env,
    native_action,
    pad_observation,
)
from dtail.envs import get_task, make_env
from dtail.envs.physics import Physics
from dtail.experts.safe_load import safe_sb3_load, verify_zip, with_checksum_comment

__all__ = ["PPOFineTune", "PhaseRecord"]

_FORMAT = "dtail.baselines.PPOFineTune"
_FORMAT_VERSION = 1
_PHASES = ("source", "target")


@dataclass
class PhaseRecord:
    """Cost of one training phase, summed over its `train_*` calls.

    Attributes:
        task: the task trained in this phase.
        env_steps: environment steps taken (all sub-envs together).
        wall_time_s: wall-clock seconds spent in ``learn`` (rollouts + updates).
        calls: number of `train_*` calls.
    """

    task: str
    env_steps: int = 0
    wall_time_s: float = 0.0
    calls: int = 0


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return int(value)


def _json_default(value: Any) -> Any:
    return repr(value)


class PPOFineTune:
    """PPO trained on ``source_task`` (true reward), then fine-tuned on ``target_task``.

    Args:
        source_task: a dtail task name with a Box action space (e.g. ``"pendulum"``).
        target_task: a dtail task name with a Box action space (``"cartpole-continuous"``).
        seed: seeds the model (torch, NumPy, Python), and sub-env i of each phase with
            ``seed + i``.
        hyperparams: overrides of ``dtail/configs/baseline/ppo_finetune.yaml``'s
            ``hyperparams`` (PPO keyword arguments, ``policy``, ``normalize``), or a path to
            a YAML file holding such a mapping.
        n_envs: sub-envs per phase.
        device: torch device of the model.
        tensorboard_log: TensorBoard folder; each phase logs as ``<phase>_<task>``.
        one_hot_task: append a one-hot task id (source 0, target 1) to the observations.
        source_physics: MuJoCo overrides of the source task (`dtail.envs.make_env`).
        target_physics: MuJoCo overrides of the target task.
        verbose: SB3 verbosity.

    Attributes:
        tasks: ``(source_task, target_task)``.
        obs_dim: the padded state size (without the task id).
        act_dim: the padded action size.
        model: the SB3 `PPO` model (padded spaces).
        phase: ``None`` before training, then ``"source"`` or ``"target"``.
        records: a `PhaseRecord` per phase (``records["source"].wall_time_s`` …).
        settings: the resolved hyper-parameters (`PPOSettings`).

    Raises:
        ValueError: an unknown task, a task padding cannot wrap (Discrete actions), or a bad
            hyper-parameter.
    """

    seed: int
    n_envs: int
    tasks: tuple[str, str]
    physics: tuple[Physics | None, Physics | None]
    one_hot_task: bool
    device: str
    tensorboard_log: str | None
    settings: PPOSettings
    obs_dim: int
    act_dim: int
    phase: str | None
    records: dict[str, PhaseRecord]
    model: PPO
    _native_obs_dims: list[int]
    _native_lows: list[NDArray[Any]]
    _native_highs: list[NDArray[Any]]
    _normalizers: dict[int, NativeVecNormalize]
    _normalizer_states: dict[int, dict[str, Any]]
    _new_phase: bool

    def __init__(
        self,
        source_task: str,
        target_task: str,
        *,
        seed: int,
        hyperparams: Mapping[str, Any] | str | Path | None = None,
        n_envs: int = 8,
        device: str = "cpu",
        tensorboard_log: str | None = None,
        one_hot_task: bool = False,
        source_physics: Physics | None = None,
        target_physics: Physics | None = None,
        verbose: int = 0,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ValueError(f"seed must be an int, got {seed!r}")
        self.seed = int(seed)
        self.n_envs = _positive_int(n_envs, "n_envs")
        self.tasks = (str(source_task), str(target_task))
        self.physics = (source_physics, target_physics)
        self.one_hot_task = bool(one_hot_task)
        self.device = device
        self.tensorboard_log = tensorboard_log
        self.settings = resolve_hyperparams(hyperparams)
        self._native_obs_dims = []
        self._native_lows = []
        self._native_highs = []
        for name, physics in zip(self.tasks, self.physics, strict=True):
            get_task(name)  # unknown name → ValueError with suggestions
            env = make_env(name, seed=self.seed, physics=physics)
            try:
                obs_space = _check_box_observation_space(env.observation_space, repr(name))
                act_space = _check_box_action_space(env.action_space, repr(name))
            finally:
                env.close()
            self._native_obs_dims.append(int(obs_space.shape[0]))
            self._native_lows.append(act_space.low.copy())
            self._native_highs.append(act_space.high.copy())
        self.obs_dim = max(self._native_obs_dims)
        self.act_dim = max(int(lo.shape[0]) for lo in self._native_lows)
        self.phase = None
        self.records = {p: PhaseRecord(task=t) for p, t in zip(_PHASES, self.tasks, strict=True)}
        self._normalizers = {}
        self._normalizer_states = {}
        self._new_phase = True
        env0 = self._make_env(0)
        self.model = PPO(
            self.settings.policy,
            env0,
            seed=self.seed,
            device=device,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            **self.settings.ppo_kwargs,
        )

    # ------------------------------------------------------------------------------ envs

    @property
    def source_task(self) -> str:
        """The source task's name."""
        return self.tasks[0]

    @property
    def target_task(self) -> str:
        """The target task's name."""
        return self.tasks[1]

    def _make_env(self, index: int) -> VecEnv:
        venv = make_padded_vec_env(
            self.tasks[index],
            self.n_envs,
            seed=self.seed,
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            physics=self.physics[index],
            task_index=index if self.one_hot_task else None,
            n_tasks=2 if self.one_hot_task else None,
        )
        if self.settings.normalize is None:
            return venv
        if index in self._normalizer_states:  # continuing a loaded run
            norm = restore_normalizer(venv, self._normalizer_states.pop(index))
        else:
            model = getattr(self, "model", None)
            gamma = model.gamma if model is not None else self.settings.ppo_kwargs.get("gamma")
            kwargs: dict[str, Any] = {"gamma": 0.99 if gamma is None else float(gamma)}
            kwargs.update(self.settings.normalize)
            norm = NativeVecNormalize(venv, n_native=self._native_obs_dims[index], **kwargs)
        self._normalizers[index] = norm
        return norm

    def task_index(self, task: str | int | None) -> int:
        """The index (0 = source, 1 = target) of ``task``, a name or an index.

        ``None`` is the task of the current phase (the source before any training).
        """
        if task is None:
            return 1 if self.phase == "target" else 0
        if isinstance(task, bool):
            raise ValueError(f"task must be a task name or 0 / 1, got {task!r}")
        if isinstance(task, numbers.Integral):
            if task in (0, 1):
                return int(task)
            raise ValueError(f"task index must be 0 (source) or 1 (target), got {task!r}")
        if task == self.tasks[0]:
            return 0
        if task == self.tasks[1]:
            return 1
        raise ValueError(
            f"unknown task {task!r}: this model knows source {self.tasks[0]!r} and target "
            f"{self.tasks[1]!r} (or their indices 0 and 1)"
        )

    # --------------------------------------------------------------------------- training

    def _learn(
        self, phase: str, total_timesteps: int, callback: Any, progress_bar: bool
    ) -> PPOFineTune:
        total_timesteps = _positive_int(total_timesteps, "total_timesteps")
        index = _PHASES.index(phase)
        if self.phase != phase:
            if self.phase is not None:  # source → target: new env, source statistics frozen
                previous = self._normalizers.get(_PHASES.index(self.phase))
                if previous is not None:
                    previous.training = False
                self.model.set_env(self._make_env(index))
            self.phase = phase
            self._new_phase = True
        record = self.records[phase]
        before = self.model.num_timesteps if not self._new_phase else 0
        start = time.perf_counter()
        self.model.learn(
            total_timesteps,
            callback=callback,
            reset_num_timesteps=self._new_phase,
            tb_log_name=f"{phase}_{self.tasks[index]}",
            progress_bar=progress_bar,
        )
        record.wall_time_s += time.perf_counter() - start
        record.env_steps += self.model.num_timesteps - before
        record.calls += 1
        self._new_phase = False
        return self

    def train_source(
        self,
        total_timesteps: int,
        *,
        callback: BaseCallback | list[BaseCallback] | None = None,
        progress_bar: bool = False,
    ) -> PPOFineTune:
        """Train on the source task with its true reward (repeated calls continue).

        Args:
            total_timesteps: env steps of this call (rounded up to whole rollouts of
                ``n_steps × n_envs``, as SB3 does).
            callback: SB3 callback(s).
            progress_bar: show SB3's progress bar.

        Raises:
            RuntimeError: the target phase has already started.
        """
        if self.phase == "target":
            raise RuntimeError(
                "train_source after train_target: fine-tuning runs source, then target"
            )
        return self._learn("source", total_timesteps, callback, progress_bar)

    def train_target(
        self,
        total_timesteps: int,
        *,
        callback: BaseCallback | list[BaseCallback] | None = None,
        progress_bar: bool = False,
    ) -> PPOFineTune:
        """Continue training the same weights (and Adam state) on the target task.

        The first call switches the model's env to the target task, restarts the SB3
        step counter and schedules and freezes the source's normalization statistics;
        later calls continue.

        Args:
            total_timesteps: env steps of this call (rounded up to whole rollouts).
            callback: SB3 callback(s); at ``_on_training_start`` of the first call the
                policy still holds exactly the source-trained weights.
            progress_bar: show SB3's progress bar.

        Raises:
            RuntimeError: `train_source` was never called.
        """
        if self.phase is None:
            raise RuntimeError(
                "train_target before train_source: train the source task first (a model "
                "trained on the target alone is dtail.baselines.train_ppo)"
            )
        return self._learn("target", total_timesteps, callback, progress_bar)

    # ------------------------------------------------------------------------- prediction

    def _normalize(self, obs: NDArray[np.float32], index: int) -> NDArray[np.float32]:
        if self.settings.normalize is None:
            return obs
        norm = self._normalizers.get(index)
        if norm is not None:
            return np.asarray(norm.normalize_obs(obs), dtype=np.float32)
        state = self._normalizer_states.get(index)
        if state is None:
            raise RuntimeError(
                f"no normalization statistics for task {self.tasks[index]!r} yet: it has not "
                "been trained"
            )
        return normalize_native(obs, state)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        *,
        task: str | int | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[Any], None]:
        """The native action of ``task`` for a native observation of that task.

        SB3's ``predict`` interface (returns ``(action, state)``; ``state`` and
        ``episode_start`` are unused, the policy is not recurrent), so
        ``dtail.eval.evaluate(model, env_name, task=...)`` and SB3's own
        ``evaluate_policy`` (with ``task`` bound) work on it.

        Args:
            observation: ``(d_task,)`` or a batch ``(n, d_task)`` of native observations.
            state: unused (SB3 compatibility).
            episode_start: unused (SB3 compatibility).
            task: the task's name, or 0 (source) / 1 (target); ``None``: the task of the
                current phase (the target after `train_target`).
            deterministic: the mean action (True) or a sample.

        Returns:
            ``(action, None)`` with ``action`` of shape ``(d_act,)`` or ``(n, d_act)`` in
            the task's native ``[low, high]``.

        Raises:
            ValueError: an unknown task, or an observation whose size is not the task's.
        """
        del state, episode_start
        index = self.task_index(task)
        obs = np.asarray(observation, dtype=np.float32)
        d = self._native_obs_dims[index]
        if obs.ndim not in (1, 2) or obs.shape[-1] != d:
            raise ValueError(
                f"observation for task {self.tasks[index]!r} must have shape ({d},) or "
                f"(n, {d}), got {obs.shape}"
            )
        padded = pad_observation(
            obs,
            obs_dim=self.obs_dim,
            task_index=index if self.one_hot_task else None,
            n_tasks=2 if self.one_hot_task else None,
        )
        padded = self._normalize(padded, index)
        action, _ = self.model.predict(padded, deterministic=deterministic)
        return native_action(
            action, low=self._native_lows[index], high=self._native_highs[index]
        ), None

    # ------------------------------------------------------------------------ persistence

    def _meta(self) -> dict[str, Any]:
        norm_states = dict(self._normalizer_states)
        for index, norm in self._normalizers.items():
            norm_states[index] = normalizer_state(norm)
        return {
            "format": _FORMAT,
            "format_version": _FORMAT_VERSION,
            "dtail_version": getattr(dtail, "__version__", "unknown"),
            "tasks": list(self.tasks),
            "physics": [p if p is None else dict(p) for p in self.physics],
            "seed": self.seed,
            "n_envs": self.n_envs,
            "device": str(self.device),
            "one_hot_task": self.one_hot_task,
            "tensorboard_log": self.tensorboard_log,
            "hyperparams": self.settings.raw,
            "normalize": self.settings.normalize,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "native_obs_dims": self._native_obs_dims,
            "native_lows": [lo.tolist() for lo in self._native_lows],
            "native_highs": [hi.tolist() for hi in self._native_highs],
            "native_action_dtypes": [str(lo.dtype) for lo in self._native_lows],
            "phase": self.phase,
            "records": {p: asdict(r) for p, r in self.records.items()},
            "normalizers": {str(k): v for k, v in norm_states.items()},
        }

    def save(self, path: str | Path) -> Path:
        """Write the model, optimizer, per-task normalization and phase records to ``path``.

        One zip (``.zip`` appended when ``path`` has no suffix) holding SB3's own model zip
        (``ppo.zip``: weights and Adam state) and ``meta.json``. Written to a temporary file
        and renamed, so an interrupted save leaves no half-written file.

        Returns:
            The path written.
        """
        path = Path(path)
        if not path.suffix:
            path = path.with_suffix(".zip")
        path.parent.mkdir(parents=True, exist_ok=True)
        buffer = io.BytesIO()
        self.model.save(buffer)
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("meta.json", json.dumps(self._meta(), indent=2, default=_json_default))
            archive.writestr("ppo.zip", buffer.getvalue())
        blob = with_checksum_comment(out.getvalue())
        return atomic_write(path, lambda f: f.write(blob))

    @classmethod
    def _from_meta(cls, meta: dict[str, Any], device: str | None) -> PPOFineTune:
        """An instance with everything of `meta` but the SB3 model (`load`)."""
        obj = cls.__new__(cls)
        obj.seed = int(meta["seed"])
        obj.n_envs = int(meta["n_envs"])
        obj.tasks = (meta["tasks"][0], meta["tasks"][1])
        obj.physics = (meta["physics"][0], meta["physics"][1])
        obj.one_hot_task = bool(meta["one_hot_task"])
        obj.device = device or meta["device"]
        obj.tensorboard_log = meta["tensorboard_log"]
        try:
            obj.settings = resolve_hyperparams(meta["hyperparams"], defaults={})
        except ValueError:  # e.g. a callable saved as its repr; PPO's own state is intact
            obj.settings = PPOSettings(
                policy=meta["hyperparams"].get("policy", "MlpPolicy"),
                ppo_kwargs={},
                normalize=meta["normalize"],
                raw=meta["hyperparams"],
            )
        obj.obs_dim = int(meta["obs_dim"])
        obj.act_dim = int(meta["act_dim"])
        obj._native_obs_dims = [int(d) for d in meta["native_obs_dims"]]
        obj._native_lows = [
            np.asarray(lo, dtype=dt)
            for lo, dt in zip(meta["native_lows"], meta["native_action_dtypes"], strict=True)
        ]
        obj._native_highs = [
            np.asarray(hi, dtype=dt)
            for hi, dt in zip(meta["native_highs"], meta["native_action_dtypes"], strict=True)
        ]
        obj.phase = meta["phase"]
        obj.records = {p: PhaseRecord(**r) for p, r in meta["records"].items()}
        obj._normalizers = {}
        obj._normalizer_states = {int(k): v for k, v in meta["normalizers"].items()}
        obj._new_phase = False
        return obj

    @classmethod
    def load(cls, path: str | Path, *, device: str | None = None) -> PPOFineTune:
        """Load a model written by `save`; training can continue where it stopped.

        Args:
            path: the file `save` wrote.
            device: torch device; ``None``: the saved one.

        Raises:
            FileNotFoundError: no such file.
            ValueError: not a `PPOFineTune` file (a damaged one: CRC-32 or checksum, a
                missing key, pickled code inside), or one of another format version; the
                message names `path`.
        """
        path = Path(path)
        if not path.exists() and not path.suffix and path.with_suffix(".zip").exists():
            path = path.with_suffix(".zip")
        if not path.exists():
            raise FileNotFoundError(f"no PPOFineTune file at {str(path)!r}")
        name = repr(str(path))
        what = "PPOFineTune file"
        with verify_zip(path.read_bytes(), name=name, what=what) as archive:
            if archive.comment == b"":
                warnings.warn(
                    f"{name} was saved by an older dtail without a checksum; its members "
                    "pass their CRC-32 checks, save it again to add one",
                    stacklevel=2,
                )
            try:
                meta = json.loads(archive.read("meta.json"))
                model_bytes = archive.read("ppo.zip")
            except (KeyError, ValueError) as exc:
                raise ValueError(f"{name} is not a {what}: {exc}") from exc
        if not isinstance(meta, dict):
            raise ValueError(f"{name} is not a {what}: meta.json is not a JSON object")
        if meta.get("format") != _FORMAT or meta.get("format_version") != _FORMAT_VERSION:
            raise ValueError(
                f"{str(path)!r} is not a {_FORMAT} file of format version {_FORMAT_VERSION} "
                f"(got {meta.get('format')!r} version {meta.get('format_version')!r})"
            )
        try:
            obj = cls._from_meta(meta, device)
        except KeyError as exc:
            raise ValueError(f"{name}: meta.json has no key {exc.args[0]!r}") from exc
        except (TypeError, ValueError, IndexError, AttributeError) as exc:
            raise ValueError(f"{name}: meta.json is inconsistent ({exc})") from exc
        obj.model = safe_sb3_load(  # type: ignore[assignment]
            PPO, model_bytes, name=f"{name} (its ppo.zip)", device=obj.device
        )
        if obj.phase is not None:
            # Re-attach the env of the current phase so that train_* continues; the step
            # counter continues too (its rollout restarts from a fresh reset).
            index = _PHASES.index(obj.phase)
            obj.model.set_env(obj._make_env(index))
        return obj

    @classmethod
    def from_config(cls, path: str | Path | None = None, **kwargs: Any) -> PPOFineTune:
        """Build from a baseline YAML (default: the packaged ``ppo_finetune.yaml``).

        The file's ``source``, ``target``, ``n_envs``, ``one_hot_task`` and
        ``hyperparams`` are used; ``kwargs`` (``seed`` is required) override them.
        """
        config = load_config(path)
        args: dict[str, Any] = {
            "source_task": config.get("source"),
            "target_task": config.get("target"),
            "n_envs": config.get("n_envs", 8),
            "one_hot_task": config.get("one_hot_task", False),
            "hyperparams": config.get("hyperparams") or {},
        }
        args.update(kwargs)
        if "seed" not in args:
            raise ValueError("from_config needs seed=...")
        return cls(**args)

    def __repr__(self) -> str:
        return (
            f"PPOFineTune(source={self.tasks[0]!r}, target={self.tasks[1]!r}, "
            f"phase={self.phase!r}, obs_dim={self.obs_dim}, act_dim={self.act_dim})"
        )

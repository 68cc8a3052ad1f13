"""Export `Demonstrations` to, and import them from, Minari datasets on local disk.

Nothing here downloads: `from_minari` reads a dataset already under the local Minari root
(``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``) or at a folder you name. The same
path reads a user's local D4RL Adroit datasets (``D4RL/door/human-v2``,
``D4RL/hammer/human-v2``), mapped to the tasks ``"door"`` and ``"hammer"``.

`minari` is imported inside the functions, so ``import dtail`` does not pay for it. The
mapping between the two formats is described in ``docs/data.md``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail.data.trajectory import Demonstrations, Domain, Trajectory

__all__ = ["from_minari", "minari_root", "to_minari"]

DTAIL_METADATA_KEY = "dtail"
"""Key of the dataset metadata (``data/metadata.json``) under which dtail keeps its own."""
MINARI_LAYOUT_VERSION = 1
"""Version of the dtail metadata written under `DTAIL_METADATA_KEY`."""

_ENV_ID_TASKS = {"AdroitHandDoor": "door", "AdroitHandHammer": "hammer"}
"""Gymnasium env ids (prefix before ``-v``) whose datasets map to a dtail task."""
_SUCCESS_MIN_STEPS = {"door": 25, "hammer": 25}
"""Steps with ``info["success"]`` an episode needs to count as successful (default 1)."""
_SUCCESS_KEYS = ("success", "is_success")


def minari_root(data_path: str | os.PathLike[str] | None = None) -> Path:
    """The root folder of local Minari datasets: `data_path` if given, else
    ``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets`` (as Minari resolves it)."""
    if data_path is not None:
        return Path(data_path)
    env = os.environ.get("MINARI_DATASETS_PATH")
    if env:
        return Path(env)
    return Path.home() / ".minari" / "datasets"


def _parse_id(dataset_id: str) -> tuple[str | None, str, int]:
    from minari.dataset.minari_dataset import parse_dataset_id

    if not isinstance(dataset_id, str):
        raise TypeError(f"dataset_id must be a string, got {type(dataset_id).__name__}")
    try:
        namespace, name, version = parse_dataset_id(dataset_id)
    except (ValueError, TypeError) as e:
        raise ValueError(
            f"malformed Minari dataset id {dataset_id!r}: ids look like "
            "'(namespace/)name-v<version>', e.g. 'dtail/pendulum/ppo-v0'"
        ) from e
    return namespace, name, version


# -- export ------------------------------------------------------------------------------


def _stack_infos(
    infos: Sequence[Mapping[str, Any]], dropped: set[str], prefix: str = ""
) -> dict[str, Any]:
    """Per-step dicts -> dict of ``(T, ...)`` arrays, for the keys every step has with
    numeric values of one shape (nested dicts recurse); other keys go to `dropped`."""
    keys = set(infos[0])
    for info in infos[1:]:
        dropped.update(prefix + str(k) for k in keys.symmetric_difference(info))
        keys &= set(info)
    out: dict[str, Any] = {}
    for key in sorted(k for k in keys if isinstance(k, str)):
        values = [info[key] for info in infos]
        if all(isinstance(v, Mapping) for v in values):
            sub = _stack_infos(values, dropped, f"{prefix}{key}/")
            if sub:
                out[key] = sub
            continue
        try:
            arr = np.asarray(values)
        except (ValueError, TypeError):
            arr = None
        if arr is None or arr.dtype.kind not in "biuf":
            dropped.add(prefix + key)
            continue
        out[key] = arr
    dropped.update(prefix + str(k) for k in keys if not isinstance(k, str))
    return out


def _spaces(demos: Demonstrations) -> tuple[Any, Any]:
    import gymnasium as gym

    spec = demos.env_spec
    obs_space = gym.spaces.Box(-np.inf, np.inf, (demos.obs_dim,), np.float32)
    if demos.discrete:
        n = demos.n_actions
        assert n is not None
        return obs_space, gym.spaces.Discrete(n)
    low = spec.get("act_low", -np.inf)
    high = spec.get("act_high", np.inf)
    try:
        act_space = gym.spaces.Box(
            np.broadcast_to(np.asarray(low, np.float32), (demos.act_dim,)),
            np.broadcast_to(np.asarray(high, np.float32), (demos.act_dim,)),
            dtype=np.float32,
        )
    except ValueError as e:
        raise ValueError(
            f"env_spec act_low/act_high {low!r}/{high!r} don't fit act_dim {demos.act_dim}"
        ) from e
    return obs_space, act_space


def _write_namespace_metadata(root: Path, namespace: str | None) -> None:
    """Marks each level of the namespace as a Minari namespace (as Minari itself does)."""
    if namespace is None:
        return
    parts = namespace.split("/")
    for i in range(1, len(parts) + 1):
        meta = root.joinpath(*parts[:i], "namespace_metadata.json")
        if not meta.exists():
            meta.write_text("{}")


def to_minari(
    demos: Demonstrations,
    dataset_id: str,
    *,
    data_path: str | os.PathLike[str] | None = None,
    data_format: str = "hdf5",
    overwrite: bool = False,
    description: str | None = None,
    author: str | None = None,
) -> Path:
    """Writes `demos` as a Minari dataset `dataset_id`, readable by `minari.load_dataset`
    (when `data_path` is the Minari root in use) and by `from_minari`.

    No env is registered or made: the observation space is ``Box(-inf, inf, (d_s,),
    float32)``; the action space is ``Discrete(n_actions)`` or ``Box(act_low, act_high,
    (d_a,), float32)`` (bounds from ``env_spec["act_low"/"act_high"]``, else infinite).
    Missing rewards are written as zeros. Per-step infos are written for the keys every step
    has with numeric values of one shape (others are left out, with a warning). The dtail
    metadata (task, domain, expert, seed, env_spec, version, per-episode success) is kept
    in the dataset metadata under the key ``"dtail"``.

    The dataset is built in a temporary sibling folder and renamed into place, so an
    interrupted export leaves nothing at the dataset's folder.

    Args:
        demos: the demonstrations.
        dataset_id: Minari id ``(namespace/)name-v<version>``, e.g. ``"dtail/door/ppo-v0"``.
        data_path: root folder of local Minari datasets (default: `minari_root()`); the
            dataset goes to ``<data_path>/<dataset_id>/data``.
        data_format: Minari storage format (``"hdf5"``, or ``"arrow"`` where pyarrow is
            installed).
        overwrite: replace an existing dataset of that id (else it is an error).
        description: dataset description for Minari's metadata.
        author: author for Minari's metadata.

    Returns:
        The dataset's folder ``<data_path>/<dataset_id>``.
    """
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_storage import MinariStorage

    if not isinstance(demos, Demonstrations):
        raise TypeError(f"demos must be Demonstrations, got {type(demos).__name__}")
    namespace, _, _ = _parse_id(dataset_id)
    root = minari_root(data_path)
    final = root / dataset_id
    if final.exists() and not overwrite:
        raise ValueError(
            f"a Minari dataset {dataset_id!r} already exists at {str(final)!r}; pass "
            "overwrite=True or choose another id or version"
        )
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".{final.name}.tmp-{uuid.uuid4().hex[:12]}"
    observation_space, action_space = _spaces(demos)

    dropped: set[str] = set()
    buffers = []
    for traj in demos:
        n = len(traj)
        terminations = np.zeros(n, dtype=np.bool_)
        truncations = np.zeros(n, dtype=np.bool_)
        (terminations if traj.terminal else truncations)[-1] = True
        buffers.append(
            EpisodeBuffer(
                observations=traj.obs,
                actions=traj.acts,
                rewards=traj.rews if traj.rews is not None else np.zeros(n, np.float32),  # type: ignore[arg-type]
                terminations=terminations,  # type: ignore[arg-type]
                truncations=truncations,  # type: ignore[arg-type]
                infos=_stack_infos(traj.infos, dropped) if traj.infos else None,
            )
        )
    if dropped:
        warnings.warn(
            f"infos keys {sorted(dropped)} are missing in some steps or not numeric arrays of "
            "one shape; they are not written to the Minari dataset",
            stacklevel=2,
        )
    dtail_meta = {
        "layout_version": MINARI_LAYOUT_VERSION,
        "task": demos.task,
        "domain": demos.domain.to_dict(),
        "expert": demos.expert,
        "seed": demos.seed,
        "env_spec": dict(demos.env_spec),
        "dtail_version": demos.dtail_version,
        "created": demos.created,
        "success": [t.success for t in demos],
        "has_rews": [t.rews is not None for t in demos],
    }
    metadata: dict[str, Any] = {
        "dataset_id": dataset_id,
        "minari_version": minari.__version__,
        "algorithm_name": demos.expert,
        DTAIL_METADATA_KEY: dtail_meta,
    }
    if description is not None:
        metadata["description"] = description
    if author is not None:
        metadata["author"] = {author}
    trash = final.parent / f".{final.name}.old-{uuid.uuid4().hex[:12]}"
    try:
        tmp.mkdir()
        storage = MinariStorage.new(
            tmp / "data",
            observation_space=observation_space,
            action_space=action_space,
            data_format=data_format,
        )
        storage.update_metadata(metadata)
        storage.update_episodes(buffers)
        if final.exists():
            final.rename(trash)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if trash.exists() and not final.exists():
            trash.rename(final)
        raise
    shutil.rmtree(trash, ignore_errors=True)
    _write_namespace_metadata(root, namespace)
    return final


# -- import ------------------------------------------------------------------------------


def _resolve(dataset_id_or_path: str | os.PathLike[str]) -> Path:
    """The ``data`` folder (holding ``metadata.json``) of a dataset given by path or id."""
    p = Path(os.fspath(dataset_id_or_path))
    for candidate in (p / "data", p):
        if (candidate / "metadata.json").is_file():
            return candidate
    if p.is_dir():
        raise ValueError(
            f"{str(p)!r} is a folder but holds no Minari dataset (no data/metadata.json)"
        )
    root = minari_root()
    if isinstance(dataset_id_or_path, str):
        data = root / dataset_id_or_path / "data"
        if (data / "metadata.json").is_file():
            return data
    raise FileNotFoundError(
        f"no Minari dataset {os.fspath(dataset_id_or_path)!r}: not a dataset folder, and not "
        f"an id of a dataset under the local Minari root {str(root)!r} (set "
        "MINARI_DATASETS_PATH to another root). dtail never downloads; "
        "`minari download <id>` fetches a remote dataset"
    )


def _info_leaf(value: NDArray[Any], k: int) -> Any:
    v = value[k]
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray):
        return v.copy()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _per_step_infos(
    infos: Mapping[str, Any] | None, n: int, skipped: set[str], prefix: str = ""
) -> dict[str, Any]:
    """Minari infos (dict of arrays of length T+1, reset info first, or T) -> dict of
    ``(T, ...)`` arrays aligned with the transitions; other lengths go to `skipped`."""
    out: dict[str, Any] = {}
    for key, value in (infos or {}).items():
        if isinstance(value, Mapping):
            sub = _per_step_infos(value, n, skipped, f"{prefix}{key}/")
            if sub:
                out[key] = sub
            continue
        arr = np.asarray(value)
        if arr.ndim >= 1 and arr.shape[0] == n + 1:
            out[key] = arr[1:]
        elif arr.ndim >= 1 and arr.shape[0] == n:
            out[key] = arr
        else:
            skipped.add(prefix + str(key))
    return out


def _unstack(stacked: Mapping[str, Any], k: int) -> dict[str, Any]:
    return {
        key: _unstack(v, k) if isinstance(v, Mapping) else _info_leaf(v, k)
        for key, v in stacked.items()
    }


def _default_task(dataset_id: str, env_id: str | None) -> str:
    if env_id:
        base = env_id.split("-v")[0]
        if base in _ENV_ID_TASKS:
            return _ENV_ID_TASKS[base]
    with contextlib.suppress(ValueError, TypeError):
        namespace, name, _ = _parse_id(dataset_id)
        if namespace is not None:
            parts = namespace.split("/")
            if parts[0] == "D4RL" and len(parts) > 1:
                return parts[1]
            return parts[-1]
        return name
    return dataset_id


def from_minari(
    dataset_id_or_path: str | os.PathLike[str],
    *,
    task: str | None = None,
    domain: Domain | None = None,
    expert: str | None = None,
    success_min_steps: int | None = None,
    with_infos: bool = True,
) -> Demonstrations:
    """Reads a local Minari dataset as `Demonstrations` (nothing is downloaded).

    `dataset_id_or_path` is a dataset folder (holding ``data/metadata.json``), its ``data``
    folder, or an id such as ``"D4RL/door/human-v2"`` resolved under `minari_root()`.

    A dataset written by `to_minari` comes back with all its dtail metadata. For any other
    dataset (e.g. D4RL's Adroit human data) the fields are derived: the task from the env id
    (``AdroitHandDoor`` -> ``"door"``, ``AdroitHandHammer`` -> ``"hammer"``) or the id's
    namespace (``D4RL/door/...`` -> ``"door"``), the expert from Minari's ``algorithm_name``
    or the dataset name (``human``), the domain default, and success from the per-step
    ``info["success"]`` (or ``"is_success"``): true on at least `success_min_steps` steps.
    Infos of length T+1 (Minari's DataCollector records the reset info first) are aligned to
    the T transitions by dropping the reset entry.

    Args:
        dataset_id_or_path: folder or local dataset id.
        task: task name (overrides the stored or derived one).
        domain: domain (overrides the stored one; default ``Domain()``).
        expert: expert kind (overrides the stored or derived one).
        success_min_steps: steps of ``info["success"]`` for success where dtail metadata is
            absent (default 25 for door/hammer, as their success test in DESIGN §3; else 1).
        with_infos: keep the per-step infos (False saves memory).

    Raises:
        FileNotFoundError: no such folder, nor a dataset of that id under the Minari root.
        ValueError: the dataset is malformed or its spaces are not a flat Box of states
            and a flat Box or Discrete of actions.
    """
    import gymnasium as gym
    from minari.dataset.minari_dataset import MinariDataset
    from minari.dataset.minari_storage import MinariStorage

    data_dir = _resolve(dataset_id_or_path)
    raw = MinariStorage.read_raw_metadata(data_dir)
    dataset = MinariDataset(data_dir)
    obs_space, act_space = dataset.observation_space, dataset.action_space
    if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1):
        raise ValueError(
            f"Minari dataset {dataset.id!r} has observation space {obs_space}; dtail reads "
            "flat Box observations (d_s,)"
        )
    discrete = isinstance(act_space, gym.spaces.Discrete)
    if not (discrete or (isinstance(act_space, gym.spaces.Box) and len(act_space.shape) == 1)):
        raise ValueError(
            f"Minari dataset {dataset.id!r} has action space {act_space}; dtail reads flat "
            "Box (d_a,) or Discrete actions"
        )
    act_start = int(act_space.start) if discrete else 0  # type: ignore[attr-defined]
    n_eps = dataset.total_episodes
    if n_eps == 0:
        raise ValueError(f"Minari dataset {dataset.id!r} holds no episodes")

    meta = raw.get(DTAIL_METADATA_KEY)
    if meta is not None and (
        not isinstance(meta, Mapping) or len(meta.get("success", ())) != n_eps
    ):
        raise ValueError(
            f"Minari dataset {dataset.id!r} has malformed dtail metadata (expected "
            f"{n_eps} per-episode entries)"
        )
    env_id = dataset.env_spec.id if dataset.env_spec is not None else None
    if task is None:
        task = meta["task"] if meta else _default_task(dataset.id, env_id)
    if domain is None:
        domain = Domain.from_dict(meta["domain"]) if meta else Domain()
    if expert is None:
        if meta:
            expert = meta["expert"]
        else:
            expert = raw.get("algorithm_name") or _parse_id(dataset.id)[1] or "unknown"
    if success_min_steps is None:
        success_min_steps = _SUCCESS_MIN_STEPS.get(task, 1)

    skipped: set[str] = set()
    no_success_info = False
    trajs: list[Trajectory] = []
    for i, ep in enumerate(dataset.iterate_episodes()):
        n = len(ep.rewards)
        stacked = _per_step_infos(ep.infos, n, skipped)
        if meta:
            success = bool(meta["success"][i])
            has_rews = bool(meta["has_rews"][i])
        else:
            has_rews = True
            key = next((k for k in _SUCCESS_KEYS if k in stacked), None)
            if key is None:
                no_success_info = True
                success = False
            else:
                flags = np.asarray(stacked[key]).reshape(n, -1).any(axis=1)
                success = int(np.count_nonzero(flags)) >= success_min_steps
        acts = np.asarray(ep.actions)
        if discrete:
            acts = acts.reshape(n).astype(np.int64) - act_start
        infos = tuple(_unstack(stacked, k) for k in range(n)) if with_infos and stacked else ()
        try:
            traj = Trajectory(
                obs=ep.observations,
                acts=acts,
                rews=ep.rewards if has_rews else None,
                infos=infos,
                terminal=bool(np.any(ep.terminations)),
                task=task,
                domain=domain,
                success=success,
            )
        except (ValueError, TypeError) as e:
            raise ValueError(f"Minari dataset {dataset.id!r}, episode {ep.id}: {e}") from e
        trajs.append(traj)
    if skipped:
        warnings.warn(
            f"infos keys {sorted(skipped)} of Minari dataset {dataset.id!r} have neither T "
            "nor T+1 entries; they are left out",
            stacklevel=2,
        )
    if no_success_info:
        warnings.warn(
            f"Minari dataset {dataset.id!r} has episodes without info['success'] or "
            "info['is_success']; their success is False",
            stacklevel=2,
        )

    if meta:
        env_spec = dict(meta["env_spec"])
        seed = meta["seed"]
        dtail_version = meta["dtail_version"]
        created = meta["created"]
    else:
        env_spec = {
            "env_id": env_id,
            "horizon": dataset.env_spec.max_episode_steps if dataset.env_spec else None,
            "obs_dim": int(obs_space.shape[0]),
            "act_dim": 1 if discrete else int(act_space.shape[0]),  # type: ignore[index]
            "discrete": discrete,
            "n_actions": int(act_space.n) if discrete else None,  # type: ignore[attr-defined]
            "minari_dataset_id": dataset.id,
        }
        if not discrete:
            assert isinstance(act_space, gym.spaces.Box)
            if np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high)):
                env_spec["act_low"] = act_space.low.astype(float).tolist()
                env_spec["act_high"] = act_space.high.astype(float).tolist()
        seed = None
        dtail_version = None
        created = None
    kwargs: dict[str, Any] = {}
    if dtail_version is not None:
        kwargs["dtail_version"] = dtail_version
    if created is not None:
        kwargs["created"] = created
    return Demonstrations(tuple(trajs), expert=expert, seed=seed, env_spec=env_spec, **kwargs)

"""Loading stable-baselines3 model zips and VecNormalize statistics without running code.

SB3's own ``load`` unpickles (cloudpickle) every ``data`` entry marked ``":serialized:"``
and ``VecNormalize.load`` is a plain ``pickle.load``: a crafted file runs any code. Here
both go through a `pickle.Unpickler` whose ``find_class`` only returns an allow-list of
classes (numpy arrays, dtypes and generators, gymnasium spaces, SB3's policy, buffer,
schedule and normalization classes, torch activations and optimizers); anything else, e.g.
a function pickled by value or ``os.system``, raises `ValueError`. The decoded entries are
handed to SB3 as ``custom_objects``, so SB3 itself never unpickles anything; its ``.pth``
members are read by SB3 with ``torch.load(weights_only=True)``.

Integrity: every member of the zip is read in full first (`zipfile.ZipFile.testzip`: the
zip's CRC-32 per member catches every flipped bit in the stored data), and files written by
`dtail.experts.save_expert` also carry a SHA-256 of all members (and of the VecNormalize
file beside it) in the zip's comment, verified here.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import os
import pickle
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import VecEnv, VecNormalize

__all__ = [
    "content_sha256",
    "read_sb3_zip",
    "safe_sb3_load",
    "safe_unpickle",
    "safe_vecnormalize_load",
    "verify_zip",
    "with_checksum_comment",
]

_COMMENT_PREFIX = b"dtail-checksum:"

_NUMPY = [
    (m, n)
    for m in ("numpy._core.multiarray", "numpy.core.multiarray")
    for n in ("_reconstruct", "scalar")
] + [
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.random._pickle", "__generator_ctor"),
    ("numpy.random._pickle", "__bit_generator_ctor"),
    ("numpy.random._pickle", "__randomstate_ctor"),
    ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    ("numpy.random._generator", "Generator"),
    ("numpy.random._pcg64", "PCG64"),
    ("numpy.random._pcg64", "PCG64DXSM"),
    ("numpy.random._mt19937", "MT19937"),
    ("numpy.random._philox", "Philox"),
    ("numpy.random._sfc64", "SFC64"),
    ("numpy.random.bit_generator", "SeedSequence"),
]
_ALLOWED: frozenset[tuple[str, str]] = frozenset(
    [
        *_NUMPY,
        ("numpy.dtypes", "*"),
        ("collections", "deque"),
        ("collections", "OrderedDict"),
        ("builtins", "slice"),
        ("builtins", "range"),
        ("builtins", "complex"),
        ("builtins", "set"),
        ("builtins", "frozenset"),
        *(
            ("gymnasium.spaces." + m, c)
            for m, c in (
                ("box", "Box"),
                ("discrete", "Discrete"),
                ("multi_discrete", "MultiDiscrete"),
                ("multi_binary", "MultiBinary"),
                ("dict", "Dict"),
                ("tuple", "Tuple"),
            )
        ),
        *(
            ("stable_baselines3.common.policies", c)
            for c in (
                "ActorCriticPolicy",
                "ActorCriticCnnPolicy",
                "MultiInputActorCriticPolicy",
            )
        ),
        *(
            ("stable_baselines3.sac.policies", c)
            for c in ("SACPolicy", "CnnPolicy", "MultiInputPolicy")
        ),
        *(
            ("stable_baselines3.common.buffers", c)
            for c in ("RolloutBuffer", "DictRolloutBuffer", "ReplayBuffer", "DictReplayBuffer")
        ),
        *(
            ("stable_baselines3.common.utils", c)
            for c in ("FloatSchedule", "ConstantSchedule", "LinearSchedule")
        ),
        ("stable_baselines3.common.type_aliases", "TrainFreq"),
        ("stable_baselines3.common.type_aliases", "TrainFrequencyUnit"),
        ("stable_baselines3.common.running_mean_std", "RunningMeanStd"),
        ("stable_baselines3.common.vec_env.vec_normalize", "VecNormalize"),
        *(
            ("torch.nn.modules.activation", c)
            for c in ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
        ),
        *(
            ("torch.optim." + m, c)
            for m, c in (("adam", "Adam"), ("rmsprop", "RMSprop"), ("sgd", "SGD"))
        ),
    ]
)


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED or (module == "numpy.dtypes" and name.endswith("DType")):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(
            f"it would load {module}.{name}, which is not on dtail's allow-list (code or an "
            "unknown class)"
        )


def safe_unpickle(data: bytes) -> Any:
    """`pickle.loads` restricted to the module's allow-list of classes; anything else
    raises `pickle.UnpicklingError` before it is imported or called."""
    return _RestrictedUnpickler(io.BytesIO(data)).load()


def content_sha256(archive: zipfile.ZipFile, extra: bytes = b"") -> str:
    """SHA-256 over every member's name and bytes (in name order), then `extra`."""
    h = hashlib.sha256()
    for name in sorted(archive.namelist()):
        blob = archive.read(name)
        h.update(f"{name}|{len(blob)}|".encode())
        h.update(blob)
    h.update(extra)
    return h.hexdigest()


def with_checksum_comment(zip_bytes: bytes, *, extra: bytes = b"") -> bytes:
    """`zip_bytes` with the archive comment set to the `content_sha256` of its members
    (and of `extra`, e.g. the VecNormalize file saved beside it)."""
    with zipfile.ZipFile(io.BytesIO(zip_bytes)) as archive:
        digest = content_sha256(archive, extra)
    out = io.BytesIO(zip_bytes)
    with zipfile.ZipFile(out, "a") as archive:
        archive.comment = (
            _COMMENT_PREFIX
            + json.dumps({"sha256": digest, "extra": bool(extra)}, sort_keys=True).encode()
        )
    return out.getvalue()


def verify_zip(blob: bytes, *, name: str, what: str, extra: bytes | None = None) -> zipfile.ZipFile:
    """Opens the zip in `blob` after reading every member in full (CRC-32 checked) and,
    where its comment holds a dtail checksum (`with_checksum_comment`), verifying it
    (`extra`: the bytes of the VecNormalize file beside it, if the checksum covers one).
    Any damage is a `ValueError` naming `name`."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(blob))
        broken = archive.testzip()
        if broken is not None:
            raise ValueError(f"member {broken!r} fails its CRC-32 check")
        comment = archive.comment
        if comment.startswith(_COMMENT_PREFIX):
            stored = json.loads(comment[len(_COMMENT_PREFIX) :])
            if not isinstance(stored, dict):
                raise ValueError("its checksum comment is not a JSON object")
            if stored.get("extra") and extra is None:
                raise ValueError(
                    "its checksum covers a VecNormalize file beside it, which is missing"
                )
            actual = content_sha256(archive, (extra or b"") if stored.get("extra") else b"")
            if stored.get("sha256") != actual:
                raise ValueError(
                    "checksum mismatch: the zip (or the VecNormalize file beside it) was "
                    "modified or corrupted"
                )
        elif comment:
            raise ValueError("its zip comment is not a dtail checksum")
    except ValueError as e:
        raise ValueError(f"{name} is not a {what}, or a damaged one: {e}") from e
    except Exception as e:  # BadZipFile, RuntimeError (encrypted flag), zlib.error, ...
        raise ValueError(
            f"{name} is not a {what}, or a damaged one: {type(e).__name__}: {e}"
        ) from e
    return archive


def read_sb3_zip(
    source: str | os.PathLike[str] | bytes,
    *,
    name: str,
    what: str = "stable-baselines3 model zip",
    extra: bytes | None = None,
) -> dict[str, Any]:
    """Reads and verifies (`verify_zip`) an SB3 zip; returns its ``data`` JSON, nothing
    unpickled. Any damage is a `ValueError` naming `name`."""
    blob = source if isinstance(source, bytes) else Path(source).read_bytes()
    with verify_zip(blob, name=name, what=what, extra=extra) as archive:
        try:
            data = json.loads(archive.read("data"))
        except Exception as e:
            raise ValueError(
                f"{name} is not a {what}: no JSON 'data' member ({type(e).__name__}: {e})"
            ) from e
    if not isinstance(data, dict):
        raise ValueError(f"{name} is not a {what}: its 'data' member is not a dict")
    return data


def _custom_objects(data: Mapping[str, Any], name: str) -> dict[str, Any]:
    """Every ``":serialized:"`` entry of SB3's ``data``, decoded by `safe_unpickle`."""
    out: dict[str, Any] = {}
    for key, item in data.items():
        if isinstance(item, dict) and ":serialized:" in item:
            try:
                out[key] = safe_unpickle(base64.b64decode(str(item[":serialized:"]).encode()))
            except Exception as e:
                raise ValueError(
                    f"{name}: entry {key!r} of its 'data' cannot be loaded safely ({e})"
                ) from e
    return out


def safe_sb3_load(
    cls: type[BaseAlgorithm],
    source: str | os.PathLike[str] | bytes,
    *,
    name: str,
    what: str = "stable-baselines3 model zip",
    extra: bytes | None = None,
    **kwargs: Any,
) -> BaseAlgorithm:
    """``cls.load(source, custom_objects=..., **kwargs)`` where SB3 unpickles nothing:
    `read_sb3_zip` verifies the zip, `safe_unpickle` decodes its serialized entries. Errors
    are `ValueError` naming `name`."""
    data = read_sb3_zip(source, name=name, what=what, extra=extra)
    custom = _custom_objects(data, name)
    file: Path | io.BytesIO = io.BytesIO(source) if isinstance(source, bytes) else Path(source)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Could not deserialize object")
            return cls.load(file, custom_objects=custom, **kwargs)
    except (KeyError, TypeError, AttributeError, RuntimeError, AssertionError) as e:
        raise ValueError(
            f"{name} is not a {what}, or a damaged one: {type(e).__name__}: {e}"
        ) from e
    except ValueError as e:
        if name in str(e):
            raise
        raise ValueError(f"{name} is not a {what}, or a damaged one: {e}") from e


def safe_vecnormalize_load(data: bytes, venv: VecEnv, *, name: str) -> VecNormalize:
    """``VecNormalize.load`` for the bytes of its pickle, through `safe_unpickle`."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        obj = safe_unpickle(data)
    except Exception as e:
        raise ValueError(
            f"{name} is not readable VecNormalize statistics: {type(e).__name__}: {e}"
        ) from e
    if not isinstance(obj, VecNormalize):
        raise ValueError(
            f"{name} is not readable VecNormalize statistics: it holds a {type(obj).__name__}"
        )
    try:
        obj.set_venv(venv)
    except Exception as e:
        raise ValueError(f"{name}: its VecNormalize statistics do not fit the env ({e})") from e
    return obj

"""Property / fuzz tests over dtail's public entries (issue 11's standing battery).

Every entry, given anything, either does its job or raises one of the documented errors
(`ValueError`, `TypeError`, `FileNotFoundError`); nothing aborts the interpreter, nothing
raises pyo3's `PanicException`, and a corrupted file never loads as something else.

Not collected by the default test run (the file name has no `test_` prefix):
`tests/reliability/test_battery.py` runs it in a subprocess, on a bounded budget
(`DTAIL_FUZZ_EXAMPLES`, default 40 examples per property), and asserts that the
interpreter survived. Run it alone, with a bigger budget:

    DTAIL_FUZZ_EXAMPLES=500 .venv/bin/pytest tests/reliability/fuzz_entries.py -q
"""

from __future__ import annotations

import io
import os
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dtail import rewards
from dtail.adaptation import make_schedule
from dtail.data import Demonstrations, ReplayBuffer, Trajectory, load_demos, save_demos
from dtail.features import FeatureLayout, TaskSpec, build_inputs
from dtail.losses import bce_with_logits, contrastive_cosine, feature_distance

settings.register_profile(
    "battery",
    max_examples=int(os.environ.get("DTAIL_FUZZ_EXAMPLES", "40")),
    deadline=None,
    derandomize=True,  # the same examples on every CI run
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile("battery")

DOCUMENTED = (ValueError, TypeError)

# sizes are either small (legal, cheap) or far beyond any allocation limit
SIZES = st.one_of(
    st.integers(-3, 64),
    st.integers(2**31, 2**70),
    st.sampled_from([2**40, 2**62, 2**63 - 1, 2**64 - 1, -(2**63)]),
    st.sampled_from([np.uint64(2**64 - 1), np.int64(-1), np.uint32(7), 3.0, 2.5, True]),
)
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=32)


def arrays(rows: int, cols: int) -> st.SearchStrategy[np.ndarray]:
    return st.lists(FLOATS, min_size=rows * cols, max_size=rows * cols).map(
        lambda v: np.asarray(v, np.float32).reshape(rows, cols)
    )


# -- the Rust buffer ------------------------------------------------------------------


@given(capacity=SIZES, obs_dim=SIZES, act_dim=SIZES, seed=SIZES)
def test_buffer_construction(capacity, obs_dim, act_dim, seed) -> None:
    try:
        buf = ReplayBuffer(capacity, obs_dim, act_dim, seed=seed)
    except DOCUMENTED:
        return
    assert buf.capacity >= 1 and len(buf) == 0


@given(
    n=st.integers(1, 5),
    t=SIZES,
    episode=SIZES,
    task=SIZES,
    batch=SIZES,
    data=st.data(),
)
def test_buffer_add_and_sample(n, t, episode, task, batch, data) -> None:
    buf = ReplayBuffer(16, 3, 2, seed=0)
    obs = data.draw(arrays(n, 3))
    try:
        buf.add(obs, data.draw(arrays(n, 2)), 0.0, obs, 0.0, episode=episode, t=t, task=task)
    except DOCUMENTED:
        assert len(buf) == 0  # a refused add stores nothing
    else:
        # what was stored is what was given: no integer wrapped around
        assert int(buf.t[-1]) == int(t) and int(buf.episode[-1]) == int(episode)
    buf.add(np.zeros((2, 3)), np.zeros((2, 2)), 0.0, np.zeros((2, 3)), 0.0, episode=0, t=0)
    for call in (lambda: buf.sample(batch), lambda: buf.sample_aligned(batch, t)):
        try:
            out = call()
        except DOCUMENTED:
            continue
        assert out.obs.shape == (int(batch), 3)


# -- losses, rewards, features -----------------------------------------------------------


@given(rows=st.integers(0, 4), cols=st.integers(0, 4), rows_b=st.integers(0, 4), data=st.data())
def test_losses(rows, cols, rows_b, data) -> None:
    a = torch.from_numpy(data.draw(arrays(rows, cols)))
    b = torch.from_numpy(data.draw(arrays(rows_b, cols)))
    same = data.draw(st.lists(st.booleans(), min_size=0, max_size=5))
    p = data.draw(st.sampled_from([1, 2, 0.5, 0, -1, float("nan"), float("inf")]))
    for call in (
        lambda: contrastive_cosine(a, b, np.asarray(same, bool)),
        lambda: feature_distance(a, b, p),
        lambda: bce_with_logits(a, b),
    ):
        try:
            out = call()
        except DOCUMENTED:
            continue
        assert out.shape == ()


@given(rows=st.integers(0, 6), kind=st.sampled_from(["gail", "airl", "foo", ""]), data=st.data())
def test_rewards(rows, kind, data) -> None:
    logits = data.draw(arrays(rows, 1)).reshape(-1)
    try:
        out = rewards.from_logits(logits, kind)
    except DOCUMENTED:
        assert kind not in ("gail", "airl")
        return
    assert out.shape == logits.shape


@given(
    dims=st.lists(st.tuples(SIZES, SIZES, st.booleans()), min_size=0, max_size=3),
    task=SIZES,
    rows=st.integers(0, 4),
    data=st.data(),
)
def test_features(dims, task, rows, data) -> None:
    try:
        layout = FeatureLayout([TaskSpec(o, a, d) for o, a, d in dims])
    except DOCUMENTED:
        return
    obs_cols = data.draw(st.integers(0, layout.max_obs_dim + 1))
    obs = data.draw(arrays(rows, obs_cols))
    act = data.draw(arrays(rows, layout.max_act_dim))
    try:
        out = build_inputs(obs, act, task=task, layout=layout)
    except DOCUMENTED:
        return
    assert out.shape == (rows, layout.width)


# -- schedules ----------------------------------------------------------------------------

PARAM_VALUES = st.one_of(FLOATS, st.integers(-(2**70), 2**70), st.text(max_size=4), st.none())


@given(
    name=st.sampled_from(["bernoulli", "forgetting_curve", "never", "foo"]),
    params=st.dictionaries(
        st.sampled_from(["lam", "initial_strength", "growth", "threshold", "x"]),
        PARAM_VALUES,
        max_size=3,
    ),
    seed=SIZES,
)
def test_schedules(name, params, seed) -> None:
    try:
        sched = make_schedule(name, seed=seed, **params)
    except DOCUMENTED:
        return
    decisions = [sched.step() for _ in range(5)]
    assert all(isinstance(d, bool) for d in decisions)
    again = make_schedule(name, seed=seed, **params)
    again.load_state_dict(sched.state_dict())
    assert again.state_dict() == sched.state_dict()


# -- files: demonstrations and checkpoints -----------------------------------------------


def _demos() -> Demonstrations:
    rng = np.random.default_rng(0)
    trajs = [
        Trajectory(
            obs=rng.standard_normal((6, 3)).astype(np.float32),
            acts=rng.uniform(-2, 2, (5, 1)).astype(np.float32),
            rews=np.ones(5, np.float32),
            task="pendulum",
            success=True,
        )
        for _ in range(2)
    ]
    return Demonstrations(trajs, expert="scripted", seed=0)


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory) -> tuple[Path, bytes]:
    path = save_demos(_demos(), tmp_path_factory.mktemp("d") / "demos.npz")
    return Path(path), Path(path).read_bytes()


def _flip(data: bytes, bit: int) -> bytes:
    out = bytearray(data)
    out[(bit // 8) % len(out)] ^= 1 << (bit % 8)
    return bytes(out)


def _same_demos(a: Demonstrations, b: Demonstrations) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x.obs, y.obs) and np.array_equal(x.acts, y.acts)
        for x, y in zip(a, b, strict=True)
    )


@given(bits=st.lists(st.integers(0, 2**40), min_size=1, max_size=3))
def test_demos_loader_never_loads_damage(demo_file, tmp_path_factory, bits) -> None:
    _, data = demo_file
    for bit in bits:
        data = _flip(data, bit)
    bad = tmp_path_factory.mktemp("bad") / "demos.npz"
    bad.write_bytes(data)
    try:
        loaded = load_demos(bad)
    except ValueError as e:
        assert str(bad) in str(e)  # the error names the user's file
        return
    assert _same_demos(loaded, _demos())  # only a flip that changed nothing may load


@given(blob=st.binary(max_size=300))
def test_demos_loader_on_arbitrary_bytes(tmp_path_factory, blob) -> None:
    path = tmp_path_factory.mktemp("raw") / "demos.npz"
    path.write_bytes(blob)
    with pytest.raises(ValueError):
        load_demos(path)


@given(names=st.lists(st.text(min_size=1, max_size=8), max_size=4), blob=st.binary(max_size=64))
def test_demos_loader_on_foreign_zips(tmp_path_factory, names, blob) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # duplicate names are part of the fuzz
        for name in names:
            z.writestr(name, blob)
    path = tmp_path_factory.mktemp("zip") / "demos.npz"
    path.write_bytes(buf.getvalue())
    with pytest.raises(ValueError):
        load_demos(path)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, tuple[type, bytes, np.ndarray]]:
    """Tiny saved DTAIL-GAN, GAIL and BC: (class, file bytes, deterministic actions)."""
    from dtail.agents import DTAILGAN, GAIL
    from dtail.baselines import BC

    demos = _demos()
    obs = np.zeros((4, 3), np.float32)
    tiny = {"n_envs": 1, "n_steps": 8, "batch_size": 8, "eval_every": 0}
    out = {}
    folder = tmp_path_factory.mktemp("ckpt")
    for name, model in (
        ("dtail", DTAILGAN("pendulum", demos, config=tiny, seed=0)),
        ("gail", GAIL("pendulum", demos, config=tiny, seed=0)),
        ("bc", BC("pendulum", demos, seed=0)),
    ):
        path = folder / f"{name}.pt"
        model.save(path)
        out[name] = (type(model), path.read_bytes(), model.predict(obs)[0])
    return out


@given(which=st.sampled_from(["dtail", "gail", "bc"]), bit=st.integers(0, 2**40))
def test_checkpoint_loaders_never_load_damage(checkpoints, tmp_path_factory, which, bit) -> None:
    cls, data, actions = checkpoints[which]
    bad = tmp_path_factory.mktemp("bad") / f"{which}.pt"
    bad.write_bytes(_flip(data, bit))
    try:
        model = cls.load(bad)
    except ValueError as e:
        assert str(bad) in str(e)
        return
    assert np.array_equal(model.predict(np.zeros((4, 3), np.float32))[0], actions)


@given(which=st.sampled_from(["dtail", "gail", "bc"]), blob=st.binary(max_size=300))
def test_checkpoint_loaders_on_arbitrary_bytes(checkpoints, tmp_path_factory, which, blob) -> None:
    cls = checkpoints[which][0]
    path = tmp_path_factory.mktemp("raw") / f"{which}.pt"
    path.write_bytes(blob)
    with pytest.raises(ValueError):
        cls.load(path)


# -- environments -------------------------------------------------------------------------


@given(
    name=st.sampled_from(["pendulum", "cartpole-continuous", "window-open", "nope"]),
    scale=st.one_of(FLOATS.map(float), st.text(max_size=3), st.integers(-(2**70), 2**70)),
    kind=st.sampled_from(["body_mass", "geom_friction", "dof_damping", "gravity"]),
    part=st.sampled_from(["pole", "pole2", "hinge", "body:pole", "", "world"]),
    seed=SIZES,
)
def test_envs(name, scale, kind, part, seed) -> None:
    from dtail.envs import make_env

    value = [scale, scale, scale] if kind == "geom_friction" else scale
    try:
        env = make_env(name, physics={kind: {part: value}})
    except DOCUMENTED:
        return
    try:
        try:
            obs, _ = env.reset(seed=seed)
        except DOCUMENTED:
            return
        assert np.all(np.isfinite(obs))
        obs, *_ = env.step(env.action_space.sample())
        assert obs.shape == env.observation_space.shape
    finally:
        env.close()

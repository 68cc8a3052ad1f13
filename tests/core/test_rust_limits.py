"""Issue 11, part A: every Rust entry bounds what it allocates, range-checks its integers,
and lets no panic or abort cross the FFI boundary.

Each dangerous call runs in a child interpreter (an abort would kill pytest itself), which
prints one JSON line per call: the exception type (or "ok") and its message. The tests
assert that the child survived (exit status 0, every line printed) and what each call
raised.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import textwrap

import numpy as np

from dtail import _rust
from dtail.data import ReplayBuffer

# what every child runs first: `probe(label, fn)` records how `fn()` ended
PRELUDE = """
import json, sys
import numpy as np
from dtail import _rust

def probe(label, fn):
    try:
        fn()
        out = {"label": label, "type": "ok", "message": ""}
    except BaseException as e:  # PanicException is a BaseException: record it too
        out = {"label": label, "type": type(e).__name__, "message": str(e),
               "is_exception": isinstance(e, Exception)}
    print(json.dumps(out), flush=True)

def filled_buffer():
    from dtail.data import ReplayBuffer
    b = ReplayBuffer(16, 3, 2, seed=0)
    b.add(np.zeros((4, 3)), np.zeros((4, 2)), 0.0, np.zeros((4, 3)), 0.0, episode=0,
          t=np.arange(4), task=np.array([0, 0, 1, 1]))
    return b
"""

INT64 = "[-9223372036854775808, 9223372036854775807] (int64)"


def run_child(body: str) -> dict[str, dict[str, object]]:
    """Runs `body` after PRELUDE in a fresh interpreter; asserts it survived."""
    code = PRELUDE + textwrap.dedent(body) + "\nprint('CHILD-DONE', flush=True)\n"
    # cwd outside the checkout: `python -c` puts the cwd first on sys.path, and the source
    # tree's dtail/ (without the built extension, in a non-editable install) would shadow
    # the installed package
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tempfile.gettempdir(),
    )
    assert proc.returncode == 0, (
        f"the interpreter did not survive (exit status {proc.returncode}):\n"
        f"{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    )
    lines = proc.stdout.splitlines()
    assert lines and lines[-1] == "CHILD-DONE", proc.stdout[-2000:]
    results = [json.loads(line) for line in lines[:-1] if line.startswith("{")]
    return {r["label"]: r for r in results}


def assert_value_error(result: dict[str, object], *needles: str) -> None:
    assert result["type"] == "ValueError", result
    for needle in needles:
        assert needle in str(result["message"]), (needle, result)


# -- item 1 ---------------------------------------------------------------------------------


def test_item1_huge_sample_sizes_are_a_value_error_naming_the_limit_not_an_abort() -> None:
    results = run_child(
        """
        b = filled_buffer()
        for n in (2**40, 2**62, 2**63 - 1, 2**64, 2**200):
            probe(f"sample {n}", lambda: b.sample(n))
            probe(f"sample_aligned {n}", lambda: b.sample_aligned(n, t=0))
            probe(f"sample task {n}", lambda: b.sample(n, task=1))
            probe(f"core {n}", lambda: b._core.sample(n, None))
        probe("sample uint64 max", lambda: b.sample(np.uint64(2**64 - 1)))
        probe("buffer storage", lambda: _rust.ReplayBuffer(2**32 - 1, 2**20, 1, 0))
        probe("stats dim", lambda: _rust.RunningMeanStd(_rust.MAX_DIM + 1))
        # the buffer still works after every refusal
        probe("sample 5", lambda: b.sample(5))
        """
    )
    huge = [k for k in results if k.startswith(("sample", "core")) and k != "sample 5"]
    assert len(huge) == 21
    for label in huge:
        assert_value_error(results[label], "batch_size", "MAX_ALLOC_BYTES", "16 GiB")
    assert_value_error(results["buffer storage"], "capacity 4294967295", "MAX_ALLOC_BYTES")
    assert_value_error(results["stats dim"], "dim", "MAX_DIM")
    assert results["sample 5"]["type"] == "ok"


def test_item1_no_panic_crosses_the_ffi_boundary() -> None:
    """The guard every entry runs under turns a Rust panic into a RuntimeError (an
    `Exception`), never pyo3's PanicException (a BaseException)."""
    results = run_child(
        """
        probe("panic", lambda: _rust._panic_for_tests("boom 42"))
        # a pre-fix panic: capacity overflow of sample(2**62)
        probe("sample 2**62", lambda: filled_buffer().sample(2**62))
        """
    )
    panic = results["panic"]
    assert panic["type"] == "RuntimeError" and panic["is_exception"], panic
    assert "boom 42" in str(panic["message"]) and "internal error" in str(panic["message"])
    assert_value_error(results["sample 2**62"], "MAX_ALLOC_BYTES")


def test_item1_forged_buffer_file_headers_are_refused_before_allocating(tmp_path) -> None:
    """A buffer file whose header (with a valid checksum) claims a huge buffer is a
    ValueError naming the file and the limit, not an abort."""
    import struct
    import zlib

    def forged(capacity: int, obs_dim: int, act_dim: int) -> bytes:
        body = b"DTAILRB\0" + struct.pack("<I", 1)
        body += struct.pack("<5Q", capacity, obs_dim, act_dim, 0, 0)
        body += struct.pack("<4Q", 1, 2, 3, 4)
        return body + struct.pack("<I", zlib.crc32(body))

    cases = {
        "huge": forged(2**32 - 1, 2**20, 1),
        "dims": forged(4, 2**64 - 1, 1),
        "wrap": forged(4, 2**63, 2**63),
    }
    paths = {}
    for name, data in cases.items():
        paths[name] = tmp_path / f"{name}.rb"
        paths[name].write_bytes(data)
    results = run_child(
        f"""
        from dtail.data import ReplayBuffer
        for name, path in { ({k: str(v) for k, v in paths.items()})!r}.items():
            probe(name, lambda: ReplayBuffer.load(path))
        """
    )
    assert_value_error(results["huge"], str(paths["huge"]), "MAX_ALLOC_BYTES")
    assert_value_error(results["dims"], str(paths["dims"]))
    assert_value_error(results["wrap"], str(paths["wrap"]))
    # and a real file of the same format still loads
    buf = ReplayBuffer(4, 2, 1, seed=0)
    buf.add(np.zeros(2), np.zeros(1), 1.0, np.zeros(2), 0.0, episode=0, t=0)
    buf.save(tmp_path / "ok.rb")
    assert len(ReplayBuffer.load(tmp_path / "ok.rb")) == 1


# -- item 12 (part A) -----------------------------------------------------------------------


def test_item12_out_of_range_integers_are_a_value_error_naming_argument_and_range() -> None:
    results = run_child(
        """
        b = filled_buffer()
        row = (np.zeros(3), np.zeros(2), 0.0, np.zeros(3), 0.0)
        u64max = np.uint64(2**64 - 1)
        probe("add t uint64", lambda: b.add(*row, episode=0, t=u64max))
        probe("add t uint64 array", lambda: b.add(*row, episode=0, t=np.array([u64max])))
        probe("add episode 2**63", lambda: b.add(*row, episode=2**63, t=0))
        probe("add task -2**63-1", lambda: b.add(*row, episode=0, t=0, task=-(2**63) - 1))
        probe("add t 1e300", lambda: b.add(*row, episode=0, t=1e300))
        probe("add task list", lambda: b.add(*row, episode=0, t=0, task=[2**64]))
        probe("core add t uint64",
              lambda: b._core.add(*(np.zeros((1, 3), np.float32), np.zeros((1, 2), np.float32),
                                    0.0, np.zeros((1, 3), np.float32), 0.0), 0, u64max, 0))
        probe("aligned t uint64", lambda: b.sample_aligned(2, t=u64max))
        probe("aligned t 2**63", lambda: b.sample_aligned(2, t=2**63))
        probe("sample task 2**64", lambda: b.sample(2, task=2**64))
        probe("aligned task uint64", lambda: b.sample_aligned(2, t=0, task=u64max))
        print(json.dumps({"label": "state", "type": "state", "message": "",
                          "len": len(b), "t": b.t.tolist(), "task": b.task.tolist()}))
        """
    )
    names = {
        "add t uint64": "t",
        "add t uint64 array": "t",
        "add episode 2**63": "episode",
        "add task -2**63-1": "task",
        "add t 1e300": "t",
        "add task list": "task",
        "core add t uint64": "t",
        "aligned t uint64": "t",
        "aligned t 2**63": "t",
        "sample task 2**64": "task",
        "aligned task uint64": "task",
    }
    for label, arg in names.items():
        assert_value_error(results[label], f"{arg} must be an integer in", INT64)
    # nothing was stored by a refused add: no -1 from a wrapped uint64
    state = results["state"]
    assert state["len"] == 4 and state["t"] == [0, 1, 2, 3] and state["task"] == [0, 0, 1, 1]


def test_item12_in_range_numpy_integers_still_work() -> None:
    buf = ReplayBuffer(8, 1, 1, seed=0)
    big = np.uint64(2**63 - 1)
    buf.add(np.zeros(1), np.zeros(1), 0.0, np.zeros(1), 0.0, episode=np.uint32(7), t=big)
    buf.add(np.zeros(1), np.zeros(1), 0.0, np.zeros(1), 0.0, episode=1, t=np.array([-(2**63)]))
    assert buf.t.tolist() == [2**63 - 1, -(2**63)]
    assert buf.episode.tolist() == [7, 1]
    assert buf.sample_aligned(np.int64(3), t=np.uint64(2**63 - 1)).t.tolist() == [2**63 - 1] * 3


# -- the class: a sweep of every Rust entry ---------------------------------------------------

HOSTILE = [2**40, 2**62, 2**63 - 1, 2**64 - 1, 2**64, "u64max", -1, -(2**63) - 1, 2**200, "nan"]
"""Values every entry is swept with ("u64max" is np.uint64(2**64 - 1), "nan" float('nan'))."""

# (entry, argument, kind): kind says which values are out of the argument's range
# ("size": all of HOSTILE; "int64"; "uint64")
SWEPT = [
    ("ReplayBuffer", "capacity", "size"),
    ("ReplayBuffer", "obs_dim", "size"),
    ("ReplayBuffer", "act_dim", "size"),
    ("ReplayBuffer", "seed", "uint64"),
    ("ReplayBuffer.sample", "batch_size", "size"),
    ("ReplayBuffer.sample", "task", "int64"),
    ("ReplayBuffer.sample_aligned", "batch_size", "size"),
    ("ReplayBuffer.sample_aligned", "t", "int64"),
    ("ReplayBuffer.sample_aligned", "task", "int64"),
    ("ReplayBuffer.add", "episode", "int64"),
    ("ReplayBuffer.add", "t", "int64"),
    ("ReplayBuffer.add", "task", "int64"),
    ("ReplayBuffer.rng_state", "rng_state", "uint64"),
    ("RunningMeanStd", "dim", "size"),
    ("FeatureLayout", "obs_dim", "size"),
    ("FeatureLayout", "act_dim", "size"),
    ("build_inputs", "task", "int64"),
    ("BernoulliSchedule", "seed", "uint64"),
    ("BernoulliSchedule.restore", "rng_state", "uint64"),
    ("BernoulliSchedule.restore", "steps", "uint64"),
    ("BernoulliSchedule.restore", "reviews", "uint64"),
    ("ForgettingCurveSchedule.restore", "since_review", "uint64"),
    ("ForgettingCurveSchedule.restore", "steps", "uint64"),
    ("ForgettingCurveSchedule.restore", "reviews", "uint64"),
    # the Python wrappers over the same entries
    ("dtail.ReplayBuffer.sample", "batch_size", "size"),
    ("dtail.ReplayBuffer.sample_aligned", "t", "int64"),
    ("dtail.ReplayBuffer.add", "t", "int64"),
    ("dtail.ReplayBuffer.add", "episode", "int64"),
    ("dtail.build_inputs", "task", "int64"),
    ("dtail.build_inputs", "task_ids", "int64"),
]

SWEEP_CHILD = """
import torch
from dtail import features, losses
from dtail.data import ReplayBuffer
HOSTILE = %r
f32 = lambda *s: np.zeros(s, np.float32)
row = (f32(1, 3), f32(1, 2), 0.0, f32(1, 3), 0.0)

def value(v):
    return {"u64max": np.uint64(2**64 - 1), "nan": float("nan")}.get(v, v)

def core_add(v, which):
    b = filled_buffer()
    ints = {"episode": 0, "t": 0, "task": 0}
    ints[which] = v
    b._core.add(*row, ints["episode"], ints["t"], ints["task"])
    return int(b._core.view(which)[-1])  # what was stored

def py_add(v, which):
    b = filled_buffer()
    ints = {"episode": 0, "t": 0}
    ints[which] = v
    b.add(np.zeros(3), np.zeros(2), 0.0, np.zeros(3), 0.0, **ints)
    return int(getattr(b, which)[-1])

layout = features.FeatureLayout([features.TaskSpec(2, 1)])
core_layout = _rust.FeatureLayout([(2, 1, False)])
entries = {
    "ReplayBuffer.capacity": lambda v: _rust.ReplayBuffer(v, 2, 1, 0),
    "ReplayBuffer.obs_dim": lambda v: _rust.ReplayBuffer(4, v, 1, 0),
    "ReplayBuffer.act_dim": lambda v: _rust.ReplayBuffer(4, 2, v, 0),
    "ReplayBuffer.seed": lambda v: _rust.ReplayBuffer(4, 2, 1, v),
    "ReplayBuffer.sample.batch_size": lambda v: filled_buffer()._core.sample(v, None),
    "ReplayBuffer.sample.task": lambda v: filled_buffer()._core.sample(1, v),
    "ReplayBuffer.sample_aligned.batch_size":
        lambda v: filled_buffer()._core.sample_aligned(v, 0, None),
    "ReplayBuffer.sample_aligned.t": lambda v: filled_buffer()._core.sample_aligned(1, v, None),
    "ReplayBuffer.sample_aligned.task": lambda v: filled_buffer()._core.sample_aligned(1, 0, v),
    "ReplayBuffer.add.episode": lambda v: core_add(v, "episode"),
    "ReplayBuffer.add.t": lambda v: core_add(v, "t"),
    "ReplayBuffer.add.task": lambda v: core_add(v, "task"),
    "ReplayBuffer.rng_state.rng_state":
        lambda v: setattr(filled_buffer()._core, "rng_state", [1, 2, 3, v]),
    "RunningMeanStd.dim": lambda v: _rust.RunningMeanStd(v),
    "FeatureLayout.obs_dim": lambda v: _rust.FeatureLayout([(v, 1, False)]),
    "FeatureLayout.act_dim": lambda v: _rust.FeatureLayout([(2, v, True)]),
    "build_inputs.task": lambda v: _rust.build_inputs(
        core_layout, f32(1, 2), f32(1, 1), v, None, None, 1e-8, None, f32(1, 3)),
    "BernoulliSchedule.seed": lambda v: _rust.BernoulliSchedule(0.5, v),
    "BernoulliSchedule.restore.rng_state":
        lambda v: _rust.BernoulliSchedule(0.5, 0).restore(0.5, [v, 1, 1, 1], 0, 0),
    "BernoulliSchedule.restore.steps":
        lambda v: _rust.BernoulliSchedule(0.5, 0).restore(0.5, [1, 1, 1, 1], v, 0),
    "BernoulliSchedule.restore.reviews":
        lambda v: _rust.BernoulliSchedule(0.5, 0).restore(0.5, [1, 1, 1, 1], 2**64 - 1, v),
    "ForgettingCurveSchedule.restore.since_review": lambda v: _rust.ForgettingCurveSchedule(
        2.0, 2.0, 0.5).restore(2.0, 2.0, 0.5, 2.0, v, 2**64 - 1, 0),
    "ForgettingCurveSchedule.restore.steps": lambda v: _rust.ForgettingCurveSchedule(
        2.0, 2.0, 0.5).restore(2.0, 2.0, 0.5, 2.0, 0, v, 0),
    "ForgettingCurveSchedule.restore.reviews": lambda v: _rust.ForgettingCurveSchedule(
        2.0, 2.0, 0.5).restore(2.0, 2.0, 0.5, 2.0, 0, 2**64 - 1, v),
    "dtail.ReplayBuffer.sample.batch_size": lambda v: filled_buffer().sample(v),
    "dtail.ReplayBuffer.sample_aligned.t": lambda v: filled_buffer().sample_aligned(1, v),
    "dtail.ReplayBuffer.add.t": lambda v: py_add(v, "t"),
    "dtail.ReplayBuffer.add.episode": lambda v: py_add(v, "episode"),
    "dtail.build_inputs.task": lambda v: features.build_inputs(
        np.zeros((1, 2)), np.zeros((1, 1)), task=v, layout=layout),
    "dtail.build_inputs.task_ids": lambda v: features.build_inputs(
        np.zeros((1, 2)), np.zeros((1, 1)), task=np.array([v]), layout=layout),
}

def stored(label, call):
    try:
        out = call()
    except BaseException as e:
        print(json.dumps({"label": label, "type": type(e).__name__, "message": str(e)}))
    else:
        kept = out if isinstance(out, int) else None
        print(json.dumps({"label": label, "type": "ok", "message": "", "stored": kept}))

for name, call in entries.items():
    for k, v in enumerate(HOSTILE):
        stored(f"{name}|{k}", lambda: call(value(v)))

# rows without columns hold no memory however many rows they claim: no 2**40-row loop,
# no 2**40-row allocation
z = np.zeros((2**40, 0), np.float32)
probe("feature_distance (2**40, 0)", lambda: _rust.feature_distance(z, z))
probe("losses.feature_distance (2**40, 0)",
      lambda: losses.feature_distance(torch.from_numpy(z), torch.from_numpy(z)))
probe("gae (2**40, 0)", lambda: _rust.gae(z, z, z, f32(0), f32(0), 0.99, 0.95))
probe("rewards (2**40, 0)", lambda: _rust.rewards_from_logits(z, "gail"))
probe("bce (2**40, 0)", lambda: _rust.bce_with_logits(z, z))
"""


RANGE_WORDS = ("MAX_ALLOC_BYTES", "MAX_DIM", "int64", "uint64", "positive", "at most")
"""One of these names the range or the limit an out-of-range value broke."""


def _out_of_range(kind: str, v: object) -> bool:
    if kind == "size" or v == "nan":
        return True
    n = 2**64 - 1 if v == "u64max" else int(v)  # type: ignore[call-overload]
    if kind == "int64":
        return not -(2**63) <= n <= 2**63 - 1
    return not 0 <= n <= 2**64 - 1


def test_item1_sweep_every_rust_entry_with_hostile_sizes() -> None:
    """Every `#[pyfunction]` / `#[pymethods]` entry that takes a size, an id, a seed or a
    counter, swept with huge, negative, uint64-max, beyond-uint64 and NaN values: the
    interpreter survives; nothing raises PanicException, RuntimeError or OverflowError; an
    out-of-range value is a ValueError naming the argument and the range or limit (NaN, no
    int at all, may be a TypeError); an in-range id is stored as given, never wrapped."""
    results = run_child(SWEEP_CHILD % (HOSTILE,))
    assert len([k for k in results if "|" in k]) == len(SWEPT) * len(HOSTILE)
    for entry, arg, kind in SWEPT:
        for k, v in enumerate(HOSTILE):
            r = results[f"{entry}.{arg}|{k}"]
            where = (entry, arg, v, r)
            assert r["type"] in ("ok", "ValueError", "TypeError"), where
            if _out_of_range(kind, v):
                if v == "nan":
                    assert r["type"] in ("TypeError", "ValueError"), where
                    continue
                assert r["type"] == "ValueError", where
                msg = str(r["message"])
                shown = "task" if arg == "task_ids" else arg
                assert shown in msg, where
                assert any(
                    s in msg
                    for s in (
                        "MAX_ALLOC_BYTES",
                        "MAX_DIM",
                        "int64",
                        "uint64",
                        "positive",
                        "at most",
                    )
                ), where
            else:
                assert r["type"] != "TypeError", where
                if r["type"] == "ok" and r.get("stored") is not None:
                    want = 2**64 - 1 if v == "u64max" else v
                    assert r["stored"] == want, where  # stored as given, no wrap-around
    assert_value_error(results["feature_distance (2**40, 0)"], "at least one column")
    assert_value_error(results["losses.feature_distance (2**40, 0)"], "at least one column")
    assert results["gae (2**40, 0)"]["type"] == "ok"
    assert results["rewards (2**40, 0)"]["type"] == "ok"
    assert_value_error(results["bce (2**40, 0)"], "at least one value")


def test_item1_limits_are_exposed() -> None:
    assert _rust.MAX_ALLOC_BYTES == 2**34
    assert _rust.MAX_DIM == 2**24

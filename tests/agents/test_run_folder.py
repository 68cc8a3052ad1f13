"""Issue 11, run folders: a lock (a second run fails at once; a dead run's lock is taken
over), a config fingerprint in the stage record (a rerun with other settings is refused,
naming the keys; resume=false starts over), experts reused on rerun, the user's umask."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from controllers import collect
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig
from test_pipeline import tiny_overrides

import dtail.experts
from dtail._io import atomic_write
from dtail.cli import config_dir
from dtail.data import save_demos
from dtail.eval import write_result
from dtail.experiments.data_efficiency import _episodes_text, merge, run_data_efficiency
from dtail.experts.jobs import run_collect
from dtail.pipeline import _episodes_text as pipeline_episodes_text
from dtail.pipeline import run_dtail_experiment
from dtail.run_folder import (
    LOCK_NAME,
    ConfigMismatch,
    RunFolderError,
    RunFolderInUse,
    RunLock,
    extend_flag,
    fingerprint_settings,
    open_run_folder,
)

FAST = [  # the tiny run of test_pipeline.py, smaller still: one iteration per phase
    "budget.source_timesteps=64",
    "budget.adapt_timesteps=64",
    "eval.episodes=1",
    'methods=["DTAIL-GAN"]',
]


def _compose(overrides: list[str]):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def dtail_cfg(tmp_path: Path, folder: str, *extra: str):
    """The tiny Pendulum → CartPole `dtail` job in tmp_path/folder."""
    return _compose([*tiny_overrides(tmp_path, *FAST, *extra), f"output_dir={tmp_path / folder}"])


def evaluations(result: dict) -> dict:
    entry = result["methods"]["DTAIL-GAN"]
    return {
        k: (entry[k]["returns"], entry[k]["successes"])
        for k in ("source_before", "source_after", "target_after")
    }


@pytest.fixture
def umask():
    """Sets the process's umask for one test (restored after)."""
    old = os.umask(0o022)
    yield os.umask
    os.umask(old)


# -- item 4: a rerun with other settings ---------------------------------------------------


def test_item4_rerun_with_another_seed_episodes_or_budget_is_refused_naming_the_keys(
    tmp_path,
) -> None:
    first = run_dtail_experiment(dtail_cfg(tmp_path, "run"))
    stages = (tmp_path / "run" / "stages.json").read_text()
    for override, named in (
        ("seed=1", "seed: 0 → 1"),
        ("eval.episodes=3", "eval.episodes: 1 → 3"),
        ("budget.source_timesteps=128", "budget.source_timesteps: 64 → 128"),
    ):
        start = time.monotonic()
        with pytest.raises(ConfigMismatch) as err:
            run_dtail_experiment(dtail_cfg(tmp_path, "run", override))
        assert time.monotonic() - start < 10, "refused only after doing work"
        assert named in str(err.value) and err.value.differences == [named]
        assert "resume=false" in str(err.value)
        assert (tmp_path / "run" / "stages.json").read_text() == stages, override
    # two keys at once: both named
    with pytest.raises(SystemExit, match=r"(?s)eval\.episodes: 1 → 2.*seed: 0 → 3"):
        run_dtail_experiment(dtail_cfg(tmp_path, "run", "seed=3", "eval.episodes=2"))
    # keys that do not change results are not a difference: the run resumes, nothing reruns
    again = run_dtail_experiment(
        dtail_cfg(tmp_path, "run", "torch_threads=2", "+table_experiment=dtail_pendulum_cartpole")
    )
    assert evaluations(again) == evaluations(first)
    assert json.loads((tmp_path / "run" / "result.json").read_text())["seed"] == 0


def test_item4_resume_false_starts_over_and_matches_a_fresh_run(tmp_path) -> None:
    run_dtail_experiment(dtail_cfg(tmp_path, "run"))
    folder = tmp_path / "run"
    (folder / "notes.txt").write_text("mine")  # the user's files and Hydra's stay
    (folder / ".hydra").mkdir()
    (folder / ".hydra" / "config.yaml").write_text("x: 1\n")
    over = run_dtail_experiment(dtail_cfg(tmp_path, "run", "seed=1", "resume=false"))
    fresh = run_dtail_experiment(dtail_cfg(tmp_path, "fresh", "seed=1"))
    assert evaluations(over) == evaluations(fresh)
    saved = json.loads((folder / "result.json").read_text())
    assert saved["seed"] == 1 and saved["metrics"]["methods"] == over["methods"]
    record = json.loads((folder / "stages.json").read_text())
    assert record["config"]["settings"]["seed"] == 1
    assert (folder / "notes.txt").read_text() == "mine"
    assert (folder / ".hydra" / "config.yaml").exists()
    # and the restarted folder now resumes under its new settings only
    with pytest.raises(ConfigMismatch, match="seed: 1 → 0"):
        run_dtail_experiment(dtail_cfg(tmp_path, "run"))


def test_item4_fingerprint_leaves_out_keys_that_do_not_change_results() -> None:
    cfg = {
        "seed": 0,
        "output_dir": "/a",
        "resume": True,
        "torch_threads": 1,
        "hydra": {"launcher": {"n_jobs": 2}},
        "demos": {"n_source": 3, "cache_dir": "/c"},
        "agent": {"lr": 0.1, "verbose": 1, "tensorboard_log": "/tb"},
        "methods": ["BC", "PPO"],
        "data_efficiency": {"seeds": [0, 1]},
    }
    assert fingerprint_settings(cfg) == {
        "seed": 0,
        "demos.n_source": 3,
        "agent.lr": 0.1,
        "methods": ["BC", "PPO"],
        "data_efficiency.seeds": [0, 1],
    }
    # the dtail job keeps each method's stages apart: its method list is left out
    assert "methods" not in fingerprint_settings(cfg, ignore=("methods",))


def test_item4_a_dtail_rerun_may_add_a_method_and_resumes_the_others(tmp_path) -> None:
    first = run_dtail_experiment(dtail_cfg(tmp_path, "run"))
    record = tmp_path / "run" / "stages.json"
    before = json.loads(record.read_text())
    more = run_dtail_experiment(dtail_cfg(tmp_path, "run", 'methods=["DTAIL-GAN","BC"]'))
    assert evaluations(more) == evaluations(first)  # DTAIL-GAN resumed, not retrained
    assert "BC" in more["methods"]
    after = json.loads(record.read_text())
    assert {k: after[k] for k in before} == before  # the earlier stages are kept as they were


def test_item4_collect_and_data_efficiency_refuse_other_settings(tmp_path) -> None:
    collect_cfg = [
        "experiment=collect",
        "env=window-open",
        "expert=scripted",
        f"output_dir={tmp_path / 'collect'}",
    ]
    run_collect(_compose([*collect_cfg, "n_demos=1"]))
    with pytest.raises(ConfigMismatch, match="n_demos: 1 → 2"):
        run_collect(_compose([*collect_cfg, "n_demos=2"]))
    assert run_collect(_compose([*collect_cfg, "n_demos=2", "resume=false"]))["episodes"] == 2

    src = save_demos(collect("pendulum", 1, 0), tmp_path / "p.npz")
    tgt = save_demos(collect("cartpole-continuous", 1, 50), tmp_path / "c.npz")
    de_cfg = [
        "experiment=data_efficiency",
        "demos.source_expert.kind=file",
        f"+demos.source_expert.path={src}",
        "demos.target_expert.kind=file",
        f"+demos.target_expert.path={tgt}",
        f"output_dir={tmp_path / 'de'}",
        "data_efficiency.n_demos=[1]",
        "data_efficiency.subsample=[1]",
        "data_efficiency.seeds=[0]",
        'data_efficiency.methods=["BC"]',
        "bc.epochs=1",
    ]
    first = run_data_efficiency(_compose([*de_cfg, "eval.episodes=1"]))
    assert {r["eval_episodes"] for r in first["records"]} == {1}
    assert {r["demos_used"] for r in first["records"]} == {1}
    with pytest.raises(ConfigMismatch, match=r"eval\.episodes: 1 → 2"):
        run_data_efficiency(_compose([*de_cfg, "eval.episodes=2"]))
    # the same settings again: every setting is read from the stage record, none rerun
    record = json.loads((tmp_path / "de" / "stages.json").read_text())
    assert "setting/seed=0/n=1/every=1" in record
    again = run_data_efficiency(_compose([*de_cfg, "eval.episodes=1"]))
    assert again["records"] == first["records"]


def test_item12_results_texts_state_the_episodes_really_used(tmp_path) -> None:
    # data efficiency: merged runs of different eval.episodes say so (old records that do
    # not carry the count take it from their file's config)
    for seed, episodes in ((0, 100), (1, 30)):
        record = {"seed": seed, "n_demos": 1, "subsample": 1, "method": "BC"}
        write_result(
            tmp_path / f"s{seed}" / "result.json",
            experiment="data_efficiency",
            config={"eval": {"episodes": episodes}, "source": {"name": "a"}},
            seeds=seed,
            metrics={
                "records": [{**record, "task": t, "success": 0.5} for t in ("source", "target")]
            },
            wall_time_s=1.0,
            env_steps=0,
        )
    md = merge(tmp_path, out=tmp_path / "merged")
    assert "evaluation episodes per seed: 100 (seeds [0]), 30 (seeds [1])" in md
    one = [{"seed": 0, "eval_episodes": 7}, {"seed": 1, "eval_episodes": 7}]
    assert _episodes_text(one) == "7 deterministic evaluation episodes per seed"
    # the dtail job: the counts its evaluations record, not the config's
    results = {"A": {"source_before": {"n_episodes": 5}, "target_after": {"n_episodes": 5}}}
    assert pipeline_episodes_text(results, 100).startswith("5 deterministic")
    results["B"] = {"source": {"n_episodes": 9}}
    assert "5, 9" in pipeline_episodes_text(results, 100)


# -- item 5: two runs in one folder ---------------------------------------------------------

HOLDER = """
import sys, time
from dtail.run_folder import RunLock
lock = RunLock(sys.argv[1], job="dtail")
lock.acquire()
print("locked", flush=True)
time.sleep(120)
"""


def _hold(folder: Path) -> subprocess.Popen:
    folder.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen(  # cwd outside the checkout (`-c` puts the cwd on sys.path)
        [sys.executable, "-c", HOLDER, str(folder)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=folder.parent,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    return proc


def test_item5_a_second_run_in_a_locked_folder_fails_at_once_naming_pid_and_start_time(
    tmp_path,
) -> None:
    folder = tmp_path / "run"
    holder = _hold(folder)
    try:
        started = json.loads((folder / LOCK_NAME).read_text())["started"]
        cfg = dtail_cfg(tmp_path, "run")
        start = time.monotonic()
        with pytest.raises(RunFolderInUse) as err:
            run_dtail_experiment(cfg)
        assert time.monotonic() - start < 5
        assert f"pid {holder.pid}" in str(err.value) and started in str(err.value)
        assert err.value.holder["pid"] == holder.pid
        assert not (folder / "stages.json").exists() and not (folder / "checkpoints").exists()
        for other in (  # the other jobs too
            lambda: run_collect(
                _compose(["experiment=collect", "env=window-open", f"output_dir={folder}"])
            ),
        ):
            with pytest.raises(RunFolderInUse, match=f"pid {holder.pid}"):
                other()
    finally:
        holder.kill()
        holder.wait(timeout=30)


def test_item5_the_stale_lock_of_a_killed_run_is_taken_over(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    holder = _hold(folder)
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=30)
    assert json.loads((folder / LOCK_NAME).read_text())["pid"] == holder.pid  # left behind
    result = run_dtail_experiment(dtail_cfg(tmp_path, "run"))
    assert result["methods"]["DTAIL-GAN"]["target_after"]["n_episodes"] == 1
    assert f"stale lock of {folder}" in capsys.readouterr().err
    assert not (folder / LOCK_NAME).exists()  # released at the end
    # a lock file naming a pid that no longer runs (written by hand) is taken over as well
    (folder / LOCK_NAME).write_text(json.dumps({"pid": holder.pid, "started": "earlier"}))
    with RunLock(folder, job="x") as lock:
        assert lock.stale is not None and lock.stale["pid"] == holder.pid
        assert json.loads((folder / LOCK_NAME).read_text())["pid"] == os.getpid()
        # while held, even a second lock in this very process is refused
        with pytest.raises(RunFolderInUse, match=f"pid {os.getpid()}"):
            RunLock(folder).acquire()


# -- the record: interrupted clears, unrecorded files, corrupt records, old records --------


def test_item4_interrupted_start_over_is_finished_not_resumed(tmp_path) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "source.pt").write_bytes(b"old")
    (tmp_path / "stages.json").write_text(json.dumps({"_clearing": True, "a/b": 1}))
    owned = ["stages.json", "checkpoints"]
    with open_run_folder(tmp_path, job="j", cfg={"seed": 0}, owned=owned) as record:
        assert set(record.data) == {"config"}
    assert not (tmp_path / "checkpoints").exists()


def test_item4_files_of_an_unrecorded_run_are_refused(tmp_path) -> None:
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "source.pt").write_bytes(b"whose?")
    owned = ["stages.json", "checkpoints"]
    with (
        pytest.raises(RunFolderError, match="not recorded"),
        open_run_folder(tmp_path, job="j", cfg={"seed": 0}, owned=owned),
    ):
        pass
    assert (tmp_path / "checkpoints" / "source.pt").exists()  # untouched
    with open_run_folder(tmp_path, job="j", cfg={"seed": 0}, owned=owned, resume=False):
        assert not (tmp_path / "checkpoints").exists()


def test_item4_a_corrupt_record_is_named_and_cleared_only_on_request(tmp_path) -> None:
    (tmp_path / "stages.json").write_text('{"config": ')
    with (
        pytest.raises(RunFolderError, match=r"stages\.json is not valid JSON"),
        open_run_folder(tmp_path, job="j", cfg={"seed": 0}, owned=["stages.json"]),
    ):
        pass
    with open_run_folder(
        tmp_path, job="j", cfg={"seed": 0}, owned=["stages.json"], resume=False
    ) as record:
        assert record.data["config"]["settings"] == {"seed": 0}


def test_item4_a_record_of_an_older_dtail_is_adopted_only_if_it_matches(tmp_path) -> None:
    old = {"agent": {"lr": 1}}
    (tmp_path / "stages.json").write_text(json.dumps({"config": old, "x/y": 2}))

    def matches(entry: object) -> bool:
        return entry == old

    cfg = {"agent": {"lr": 2}}  # the old record cannot say; the caller's check decides
    with (
        pytest.raises(ConfigMismatch, match="older dtail"),
        open_run_folder(
            tmp_path, job="j", cfg=cfg, owned=[], legacy_config=lambda e: e == {"other": 1}
        ),
    ):
        pass
    with open_run_folder(tmp_path, job="j", cfg=cfg, owned=[], legacy_config=matches) as rec:
        assert rec.get("x/y") == 2 and rec.get("config")["settings"] == {"agent.lr": 2}


def test_a_folder_recorded_before_the_variant_label_resumes_unlabelled(tmp_path) -> None:
    # the chapter-5 job gained `variant: null` in session 27: a folder recorded without the
    # key reads as unlabelled, and a label on a plain rerun is still a difference
    with open_run_folder(tmp_path, job="j", cfg={"agent": {"lr": 1}}, owned=[]):
        pass
    with open_run_folder(tmp_path, job="j", cfg={"agent": {"lr": 1}, "variant": None}, owned=[]):
        pass
    with (
        pytest.raises(ConfigMismatch, match=r"variant: \(absent\) → \"2M\""),
        open_run_folder(tmp_path, job="j", cfg={"agent": {"lr": 1}, "variant": "2M"}, owned=[]),
    ):
        pass


# -- item 10: the expert of a run whose collection failed ------------------------------------


def _ppo_expert_run(tmp_path: Path, target: Path, *, run: str = "run", n: int = 1) -> DictConfig:
    """A chapter-5 run whose source demonstrations come from a tiny PPO expert (CartPole)
    and whose target's from `target`, with the PPO row only and the cache in tmp_path."""
    return _compose(
        [
            "experiment=dtail_pendulum_cartpole",
            "source={name: cartpole, physics: null}",
            f"demos.n_source={n}",
            "demos.source_expert.kind=ppo",
            "demos.source_expert.total_timesteps=64",
            "+demos.source_expert.hyperparams={n_steps: 16, batch_size: 32}",
            "demos.target_expert.kind=file",
            f"+demos.target_expert.path={target}",
            f"demos.cache_dir={tmp_path / 'cache'}",
            "eval.episodes=1",
            'methods=["PPO"]',
            f"output_dir={tmp_path / run}",
        ]
    )


def test_item10_expert_is_loaded_not_retrained_after_collection_failed(
    tmp_path, monkeypatch
) -> None:
    tgt = save_demos(collect("cartpole-continuous", 1, 50), tmp_path / "c.npz")
    cfg = _ppo_expert_run(tmp_path, tgt)
    real_collect, real_train = dtail.experts.collect_demos, dtail.experts.train_expert
    trained = []

    def train(*args, **kwargs):
        trained.append(kwargs["save_path"])
        return real_train(*args, **kwargs)

    def broken_collect(*args, **kwargs):
        raise RuntimeError("the simulator crashed")

    monkeypatch.setattr(dtail.experts, "train_expert", train)
    monkeypatch.setattr(dtail.experts, "collect_demos", broken_collect)
    with pytest.raises(RuntimeError, match="simulator crashed"):
        run_dtail_experiment(cfg)
    assert len(trained) == 1 and Path(trained[0]).exists()
    assert "seed0" in Path(trained[0]).name  # one expert per task, kind, seed, settings
    monkeypatch.setattr(dtail.experts, "collect_demos", real_collect)
    result = run_dtail_experiment(cfg)
    assert len(trained) == 1, "the expert was trained again"
    demos = result["demos"]["source"]
    assert demos["expert_source"] == "loaded" and demos["expert_path"] == str(trained[0])
    assert result["methods"]["PPO"]["source"]["n_episodes"] == 1
    # demonstrations of non-default expert settings are cached under their own name
    assert Path(demos["cache"]).name != "cartpole-ppo-seed0-n1.npz"


def test_a_new_run_folder_over_cached_demos_loads_the_cached_expert(tmp_path, monkeypatch) -> None:
    """The trained expert is kept next to the cached demonstrations: a second run folder (or
    another number of demonstrations) loads it instead of training again or losing the PPO row."""
    tgt = save_demos(collect("cartpole-continuous", 1, 50), tmp_path / "c.npz")
    real_train = dtail.experts.train_expert
    trained = []

    def train(*args, **kwargs):
        trained.append(kwargs["save_path"])
        return real_train(*args, **kwargs)

    monkeypatch.setattr(dtail.experts, "train_expert", train)
    first = run_dtail_experiment(_ppo_expert_run(tmp_path, tgt, run="run1", n=1))
    assert len(trained) == 1 and first["demos"]["source"]["expert_source"] == "trained"
    kept = tmp_path / "cache" / "experts" / Path(trained[0]).name
    assert kept.is_file()
    # the same cached demonstrations, a new run folder: the PPO row is still there
    second = run_dtail_experiment(_ppo_expert_run(tmp_path, tgt, run="run2", n=1))
    assert len(trained) == 1, "the expert was trained again"
    assert second["demos"]["source"]["expert_path"] == str(kept)
    assert second["methods"]["PPO"]["source"]["n_episodes"] == 1
    # another n: new demonstrations, collected by the kept expert
    third = run_dtail_experiment(_ppo_expert_run(tmp_path, tgt, run="run3", n=2))
    assert len(trained) == 1, "the expert was trained again"
    assert third["demos"]["source"]["expert_source"] == "loaded"
    assert third["demos"]["source"]["n"] == 2
    # an unreadable kept copy is said so and trained around, not fatal
    kept.write_bytes(b"not a zip")
    fourth = run_dtail_experiment(_ppo_expert_run(tmp_path, tgt, run="run4", n=3))
    assert len(trained) == 2 and fourth["demos"]["source"]["expert_source"] == "trained"
    assert kept.stat().st_size > 100  # replaced by the new expert


# -- item 13: the user's umask ---------------------------------------------------------------


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_item13_files_are_written_with_the_users_umask(tmp_path, umask) -> None:
    for mask, expected in ((0o022, 0o644), (0o077, 0o600), (0o002, 0o664)):
        umask(mask)
        folder = tmp_path / f"m{mask:o}"
        folder.mkdir()
        atomic_write(folder / "a.bin", lambda f: f.write(b"x"))
        save_demos(collect("pendulum", 1, 0), folder / "d.npz")
        write_result(
            folder / "result.json",
            experiment="e",
            config={},
            seeds=0,
            metrics={},
            wall_time_s=0.0,
            env_steps=0,
        )
        for name in ("a.bin", "d.npz", "result.json"):
            assert _mode(folder / name) == expected, (oct(mask), name)
    # a file that exists keeps its permission bits when rewritten
    target = tmp_path / "m22" / "a.bin"
    target.chmod(0o640)
    umask(0o022)
    atomic_write(target, lambda f: f.write(b"y"))
    assert _mode(target) == 0o640 and target.read_bytes() == b"y"


def test_item13_a_run_folder_is_written_with_the_users_umask(tmp_path, umask) -> None:
    umask(0o022)
    run_dtail_experiment(dtail_cfg(tmp_path, "run"))
    files = [p for p in (tmp_path / "run").rglob("*") if p.is_file()]
    names = {p.name for p in files}
    assert {"stages.json", "result.json", "results.md", "source.pt", "adapt.pt"} <= names
    assert {p.name: oct(_mode(p)) for p in files} == {p.name: oct(0o644) for p in files}


def test_item10_collect_reuses_its_expert_and_retrains_only_an_unreadable_one(tmp_path) -> None:
    cfg = _compose(
        [
            "experiment=collect",
            "env=cartpole",
            "expert=ppo",
            "n_demos=1",
            "only_successful=false",
            "expert.total_timesteps=64",
            "+expert.hyperparams.n_steps=16",
            f"output_dir={tmp_path}",
        ]
    )
    assert run_collect(cfg)["expert_source"] == "trained"
    assert run_collect(cfg)["expert_source"] == "loaded"
    (tmp_path / "expert.zip").write_bytes(b"cut short while saving")
    assert run_collect(cfg)["expert_source"] == "trained"


# -- extend=true: a finished folder continued to a larger budget ---------------------------

EXTENDABLE = {
    "budget.steps": ["entry/A", "a/"],
    "budget.other": ["entry/B"],
}


def _finished(folder: Path, cfg: dict) -> None:
    """A folder whose rows A (stages a/target, a/source) and B are finished."""
    with open_run_folder(folder, job="j", cfg=cfg, owned=["stages.json", "checkpoints"]) as rec:
        (folder / "checkpoints").mkdir()
        (folder / "checkpoints" / "a.pt").write_bytes(b"weights")
        for key in ("entry/A", "entry/A (literal)", "a/target", "a/source", "entry/B", "ab/x"):
            rec.put(key, {"done": key})


def test_extend_drops_the_stages_of_the_grown_budget_and_keeps_checkpoints(
    tmp_path, capsys
) -> None:
    base = {"seed": 0, "budget": {"steps": 100, "other": 5}, "variant": "100"}
    _finished(tmp_path, base)
    grown = {**base, "budget": {"steps": 200, "other": 5}, "variant": "200"}
    owned = ["stages.json", "checkpoints"]
    with (
        pytest.raises(ConfigMismatch, match=r"budget\.steps: 100 → 200"),  # not asked for
        open_run_folder(tmp_path, job="j", cfg=grown, owned=owned),
    ):
        pass
    with open_run_folder(
        tmp_path, job="j", cfg=grown, owned=owned, extend=True, extendable=EXTENDABLE
    ) as record:
        # A's entry and stages go; B, "entry/A (literal)" and "ab/x" are other keys
        assert set(record.data) == {"config", "entry/A (literal)", "entry/B", "ab/x"}
        assert record.data["config"]["settings"]["budget.steps"] == 200
        assert record.data["config"]["settings"]["variant"] == "200"
    assert "budget.steps: 100 → 200" in capsys.readouterr().err
    assert (tmp_path / "checkpoints" / "a.pt").read_bytes() == b"weights"
    on_disk = json.loads((tmp_path / "stages.json").read_text())
    assert "entry/A" not in on_disk and on_disk["config"]["settings"]["budget.steps"] == 200
    # the extended folder now resumes with the new settings, without extend
    with open_run_folder(tmp_path, job="j", cfg=grown, owned=owned) as record:
        assert "entry/B" in record.data


def test_extend_refuses_a_smaller_budget_other_keys_and_starting_over(tmp_path) -> None:
    base = {"seed": 0, "budget": {"steps": 100, "other": 5, "fixed": 3}}
    _finished(tmp_path, base)
    owned = ["stages.json", "checkpoints"]
    before = (tmp_path / "stages.json").read_text()
    for change, named in (
        ({"budget": {"steps": 50, "other": 5, "fixed": 3}}, r"budget\.steps: 100 → 50"),
        ({"budget": {"steps": 200, "other": 5, "fixed": 4}}, r"budget\.fixed: 3 → 4"),
        ({"seed": 1, "budget": {"steps": 200, "other": 5, "fixed": 3}}, r"seed: 0 → 1"),
    ):
        with (
            pytest.raises(ConfigMismatch, match=named) as caught,
            open_run_folder(
                tmp_path,
                job="j",
                cfg={**base, **change},
                owned=owned,
                extend=True,
                extendable=EXTENDABLE,
            ),
        ):
            pass
        assert "budget.steps: 100 → 200" not in caught.value.differences
        assert (tmp_path / "stages.json").read_text() == before  # nothing dropped
    with (
        pytest.raises(RunFolderError, match="choose one"),
        open_run_folder(tmp_path, job="j", cfg=base, owned=owned, resume=False, extend=True),
    ):
        pass
    assert (tmp_path / "checkpoints" / "a.pt").exists()


def test_extend_with_the_recorded_settings_changes_nothing(tmp_path) -> None:
    base = {"seed": 0, "budget": {"steps": 100, "other": 5}}
    _finished(tmp_path, base)
    with open_run_folder(
        tmp_path,
        job="j",
        cfg={**base, "extend": True},  # `extend` itself is not fingerprinted
        owned=["stages.json"],
        extend=True,
        extendable=EXTENDABLE,
    ) as record:
        assert "entry/A" in record.data and "a/target" in record.data


def test_extend_flag_must_be_a_boolean() -> None:
    assert extend_flag({}) is False and extend_flag({"extend": True}) is True
    with pytest.raises(RunFolderError, match="extend must be true or false"):
        extend_flag({"extend": "yes"})

"""Table 3.4 (domain adaptation within an Adroit task): its rows render apart from Table
3.3, its experiments compose and validate, and the scripted door expert supplies their
demonstrations through the pipeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

from dtail.cli import config_dir
from dtail.eval.tables import table_3_3
from dtail.pipeline import get_demonstrations
from dtail.validation import config_problems


def test_table_3_4_rows_render_as_their_own_table() -> None:
    md = table_3_3(
        [
            {
                "experiment": "dail_door_friction4",
                "method": "BC",
                "return": (224.9, 380.3),
                "success": 20.0,
            },
            {"experiment": "dail_pendulum_cartpole", "method": "DAIL-GAN", "return": (500, 0)},
        ]
    )
    t33, t34 = md.index("### Table 3.3 —"), md.index("### Table 3.4 —")
    assert t33 < t34
    assert "| BC | 224.9 ± 380.3 | — |" in md[t34:] and "224.9" not in md[:t34]
    assert "| DAIL-GAN | — [-33.51 ± 8.87] | — [-78.84 ± 19.28] |" in md[t34:]
    assert "Door→Door (friction 4)" not in md[:t34]
    assert "Goal (Table 3.3)" in md and "Goal (Table 3.4)" in md
    only = table_3_3([{"experiment": "dail_door_friction4", "method": "BC", "return": 1.0}])
    assert "### Table 3.4 —" in only and "### Table 3.3 —" not in only


def test_the_door_experiment_validates_and_collects_with_the_scripted_expert(
    tmp_path: Path,
) -> None:
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=dail_door_friction4"])
    assert config_problems(cfg, overrides=[]) == []
    assert cfg.demos.expert.kind == "adroit" and "BC" in cfg.methods and "GAIL" in cfg.methods
    task = {"name": "door", "physics": None}
    demos, info = get_demonstrations(
        task, {"kind": "adroit"}, n=1, seed=3, cache_dir=tmp_path, out_dir=tmp_path
    )
    assert info["kind"] == "adroit" and len(demos) == 1
    traj = demos[0]
    assert traj.acts.shape[1] == 28 and np.all(np.isfinite(traj.acts))
    again, _ = get_demonstrations(
        task, {"kind": "adroit"}, n=1, seed=3, cache_dir=tmp_path, out_dir=tmp_path
    )
    np.testing.assert_array_equal(again[0].acts, traj.acts)  # the cached collection


def test_every_adroit_experiment_fits_bc_with_the_adroit_settings() -> None:
    """The Adroit experiments share one `bc` node (configs/baseline/bc_adroit.yaml); the
    chapter-5 one keeps its parent's task heads; the classic experiments keep theirs."""
    adroit = ("dail_door_friction4", "dail_hammer_mass1", "tail_door_hammer", "dtail_door_hammer")
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfgs = {
            e: compose(config_name="config", overrides=[f"experiment={e}"])
            for e in (*adroit, "dtail_pendulum_cartpole", "tail_pendulum_cartpole")
        }
    for e in adroit:
        bc = cfgs[e].bc
        assert bc.epochs == 1000 and bc.config.lr_schedule == "linear", e
        assert list(bc.config.embedding_hidden) == [256, 256] and bc.config.activation == "relu"
    assert cfgs["dtail_door_hammer"].bc.config.task_heads is True
    assert cfgs["dtail_pendulum_cartpole"].bc.epochs == 200
    assert "lr_schedule" not in cfgs["tail_pendulum_cartpole"].bc.config

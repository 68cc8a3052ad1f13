"""dtail.eval.scalars: bin means read back from a TensorBoard log written as the agents do."""

from __future__ import annotations

import pytest

from dtail.eval.scalars import binned_scalars, main, scalar_tags


@pytest.fixture
def logdir(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(tmp_path))
    # 25 points: bins [0, 100) and [100, 200) hold 10 each, [200, 250) 5
    for step in range(0, 250, 10):
        writer.add_scalar("train/disc/loss", float(step), step)
    writer.add_scalar("eval/success", 0.5, 120)
    writer.close()
    return tmp_path


def test_bin_means_match_a_direct_computation(logdir):
    got = binned_scalars(logdir, ["train/disc/loss", "eval/success"], bin_steps=100)
    assert got["train/disc/loss"] == [(0, 45.0), (100, 145.0), (200, 220.0)]
    assert got["eval/success"] == [(100, 0.5)]  # empty bins are left out
    assert scalar_tags(logdir) == ["eval/success", "train/disc/loss"]


def test_cli_prints_the_means(logdir, capsys):
    main([str(logdir), "train/disc/loss", "--bin", "100"])
    assert capsys.readouterr().out.strip() == "train/disc/loss 45 / 145 / 220"
    # the order the module docstring shows: the option between the log and the tags
    main([str(logdir), "--bin", "100", "train/disc/loss", "eval/success"])
    assert capsys.readouterr().out.splitlines() == [
        "train/disc/loss 45 / 145 / 220",
        "eval/success 0.5",
    ]


def test_bad_input_is_named(logdir, tmp_path):
    with pytest.raises(ValueError, match=r"not in the log.*train/disc/loss"):
        binned_scalars(logdir, ["train/nope"], bin_steps=100)
    with pytest.raises(ValueError, match="bin_steps"):
        binned_scalars(logdir, ["train/disc/loss"], bin_steps=0)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="no events"):
        binned_scalars(empty, ["x"], bin_steps=10)
    with pytest.raises(FileNotFoundError, match="no TensorBoard log"):
        scalar_tags(tmp_path / "missing")

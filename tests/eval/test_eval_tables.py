"""thesis_tables: layout, brackets, ±, missing cells, errors."""

from __future__ import annotations

import pytest

from dtail.eval import THESIS, format_value, thesis_tables


def table(text: str, number: str) -> list[str]:
    """The body rows of one table."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"### Table {number}"))
    rows = []
    for line in lines[start + 4 :]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return rows


def cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip("|").split("|")]


def test_cells_show_ours_and_thesis_in_brackets() -> None:
    text = thesis_tables(
        [
            {
                "experiment": "pendulum_cartpole",
                "method": "DTAIL-GAN",
                "source_before": (100.0, 0.0),
                "target_after": 99.5,
                "deterioration_pp": (1.25, 0.5),
                "seconds_per_10k_steps": (21.0, 1.2),
            },
            {"experiment": "dtail_windowopen_windowclose", "method": "PPO", "source_before": 97},
        ]
    )
    for number in ("5.3", "5.4", "5.5", "5.6"):
        assert f"### Table {number}" in text
    header = next(line for line in text.splitlines() if line.startswith("| Method"))
    assert cells(header) == ["Method", "Pendulum→CartPole", "WindowOpen→WindowClose", "Door→Hammer"]
    t53 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.3")}
    assert t53["DTAIL-GAN"] == ["100.0 ± 0.0 [100]", "— [94]", "— [87]"]
    assert t53["PPO"] == ["— [100]", "97.0 [97]", "— [91]"]
    assert "DTAIL-GAN + fine-tuning" not in t53  # rows without a figure anywhere are left out
    t54 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.4")}
    assert t54["DTAIL-GAN"][0] == "99.5 [100]"
    assert "PPO" not in t54
    t55 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.5")}
    assert t55["DTAIL-GAN"] == ["1.2 ± 0.5 [18]", "— [32]", "— [44]"]
    t56 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.6")}
    assert t56["DTAIL-GAN"] == ["21.0 ± 1.2 [87]", "— [164]", "— [503]"]
    assert "seconds per 10,000 env steps" in text and "GTX 1080 Ti" in text


def test_oracle_rows_are_marked_and_new_rows_shown() -> None:
    text = thesis_tables(
        [
            {"experiment": "pendulum_cartpole", "method": "DTAIL-GAN", "target_after": 98.0},
            {
                "experiment": "pendulum_cartpole",
                "method": "DTAIL-GAN [oracle selection]",
                "target_after": 100.0,
            },
            {"experiment": "pendulum_cartpole", "method": "BC (joint)", "target_after": 100.0},
        ]
    )
    t54 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.4")}
    assert t54["DTAIL-GAN"][0] == "98.0 [100]"
    assert t54["DTAIL-GAN [oracle selection]"][0] == "100.0 [100]"
    assert t54["BC (joint)"][0] == "100.0"
    assert list(t54) == ["DTAIL-GAN", "DTAIL-GAN [oracle selection]", "BC (joint)"]
    assert "an oracle, not an imitation result" in text
    with pytest.raises(ValueError, match="method"):
        thesis_tables([{"experiment": "pendulum_cartpole", "method": "DAgger"}])


def test_variant_rows_follow_their_method_with_its_thesis_figure() -> None:
    text = thesis_tables(
        [
            {"experiment": "door_hammer", "method": "DTAIL-GAN", "source_before": 5.0},
            {"experiment": "door_hammer", "method": "DTAIL-GAN [2M]", "source_before": 0.0},
            {"experiment": "door_hammer", "method": "DTAIL-GAN [1M-trpo]", "source_before": 40},
            {"experiment": "door_hammer", "method": "BC [wide]", "source_before": 90.0},
        ]
    )
    t53 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.3")}
    assert list(t53) == ["DTAIL-GAN", "DTAIL-GAN [1M-trpo]", "DTAIL-GAN [2M]", "BC [wide]", "PPO"]
    assert t53["DTAIL-GAN [2M]"] == ["— [100]", "— [94]", "0.0 [87]"]
    assert t53["BC [wide]"] == ["—", "—", "90.0"]
    assert "BC" not in t53  # a variant alone does not add its method's row
    with pytest.raises(ValueError, match=r"method 'DAgger \[x\]'"):
        thesis_tables([{"experiment": "door_hammer", "method": "DAgger [x]"}])


def test_thesis_constants() -> None:
    assert THESIS["5.3"]["DTAIL-GAN"] == {
        "pendulum_cartpole": 100,
        "windowopen_windowclose": 94,
        "door_hammer": 87,
    }
    assert list(THESIS["5.3"]["PPO"].values()) == [100, 97, 91]
    assert list(THESIS["5.4"]["DTAIL-GAN"].values()) == [100, 83, 82]
    assert list(THESIS["5.5"]["DTAIL-GAN"].values()) == [18, 32, 44]
    assert list(THESIS["5.6"]["DTAIL-GAN"].values()) == [87, 164, 503]


def test_empty_rows_give_thesis_only() -> None:
    text = thesis_tables([])
    body = [line for line in text.splitlines() if line.startswith("| ")]
    assert "— [100]" in text and not any("±" in line for line in body)


def test_seconds_per_epoch_fallback() -> None:
    text = thesis_tables(
        [{"experiment": "door_hammer", "method": "DTAIL-GAN", "seconds_per_epoch": 400}]
    )
    t56 = {cells(r)[0]: cells(r)[1:] for r in table(text, "5.6")}
    assert t56["DTAIL-GAN"][2] == "400.0 s/epoch [503]"


def test_format_value() -> None:
    assert format_value(97) == "97.0"
    assert format_value((97.04, 1.26)) == "97.0 ± 1.3"
    assert format_value(None) == "—"
    assert format_value(float("nan")) == "—"
    assert format_value((float("nan"), 1.0)) == "—"
    with pytest.raises(ValueError, match="mean, std"):
        format_value((1, 2, 3))
    with pytest.raises(ValueError, match="number"):
        format_value("97")  # type: ignore[arg-type]


def test_bad_rows() -> None:
    with pytest.raises(ValueError, match="experiment 'cartpole'"):
        thesis_tables([{"experiment": "cartpole", "method": "PPO"}])
    with pytest.raises(ValueError, match="method 'GAIL'"):
        thesis_tables([{"experiment": "door_hammer", "method": "GAIL"}])
    with pytest.raises(ValueError, match="two rows"):
        thesis_tables([{"experiment": "door_hammer", "method": "PPO"}] * 2)
    with pytest.raises(ValueError, match="no 'method'"):
        thesis_tables([{"experiment": "door_hammer"}])

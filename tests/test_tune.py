"""Automatic tuning: seeded and reproducible, held-out plants never trained on, a scenario that runs."""

from __future__ import annotations

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.cli import main
from scara_pin.scenario import Scenario, load_scenario
from scara_pin.studies.tune import _plant_seeds, scenario_toml, tune

pytest.importorskip("cma")

SHORT = Scenario(hold=0.05, gains={"boundary_layer": [0.1, 0.3]})


@pytest.fixture(scope="module")
def result():
    return tune(SHORT, seed=4, train_plants=2, test_plants=3, iterations=2, population=4)


def test_tuning_improves_its_training_cost_and_reports_held_out_plants(result):
    assert result.tuned_cost <= result.start_cost
    assert result.evaluations == 1 + 2 * 4
    for label in ("start", "tuned"):
        assert len(result.held_out[label]["p95_max_abs_position_error"]) == 2
    assert set(result.tuned) == set(result.start)


def test_tuning_is_reproducible(result):
    again = tune(SHORT, seed=4, train_plants=2, test_plants=3, iterations=2, population=4)
    assert again.tuned == result.tuned and again.tuned_cost == result.tuned_cost


def test_held_out_plants_are_not_the_training_plants():
    train, test = _plant_seeds(4, 8, 8)
    assert not set(train) & set(test)
    assert _plant_seeds(4, 4, 4)[0] == train[:4]


def test_tuned_switching_gain_stays_in_the_effort_room(result):
    assert np.all(np.array(result.tuned["switching_gain"]) <= 0.9 * np.array([333.0, 157.0]))


def test_the_written_scenario_runs_with_the_tuned_gains(result, tmp_path, capsys):
    path = tmp_path / "tuned.toml"
    path.write_text(scenario_toml(SHORT, result.tuned, "a test"))
    scenario = load_scenario(path)
    assert scenario.gains["k1"] == pytest.approx(tuple(result.tuned["k1"]))
    assert main(["simulate", "--config", str(path), "--json"]) == 0


def test_tune_cli_writes_a_scenario(tmp_path, capsys):
    out = tmp_path / "tuned.toml"
    argv = [
        "tune",
        "--hold",
        "0.05",
        "--seed",
        "1",
        "--train-plants",
        "1",
        "--test-plants",
        "1",
        "--iterations",
        "1",
        "--population",
        "3",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "held-out plants (1):" in text and "tuned " in text
    assert load_scenario(out).controller == "vs"


def test_bad_counts():
    with pytest.raises(InvalidArgument, match="iterations must be a whole number >= 1"):
        tune(SHORT, iterations=0)

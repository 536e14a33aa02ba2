"""Results and metrics: saving is complete or absent, metrics match their definitions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.metrics import tracking_metrics
from scara_pin.results import load_result, save_csv, save_npz
from scara_pin.scenario import Scenario


@pytest.fixture(scope="module")
def run():
    return Scenario(controller="pd", hold=0.1).build().run()


def test_npz_round_trip_keeps_arrays_and_metadata(run, tmp_path):
    path = save_npz(run, tmp_path / "run.npz")
    back = load_result(path)
    for field in dataclasses.fields(run):
        a, b = getattr(run, field.name), getattr(back, field.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        elif field.name == "reference":
            for x, y in zip(a, b, strict=True):
                np.testing.assert_array_equal(x, y)
        elif field.name != "joint_names":
            assert a == b, field.name
    assert back.metadata["scenario"]["controller"] == "pd"


def test_scenario_in_metadata_reproduces_the_run(run):
    from scara_pin.scenario import scenario_from_dict

    again = scenario_from_dict(run.metadata["scenario"]).build().run()
    np.testing.assert_array_equal(again.q, run.q)


def test_failed_save_leaves_nothing(run, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(InvalidArgument, match=r"cannot write '.*run.npz': disk full"):
        save_npz(run, tmp_path / "run.npz")
    assert list(tmp_path.iterdir()) == []


def test_csv_has_one_row_per_tick(run, tmp_path):
    path = save_csv(run, tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# robot=scara controller=pd")
    assert lines[2].split(",")[:3] == ["t", "q_joint1", "q_joint2"]
    assert len(lines) == 3 + run.t.size


def test_load_rejects_other_files(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(InvalidArgument, match="not a scara_pin result"):
        load_result(tmp_path / "other.npz")
    with pytest.raises(InvalidArgument, match="no result file"):
        load_result(tmp_path / "missing.npz")


def test_metrics_follow_their_definitions(run):
    metrics = tracking_metrics(run)
    error = run.position - run.reference.q
    np.testing.assert_allclose(metrics.max_abs_position_error, np.abs(error).max(axis=0))
    np.testing.assert_allclose(metrics.rms_position_error, np.sqrt((error**2).mean(axis=0)))
    tv = sum(np.abs(run.tau[k + 1] - run.tau[k]) for k in range(run.t.size - 1))
    np.testing.assert_allclose(metrics.torque_total_variation, tv)
    np.testing.assert_allclose(metrics.final_position_error, error[-1])

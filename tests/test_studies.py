"""Studies: the comparison grid, Monte Carlo reproducibility on 1 worker, 2 workers and a Dask cluster."""

from __future__ import annotations

import json

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.cli import main
from scara_pin.scenario import Scenario
from scara_pin.studies import compare, executor_for
from scara_pin.studies.montecarlo import RANGES, draw_plant, montecarlo, run_seeds, summarise

METRIC_KEYS = {
    "max_abs_position_error",
    "max_abs_velocity_error",
    "rms_position_error",
    "final_position_error",
    "max_abs_torque",
    "torque_total_variation",
    "saturated_fraction",
}
SHORT = Scenario(hold=0.1)


def numbers(rows):
    """The rows without their wall-clock times (the only thing allowed to differ between runs)."""
    return [{k: v for k, v in row.items() if k != "wall_time_s"} for row in rows]


def test_compare_grid_rows_carry_the_cell_and_the_simulate_metrics():
    rows = compare(SHORT, ["vs", "ct"], [1.0, 1.3])
    assert [(r["controller"], r["mass_scale"], r["plant"]) for r in rows] == [
        ("vs", 1.0, "ideal"),
        ("vs", 1.3, "ideal"),
        ("ct", 1.0, "ideal"),
        ("ct", 1.3, "ideal"),
    ]
    assert all(METRIC_KEYS <= set(r) for r in rows)
    # computed torque loses accuracy with a heavier plant, the paper's point
    assert max(rows[3]["max_abs_position_error"]) > 10 * max(rows[2]["max_abs_position_error"])


def test_compare_cli_json_and_plot(tmp_path, capsys):
    figure = tmp_path / "compare.png"
    argv = [
        "compare",
        "--controllers",
        "vs,vs-eq",
        "--mass-scale",
        "1.0,1.3",
        "--hold",
        "0.1",
        "--json",
        "--plot",
        str(figure),
    ]
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4 and {r["controller"] for r in rows} == {"vs", "vs-eq"}
    assert figure.read_bytes()[:4] == b"\x89PNG"
    assert main(["compare", "--controllers", "vs,smc"]) == 2
    assert "unknown controllers ['smc']" in capsys.readouterr().err


def test_run_seeds_are_distinct_and_depend_only_on_the_study_seed():
    seeds = run_seeds(11, 64)
    assert len(set(seeds)) == 64
    assert run_seeds(11, 8) == seeds[:8]  # more runs never change the first ones
    assert run_seeds(12, 8) != seeds[:8]


def test_drawn_plants_stay_in_their_documented_ranges():
    base = Scenario(plant={"preset": "realistic"})
    coulomb = np.array(base.plant_spec(base.load_robot()).friction["coulomb"])
    for seed in run_seeds(3, 20):
        plant = draw_plant(base, seed)
        scales = np.array(plant["link_mass_scales"]) / 1.0
        assert np.all((scales >= RANGES["link_mass_scale"][0]) & (scales <= RANGES["link_mass_scale"][1]))
        ratio = np.array(plant["friction"]["coulomb"]) / coulomb
        assert np.allclose(ratio, ratio[0]) and RANGES["friction_scale"][0] <= ratio[0] <= RANGES["friction_scale"][1]
        assert 0.0 <= plant["payload"]["mass"] <= 0.1 * 34.4 + 1e-9  # links 1-4 of Table A1: 34.4 kg


@pytest.fixture(scope="module")
def serial_rows():
    return montecarlo(SHORT, ["vs", "vs-eq"], 6, 5)


def test_same_seed_same_numbers_whatever_the_batch(serial_rows):
    assert numbers(montecarlo(SHORT, ["vs", "vs-eq"], 6, 5, batch=1)) == numbers(serial_rows)
    assert numbers(montecarlo(SHORT, ["vs", "vs-eq"], 6, 6)) != numbers(serial_rows)


def test_same_seed_same_numbers_on_two_local_processes(serial_rows):
    executor = executor_for(2)
    try:
        rows = montecarlo(SHORT, ["vs", "vs-eq"], 6, 5, executor=executor, batch=2)
    finally:
        executor.shutdown()
    assert numbers(rows) == numbers(serial_rows)


def test_same_seed_same_numbers_on_a_dask_cluster(serial_rows):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
    ) as cluster:
        executor = executor_for(scheduler=cluster.scheduler_address)
        try:
            rows = montecarlo(SHORT, ["vs", "vs-eq"], 6, 5, executor=executor, batch=2)
        finally:
            from scara_pin.studies import close_executor

            close_executor(executor)
    assert numbers(rows) == numbers(serial_rows)


def test_summary_is_median_p95_and_max_per_joint(serial_rows):
    summary = summarise(serial_rows)
    values = np.array([r["max_abs_position_error"] for r in serial_rows if r["controller"] == "vs"])
    got = summary["vs"]["max_abs_position_error"]
    np.testing.assert_allclose(got["median"], np.median(values, axis=0))
    np.testing.assert_allclose(got["p95"], np.percentile(values, 95, axis=0))
    np.testing.assert_allclose(got["max"], values.max(axis=0))


def test_summary_of_the_tool_error_is_median_p95_and_max(serial_rows):
    summary = summarise(serial_rows)
    values = np.array([r["tool_max_position_error_mm"] for r in serial_rows if r["controller"] == "vs-eq"])
    got = summary["vs-eq"]["tool_max_position_error_mm"]
    assert got["median"] == pytest.approx(np.median(values))
    assert got["p95"] == pytest.approx(np.percentile(values, 95))
    assert got["max"] == pytest.approx(values.max())


def test_montecarlo_cli_json_and_outputs(tmp_path, capsys):
    out, figure = tmp_path / "rows.csv", tmp_path / "mc.png"
    argv = [
        "montecarlo",
        "--runs",
        "3",
        "--seed",
        "2",
        "--controllers",
        "vs,ct",
        "--workers",
        "1",
        "--hold",
        "0.1",
        "--json",
        "--out",
        str(out),
        "--plot",
        str(figure),
    ]
    assert main(argv) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    # No progress bar with --json; only where the files went.
    assert captured.err.splitlines() == [
        f"scara-pin: wrote rows {out.resolve()}",
        f"scara-pin: wrote figure {figure.resolve()}",
    ]
    assert (report["runs"], report["seed"], len(report["rows"])) == (3, 2, 6)
    assert set(report["summary"]) == {"vs", "ct"}
    assert set(report["summary"]["vs"]["max_abs_position_error"]) == {"median", "p95", "max"}
    assert {"controller", "run"} | METRIC_KEYS <= set(report["rows"][0])
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# scara_pin montecarlo {") and json.loads(lines[0].split(" ", 3)[3])["seed"] == 2
    assert len(lines) == 2 + 6 and lines[1].startswith("controller,run,run_seed,max_abs_position_error_joint1")
    assert lines[1].endswith(",tool_max_position_error_mm,tool_max_orientation_error_mrad")
    assert set(report["summary"]["vs"]["tool_max_position_error_mm"]) == {"median", "p95", "max"}
    assert figure.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--runs", "0"], "runs must be a whole number >= 1"),
        (["--batch", "0"], "batch must be a whole number >= 1"),
        (["--workers", "0"], "workers must be a whole number >= 1"),
        (["--seed", "-1"], "seed must be a whole number >= 0"),
        (["--out", "rows.txt"], "--out must end in .csv or .parquet"),
    ],
)
def test_montecarlo_bad_input_is_one_line(argv, match, capsys):
    assert main(["montecarlo", "--controllers", "vs", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err


def test_unknown_controller_in_a_study():
    with pytest.raises(InvalidArgument, match="unknown controllers"):
        montecarlo(SHORT, ["smc"], 1, 0)


def test_parquet_rows_carry_the_settings(tmp_path):
    pyarrow_parquet = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "rows.parquet"
    assert (
        main(["montecarlo", "--runs", "2", "--controllers", "vs", "--workers", "1", "--hold", "0.0", "--out", str(out)])
        == 0
    )
    table = pyarrow_parquet.read_table(out)
    assert table.num_rows == 2 and json.loads(table.schema.metadata[b"scara_pin_montecarlo"])["runs"] == 2


def test_grid_keeps_the_base_gains_only_for_the_base_controller():
    from scara_pin.studies import grid

    base = Scenario(hold=0.1, gains={"boundary_layer": [0.1, 0.3]})
    cells = grid(base, ["vs", "ct"], [1.0, 1.3])
    assert [dict(c.gains) for c in cells] == [{"boundary_layer": (0.1, 0.3)}] * 2 + [{}] * 2
    assert [c.mass_scale for c in cells] == [1.0, 1.3, 1.0, 1.3]


def test_a_batched_study_row_is_the_run_alone(serial_rows):
    """The lockstep batch against plain single runs (Simulation), not only against other batches."""
    from scara_pin.studies import run_scenario

    robot = SHORT.load_robot()
    for row in serial_rows[:4]:
        cell = SHORT.with_controller(row["controller"], plant=draw_plant(SHORT, row["run_seed"], robot))
        alone = run_scenario(cell.as_dict(), robot)
        assert numbers([alone]) == numbers([{k: v for k, v in row.items() if k not in ("run", "run_seed")}])


def test_compare_rows_do_not_depend_on_the_batch():
    base = Scenario(hold=0.05, plant={"preset": "realistic"})
    one = compare(base, ["vs", "pid"], [0.9, 1.2, 1.0], batch=1)
    grouped = compare(base, ["vs", "pid"], [0.9, 1.2, 1.0], batch=2)
    assert numbers(one) == numbers(grouped)
    assert [row["mass_scale"] for row in grouped] == [0.9, 1.2, 1.0] * 2

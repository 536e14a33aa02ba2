"""Studies: the comparison grid, Monte Carlo reproducibility on 1 worker, 2 workers and a Dask cluster."""

from __future__ import annotations

import json
import re
import sys

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.cli import main
from scara_pin.scenario import Scenario
from scara_pin.studies import compare, executor_for
from scara_pin.studies.montecarlo import RANGES, draw_plant, montecarlo, run_seeds, summarise
from scara_pin.studies.tune import tune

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


# What the module docstring and the README say is drawn, written out (not read from RANGES).
DOCUMENTED_DRAWS = {
    "link_mass_scale": (0.8, 1.2),
    "link_inertia_scale": (0.8, 1.2),
    "payload_fraction": (0.0, 0.1),
    "friction_scale": (0.5, 1.5),
}
# A base plant unlike any preset: its own link scales, payload, lag, encoder, friction and delay.
BASE_PLANT = {
    "preset": "realistic",
    "link_mass_scales": [1.1, 0.9, 1.05, 1.0],
    "payload": {"mass": 2.0, "center": [0.0, 0.0, 0.05], "inertia": [0.01, 0.01, 0.02]},
    "actuator_lag": [3e-3, 4e-3],
    "encoder_counts": 4096,
    "sensor_noise": 1e-5,
    "friction": {"coulomb": [6.0, 3.0]},
    "delay_ticks": 2,
    "armature": [0.1, 0.05],
}


@pytest.fixture(scope="module")
def draws():
    """400 drawn plants around BASE_PLANT, as ratios to the base (the drawn factors themselves)."""
    base = Scenario(plant=BASE_PLANT)
    robot = base.load_robot()
    spec = base.plant_spec(robot)
    moving_mass = float(sum(inertia.mass for inertia in robot.model.inertias[1:]))
    out = {name: [] for name in DOCUMENTED_DRAWS}
    for seed in run_seeds(3, 400):
        plant = Scenario(plant=draw_plant(base, seed, robot)).plant_spec(robot)
        out["link_mass_scale"] += (np.array(plant.link_mass_scales) / np.array(spec.link_mass_scales)).tolist()
        out["link_inertia_scale"] += (np.array(plant.link_inertia_scales) / np.array(spec.link_mass_scales)).tolist()
        out["payload_fraction"].append((plant.payload["mass"] - spec.payload["mass"]) / moving_mass)
        ratios = {key: np.array(plant.friction[key]) / np.array(spec.friction[key]) for key in ("coulomb", "viscous")}
        scale = ratios["coulomb"][0]
        assert np.allclose(ratios["coulomb"], scale) and np.allclose(ratios["viscous"], scale)
        out["friction_scale"].append(ratios["coulomb"][0])
        # What is not drawn is the base's, unchanged.
        for field in ("actuator_lag", "encoder_counts", "sensor_noise", "delay_ticks", "armature", "mass_scale"):
            assert getattr(plant, field) == getattr(spec, field), field
        assert plant.payload["center"] == spec.payload["center"] and plant.payload["inertia"] == spec.payload["inertia"]
        assert plant.seed == seed % 2**31
    return {name: np.array(values) for name, values in out.items()}


def test_the_draws_are_the_documented_ones():
    assert RANGES == DOCUMENTED_DRAWS


@pytest.mark.parametrize("name", sorted(DOCUMENTED_DRAWS))
def test_each_documented_draw_is_uniform_on_its_range_around_the_base_plant(draws, name):
    """A draw dropped (all ratios 1), narrowed, widened or shifted fails: its values against U(low, high)."""
    from scipy import stats

    low, high = DOCUMENTED_DRAWS[name]
    values = draws[name]
    assert values.min() >= low and values.max() <= high
    assert values.min() < low + 0.02 * (high - low) and values.max() > high - 0.02 * (high - low)
    assert stats.kstest(values, stats.uniform(low, high - low).cdf).pvalue > 1e-3


def test_mass_and_inertia_are_drawn_independently(draws):
    assert abs(np.corrcoef(draws["link_mass_scale"], draws["link_inertia_scale"])[0, 1]) < 0.1


def test_a_study_uses_the_base_plants_payload():
    """The bug: each drawn plant replaced the base's payload, so rows were the same with and without it."""
    light = montecarlo(SHORT, ["ct"], 2, 5)
    heavy = montecarlo(Scenario(hold=0.1, plant={"payload": {"mass": 8.0}}), ["ct"], 2, 5)
    for a, b in zip(light, heavy, strict=True):
        assert max(b["max_abs_position_error"]) > 1.5 * max(a["max_abs_position_error"])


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


def no_work(*args, **kwargs):
    raise AssertionError("the study started work before refusing its input")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: montecarlo(SHORT, [], 2, 0), "controllers is empty: name at least one of"),
        (lambda: montecarlo(SHORT, "vs", 2, 0), "controllers must be a list of names"),
        (lambda: montecarlo(SHORT, ["vs", "vs"], 2, 0), r"controllers \['vs'\] given more than once"),
        (lambda: montecarlo(SHORT, ["vs"], 1e9, 0), "runs must be a whole number >= 1, got 1000000000.0"),
        (lambda: montecarlo(SHORT, ["vs"], 10**9, 0), "the study keeps 1000000000 rows, about .* GiB, more than half"),
        (lambda: montecarlo(SHORT, ["vs"], 2, -1), "seed must be a whole number >= 0, got -1"),
        (lambda: montecarlo(SHORT, ["vs"], 2, 0, batch=0), "batch must be a whole number >= 1"),
        (lambda: montecarlo(Scenario(duration=1e7), ["vs"], 2, 0), "their logs need .* GiB"),
        (lambda: compare(SHORT, ["vs"], [float("inf")]), "mass scales must be a non-empty list of finite numbers > 0"),
        (lambda: compare(SHORT, ["vs"], "1.0"), "mass scales must be a list"),
        (lambda: compare(SHORT, [], [1.0]), "controllers is empty"),
        (lambda: tune(SHORT, population=1), "population must be a whole number >= 2, got 1"),
        (lambda: tune(SHORT, seed=-3), "seed must be a whole number >= 0, got -3"),
        (lambda: tune(SHORT, seed=1.5), "seed must be a whole number >= 0, got 1.5"),
        (lambda: tune(SHORT, train_plants=True), "train_plants must be a whole number >= 1, got True"),
        (lambda: tune(Scenario(duration=1e7)), "their logs need .* GiB"),
    ],
)
def test_study_inputs_are_refused_before_any_work(monkeypatch, call, match):
    for name in ("compare", "montecarlo", "tune"):
        monkeypatch.setattr(sys.modules[f"scara_pin.studies.{name}"], "map_tasks", no_work)
    with pytest.raises(InvalidArgument, match=match) as info:
        call()
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["montecarlo", "--controllers", ""], "controllers is empty"),
        (["compare", "--controllers", ","], "controllers is empty"),
        (["montecarlo", "--runs", "1e9"], "argument --runs: invalid int value: '1e9'"),
        (["montecarlo", "--runs", "1000000000", "--workers", "1"], "the study keeps 8000000000 rows"),
        (["montecarlo", "--seed", "-1", "--workers", "1"], "seed must be a whole number >= 0"),
        (["montecarlo", "--out", "rows.parquet"], r"Parquet needs pyarrow; pip install pyarrow"),
        (["montecarlo", "--out", "rows.xlsx"], r"--out must end in .csv or .parquet"),
        (["montecarlo", "--sensor-seed", "-1", "--workers", "1"], r"\[plant\] seed must be a whole number >= 0"),
        (["montecarlo", "--delay", "1e12"], "argument --delay: invalid int value"),
        (["montecarlo", "--payload-mass", "heavy"], "expected a number or comma-separated numbers"),
        (["tune", "--population", "1", "--workers", "1"], "population must be a whole number >= 2"),
        (["tune", "--seed", "-2", "--workers", "1"], "seed must be a whole number >= 0"),
        (["compare", "--mass-scale", "inf"], "finite numbers > 0"),
    ],
)
def test_study_command_lines_are_refused_in_one_line_before_any_work(tmp_path, monkeypatch, capsys, argv, match):
    pytest.importorskip("cma")
    for name in ("compare", "montecarlo", "tune"):
        monkeypatch.setattr(sys.modules[f"scara_pin.studies.{name}"], "map_tasks", no_work)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("scara-pin: error: "), err
    assert re.search(match, err), err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- clusters that fail
def free_port() -> int:
    """A loopback port nothing listens on (bound, then released)."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.parametrize(
    "address, match",
    [
        ("closed", r"cannot reach the Dask scheduler at tcp://127.0.0.1:\d+ within 2 s"),
        ("no-such-host.invalid:8786", "cannot reach the Dask scheduler at tcp://no-such-host.invalid:8786 within 2 s"),
        ("", "--scheduler must be an address like tcp://host:8786"),
        ("tcp://127.0.0.1:notaport", "is not an address like tcp://host:8786"),
        ("http://127.0.0.1:8786", "unknown scheme 'http'"),
        ("tcp://127.0.0.1:99999", "needs a host and a port in 1-65535"),
    ],
)
def test_a_scheduler_that_cannot_be_reached_is_one_line_within_the_timeout(capsys, address, match):
    import time

    pytest.importorskip("distributed")
    if address == "closed":
        address = f"tcp://127.0.0.1:{free_port()}"
    start = time.monotonic()
    assert main(["montecarlo", "--scheduler", address, "--cluster-timeout", "2", "--runs", "1"]) == 2
    assert time.monotonic() - start < 2 + 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(match, err), err


class Cluster:
    """A Dask scheduler and no-nanny workers as processes of their own on loopback, stopped by PID."""

    def __init__(self, workers: int) -> None:
        import subprocess

        self.address = f"tcp://127.0.0.1:{free_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.processes: list[subprocess.Popen] = []
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.scheduler = self._start(
            ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], quiet
        )
        worker = ["distributed.cli.dask_worker", self.address, "--no-nanny", "--nthreads", "1", "--no-dashboard"]
        self.workers = [self._start([*worker, "--host", "127.0.0.1"], quiet) for _ in range(workers)]
        from distributed import Client

        self.client = Client(self.address, timeout=30, set_as_default=False)
        self.client.wait_for_workers(workers, timeout=60)

    def _start(self, module_and_args, quiet):
        import subprocess

        process = subprocess.Popen([sys.executable, "-m", *module_and_args], **quiet)
        self.processes.append(process)
        return process

    def wait_until_busy(self, timeout: float = 60.0) -> None:
        """Until a task of the study runs on a worker."""
        import time

        deadline = time.monotonic() + timeout
        while not any(self.client.processing().values()):
            assert time.monotonic() < deadline, "the study never started on the cluster"
            time.sleep(0.02)

    def kill(self, process) -> None:
        import signal

        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)

    def close(self) -> None:
        self.client.close(timeout=5)
        for process in self.processes:
            if process.poll() is None:
                self.kill(process)


@pytest.fixture
def cluster_of(request):
    pytest.importorskip("distributed")
    made = []

    def make(workers):
        made.append(Cluster(workers))
        return made[-1]

    yield make
    for cluster in made:
        cluster.close()


def study(tmp_path, *argv):
    import subprocess

    return subprocess.Popen(
        [sys.executable, "-m", "scara_pin.cli", "montecarlo", "--controllers", "vs", "--hold", "0.1", *argv],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_a_worker_lost_mid_study_is_retried_on_the_others(tmp_path, cluster_of):
    """Dask's own resilience: the killed worker's task runs again elsewhere; the rows are the serial ones."""
    cluster = cluster_of(2)
    proc = study(tmp_path, "--scheduler", cluster.address, "--runs", "6", "--batch", "1", "--duration", "4", "--json")
    try:
        cluster.wait_until_busy()
        cluster.kill(cluster.workers[0])
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    rows = json.loads(out)["rows"]
    assert numbers(rows) == numbers(montecarlo(Scenario(hold=0.1, duration=4.0), ["vs"], 6, 0))


def lose_mid_study(tmp_path, cluster, process, timeout: float):
    """Run a study on ``cluster``, kill ``process`` once it is busy; the study's exit code, stderr and seconds after."""
    import time

    proc = study(
        tmp_path,
        "--scheduler",
        cluster.address,
        "--cluster-timeout",
        "3",
        "--runs",
        "8",
        "--batch",
        "1",
        "--duration",
        "20",
        "--out",
        str(tmp_path / "rows.csv"),
    )
    try:
        cluster.wait_until_busy()
        lost = time.monotonic()
        cluster.kill(process)
        _, err = proc.communicate(timeout=timeout)
        elapsed = time.monotonic() - lost
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err, elapsed


def test_a_study_whose_workers_are_all_lost_ends_in_one_line_and_writes_nothing(tmp_path, cluster_of):
    cluster = cluster_of(1)
    code, err, elapsed = lose_mid_study(tmp_path, cluster, cluster.workers[0], timeout=60)
    assert code == 2, err
    assert err.count("\n") == 1 and "has had no worker for 3 s (lost worker(s) ['tcp://127.0.0.1:" in err, err
    assert re.search(r"\]\): \d+ of 8 tasks unfinished\n$", err), err
    assert 3.0 <= elapsed < 3.0 + 10.0
    assert list(tmp_path.iterdir()) == []


def children_of(pid: int) -> list[int]:
    """The PIDs whose parent is ``pid`` (from /proc)."""
    from pathlib import Path

    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def running(pid: int) -> bool:
    """The process exists and is not a zombie (a zombie has ended: only its parent's wait is missing)."""
    from pathlib import Path

    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def has_imported(pid, library):
    """Whether process ``pid`` has a shared library whose path holds ``library`` mapped."""
    from pathlib import Path

    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.parametrize("where", ["local pool", "cluster without workers"])
def test_one_sigint_ends_a_study_at_once_and_writes_nothing(tmp_path, cluster_of, where):
    import signal
    import time

    out = tmp_path / "rows.csv"
    common = ["--runs", "16", "--batch", "1", "--duration", "30", "--out", str(out)]
    if where == "local pool":
        proc = study(tmp_path, "--workers", "2", *common)
        deadline = time.monotonic() + 60
        # The pool's workers have imported the library (Pinocchio is mapped in them): they are running tasks.
        while sum(has_imported(pid, "pinocchio") for pid in children_of(proc.pid)) < 2:
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.05)
        children = children_of(proc.pid)
    else:
        cluster = cluster_of(1)
        proc = study(tmp_path, "--scheduler", cluster.address, "--cluster-timeout", "600", *common)
        cluster.wait_until_busy()
        cluster.kill(cluster.workers[0])  # the study now waits for a worker (the hang)
        time.sleep(1.0)
        children = []
    try:
        start = time.monotonic()
        proc.send_signal(signal.SIGINT)  # once
        _, err = proc.communicate(timeout=30)
        assert time.monotonic() - start < 15
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err == "scara-pin: interrupted; nothing was written\n"
    assert list(tmp_path.iterdir()) == []
    deadline = time.monotonic() + 10  # the pool's processes are reaped after the parent's exit
    while [pid for pid in children if running(pid)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [pid for pid in children if running(pid)] == []


def test_a_study_whose_scheduler_is_lost_ends_in_one_line_and_writes_nothing(tmp_path, cluster_of):
    cluster = cluster_of(1)
    code, err, elapsed = lose_mid_study(tmp_path, cluster, cluster.scheduler, timeout=90)
    assert code == 2, err
    assert err.count("\n") == 1 and f"lost the Dask scheduler at {cluster.address}" in err, err
    assert elapsed < 3.0 + 10.0, (err, elapsed)
    assert list(tmp_path.iterdir()) == []

"""The command line: JSON keys, outputs, one-line errors with exit code 2."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scara_pin.cli import main
from scara_pin.results import load_result

JSON_KEYS = {
    "robot",
    "controller",
    "joint_names",
    "control_period",
    "max_abs_position_error",
    "max_abs_velocity_error",
    "rms_position_error",
    "max_abs_torque",
    "effort_limit",
    "torque_total_variation",
    "final_position_error",
    "sim_time_s",
    "wall_time_s",
}


def test_simulate_json_defaults_to_the_paper_case(capsys):
    assert main(["simulate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert JSON_KEYS <= set(out)
    assert out["robot"] == "scara" and out["controller"] == "vs" and out["control_period"] == 0.001
    assert out["parameters"]["switching_gain"] == [70.0, 50.0]
    assert all(len(out[k]) == 2 for k in JSON_KEYS if k.startswith(("max", "rms", "final", "torque", "effort")))
    assert out["sim_time_s"] == pytest.approx(2 * np.sqrt(0.5) + 0.5, abs=1e-3)


def test_simulate_reports_the_tool_error_in_json_and_summary(capsys):
    assert main(["simulate", "--json", "--controller", "pd", "--duration", "0.3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tool_frame"] == "link4"
    # The SCARA's yaw error is |e1 + e2|, no more than the sum of the joint errors [mrad].
    assert 0 < out["tool_max_orientation_error_mrad"] <= 1e3 * sum(out["max_abs_position_error"]) + 1e-9
    assert 0 < out["tool_max_position_error_mm"] <= 1e3 * 0.5 * sum(out["max_abs_position_error"]) + 1e-9
    assert main(["simulate", "--controller", "pd", "--duration", "0.3", "--tool-frame", "link2"]) == 0
    assert "\ntool link2: position error max " in capsys.readouterr().out


def test_compare_rows_carry_the_tool_error(tmp_path, capsys):
    figure = tmp_path / "compare.png"
    assert main(["compare", "--json", "--controllers", "pd,vs-eq", "--duration", "0.3", "--plot", str(figure)]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"scara-pin: wrote figure {figure.resolve()}"]
    rows = json.loads(captured.out)
    assert [row["tool_frame"] for row in rows] == ["link4", "link4"]
    assert rows[1]["tool_max_position_error_mm"] < rows[0]["tool_max_position_error_mm"]


def test_simulate_writes_a_loadable_result(tmp_path, capsys):
    path = tmp_path / "run.npz"
    assert main(["simulate", "--controller", "pid", "--kp", "2000,400", "--duration", "0.2", "--out", str(path)]) == 0
    result = load_result(path)
    assert result.controller == "pid" and result.parameters["kp"] == [2000.0, 400.0]
    assert "max|e|" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["simulate", "--robot", "pandaa"], "unknown robot 'pandaa'"),
        (["simulate", "--k1", "1,2,3"], "gain k1 must be a scalar or have 2 entries"),
        (["simulate", "--controller", "pd", "--u0", "3"], "do not apply to controller 'pd'"),
        (["simulate", "--mass-scale", "0"], "mass_scale must be a finite number > 0"),
        (["simulate", "--control-period", "-1"], "control_period must be a finite number > 0"),
        (["simulate", "--out", "run.txt"], "--out must end in .npz"),
        (["simulate", "--kp", "abc", "--controller", "pd"], "expected a number"),
        (["simulate", "--robot", "scara-4dof", "--lock", "elbow=1"], "unknown joint 'elbow'"),
        (["simulate", "--tool-frame", "tcp"], "unknown frame 'tcp'; frames of scara are ['base_link'"),
        (["simulate", "--tool-frame", ""], "tool_frame must be a non-empty string"),
        (["compare", "--tool-frame", "tcp"], "unknown frame 'tcp'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, match, capsys):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("scara-pin: error:")
    assert match in err


def test_robots_lists_arms_with_dof(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "scara        2 DOF" in out and "panda        7 DOF" in out and "kinova       6 DOF" in out


def test_console_script_has_no_traceback_on_bad_input():
    proc = subprocess.run(
        [sys.executable, "-m", "scara_pin.cli", "simulate", "--robot", "/no/such.urdf"], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_simulate_writes_figure_and_page_then_view_replays(tmp_path, capsys):
    run, figure, page = tmp_path / "run.npz", tmp_path / "fig.png", tmp_path / "page.html"
    assert main(["simulate", "--duration", "0.3", "--out", str(run), "--plot", str(figure), "--html", str(page)]) == 0
    assert figure.read_bytes()[:4] == b"\x89PNG" and "MeshCat.Viewer" in page.read_text()
    wrote = [line for line in capsys.readouterr().err.splitlines() if " wrote " in line]
    assert wrote == [
        f"scara-pin: wrote result {run.resolve()}",
        f"scara-pin: wrote figure {figure.resolve()}",
        f"scara-pin: wrote playback page {page.resolve()}",
    ]
    replay = tmp_path / "replay.html"
    assert main(["view", str(run), "--html", str(replay)]) == 0
    assert f"scara-pin: wrote playback page {replay.resolve()}" in capsys.readouterr().err
    assert replay.stat().st_size == pytest.approx(page.stat().st_size, rel=0.05)
    assert main(["view", str(run), "--view-seconds", "0.2"]) == 0
    assert "meshcat: http://127.0.0.1:" in capsys.readouterr().err


def test_view_of_a_version_1_file_computes_the_tool_path(tmp_path, capsys):
    run, page = tmp_path / "old.npz", tmp_path / "old.html"
    assert main(["simulate", "--controller", "pd", "--duration", "0.3", "--out", str(run), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    with np.load(run) as archive:
        arrays = {key: archive[key] for key in archive.files if not key.startswith("tool_")}
    header = json.loads(str(arrays["header"]))
    header["format_version"] = 1
    del header["tool_frame"]
    arrays["header"] = np.array(json.dumps(header))
    np.savez(run, **arrays)
    assert load_result(run).tool is None
    assert main(["view", str(run), "--html", str(page)]) == 0
    text = page.read_text()
    assert "tool path (link4), actual" in text
    assert f"tool error: max {summary['tool_max_position_error_mm']:.3g} mm" in text


def test_view_of_missing_file_is_one_line(capsys):
    assert main(["view", "missing.npz"]) == 2
    assert "no result file 'missing.npz'" in capsys.readouterr().err


def test_urdf_without_limits_is_reported_by_the_completeness_check(tmp_path, capsys):
    urdf = tmp_path / "pendulum.urdf"
    urdf.write_text(
        """<robot name="pendulum"><link name="base"/>
        <link name="bob"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
        <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="hinge" type="continuous"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/></joint>
        </robot>"""
    )
    assert main(["simulate", "--robot", str(urdf)]) == 2
    err = capsys.readouterr().err
    assert "cannot run: hinge: no <limit> element (effort missing); hinge: no <limit> element (velocity missing)" in err


# ------------------------------------------------------------- outputs: complete or absent
def files_in(folder):
    return sorted(p.name for p in folder.iterdir())


def one_error_line(capsys, match):
    """One error line, after the run's warnings if it ran (a chattering law is named before its outputs)."""
    lines = capsys.readouterr().err.splitlines()
    errors = [line for line in lines if not line.startswith("scara-pin: warning:")]
    assert len(errors) == 1 and errors[0].startswith("scara-pin: error:"), lines
    assert match in errors[0], lines


def test_a_folder_in_the_files_place_is_refused_before_the_run(tmp_path, capsys):
    (tmp_path / "run.npz").mkdir()
    assert main(["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz")]) == 2
    one_error_line(capsys, "is a folder; give a file name")


def test_a_folder_that_takes_no_files_is_refused_before_the_run(tmp_path, capsys):
    assert main(["simulate", "--duration", "0.05", "--csv", "/proc/run.csv"]) == 2
    one_error_line(capsys, "--csv: cannot write in '/proc'")
    assert main(["simulate", "--duration", "0.05", "--plot", str(tmp_path / "missing" / "fig.png")]) == 2
    one_error_line(capsys, "does not exist")


def test_a_second_output_failing_leaves_no_file_at_all(tmp_path, capsys, monkeypatch):
    import scara_pin.results as results

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(results, "save_csv", broken)
    argv = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz"), "--csv", str(tmp_path / "run.csv")]
    assert main(argv) == 2
    one_error_line(capsys, "No space left on device")
    assert files_in(tmp_path) == []


def test_an_interrupt_while_writing_leaves_no_file(tmp_path, capsys, monkeypatch):
    import scara_pin.results as results

    original = results.save_csv

    def interrupted(result, path):
        original(result, path)  # the temporary file exists: then Ctrl-C arrives
        raise KeyboardInterrupt

    monkeypatch.setattr(results, "save_csv", interrupted)
    argv = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz"), "--csv", str(tmp_path / "run.csv")]
    assert main(argv) == 130
    lines = capsys.readouterr().err.splitlines()  # the run's warnings (a chattering law), then one line
    assert lines[-1] == "scara-pin: interrupted; nothing was written", lines
    assert all(line.startswith("scara-pin: warning:") for line in lines[:-1]), lines
    assert files_in(tmp_path) == []


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_a_run_is_one_line_and_writes_nothing(tmp_path, signum, code):
    """The signal is sent once the run has started: the line it prints just before simulating.

    A switching gain above joint 7's effort limit (12 N m) makes ``simulate`` print one finding
    before the run, the fact this test waits for (a fixed sleep let a quiet machine finish the
    120 s Panda run, 2.7 s at 45x real time, before the signal came).
    """
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "scara_pin.cli",
            "simulate",
            "--robot",
            "panda",
            "--controller",
            "vs",
            "--u0",
            "80,80,80,80,10,10,13",
            "--duration",
            "120",
            "--out",
            str(tmp_path / "run.npz"),
        ],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    first = proc.stderr.readline()  # blocks until the pre-run finding (or the end of the stream)
    assert "panda_joint7's switching gain 13 is above its effort limit" in first, first
    proc.send_signal(signum)
    out, rest = proc.communicate(timeout=60)
    assert proc.returncode == code, first + rest
    assert "Traceback" not in rest and rest.count("\n") == 1 and "nothing was written" in rest, rest
    assert out == ""
    assert files_in(tmp_path) == []


@pytest.mark.parametrize("delay", [0.5, 0.8, 1.1, 1.4, 2.0])
def test_ctrl_c_at_any_moment_is_one_line_exit_130_and_nothing_written(tmp_path, delay):
    """Issue 25: a traceback in the first second (imports), and between ~1.2 and 1.5 s the run finished and wrote.

    The second window was trimesh (imported by the robot loader through yourdfpy) catching BaseException
    around its optional imports: the KeyboardInterrupt was swallowed. Now the signal is remembered and
    every commit checks it. A 120 s simulation keeps the work going past the last delay. Before 0.5 s
    on a loaded host the signal can still land in Python's own start-up (site, runpy), before any line of
    ours runs: 40 ms idle, up to 150 ms measured at a load of 3 on 2 cores.
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "scara_pin.cli", "simulate", "--duration", "600", "--out", str(tmp_path / "run.npz")],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = [line for line in err.splitlines() if not line.startswith("scara-pin: warning:")]
    assert proc.returncode == 130, err
    assert lines == ["scara-pin: interrupted; nothing was written"], err
    assert files_in(tmp_path) == []


def test_an_interrupt_a_library_swallowed_still_stops_the_command(tmp_path, capsys, monkeypatch):
    import scara_pin.results as results

    original = results.save_npz

    def swallowing(result, path):
        try:  # what trimesh does around its optional imports
            signal.raise_signal(signal.SIGINT)
        except BaseException:
            pass
        return original(result, path)

    monkeypatch.setattr(results, "save_npz", swallowing)
    assert main(["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz")]) == 130
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1] == "scara-pin: interrupted; nothing was written", lines
    assert files_in(tmp_path) == []


def test_a_signal_while_outputs_are_renamed_waits_and_is_said(tmp_path, capsys, monkeypatch):
    # All outputs or none: a signal in the middle of the renames must not leave one file without the other.
    import scara_pin.files as files

    renames = []
    original = os.replace

    def replace(source, target):
        if Path(target).name in ("run.npz", "run.csv"):  # the commit's renames, not a writer's own
            renames.append(target)
            if len(renames) == 1:
                signal.raise_signal(signal.SIGTERM)
        return original(source, target)

    monkeypatch.setattr(files.os, "replace", replace)
    argv = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "run.npz"), "--csv", str(tmp_path / "run.csv")]
    assert main(argv) == 128 + signal.SIGTERM
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1] == "scara-pin: stopped by SIGTERM; its outputs had been written (they are complete)", lines
    assert files_in(tmp_path) == ["run.csv", "run.npz"]


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--duration", "1e9", "--control-period", "1e-6"], "their logs need"),
        (["--duration", "1e300", "--control-period", "1e-300"], "too many to run"),
    ],
)
def test_sizes_that_cannot_run_say_so(argv, match, capsys):
    assert main(["simulate", *argv]) == 2
    one_error_line(capsys, match)


def test_non_blocking_findings_are_printed_as_warnings(capsys):
    assert main(["simulate", "--robot", "ur5", "--duration", "0.01", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "scara-pin: warning: ee_link: link has geometry but zero mass" in err
    tolerance = json.loads(out)["tracking_tolerance"]  # what the gains promise, per joint
    assert len(tolerance) == 6 and min(tolerance) == 0.01


def test_the_summary_states_the_tolerance_the_gains_promise(capsys):
    assert main(["simulate", "--duration", "0.05"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("tracking tolerance"))
    # the paper's gains (23): eps / k1 = 0.05 / 10 and 0.15 / 10; the 0.01 floor binds on joint 1
    assert line == "tracking tolerance the gains promise per joint: 0.01 0.015"


# ---------------------------------------------------------------- the live viewer's lifetime
@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("view") / "run.npz"
    assert main(["simulate", "--duration", "0.2", "--out", str(path)]) == 0
    return path


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_live_viewer_stops_cleanly_on_signals_and_frees_its_ports(saved_run, signum):
    psutil = pytest.importorskip("psutil")
    proc = subprocess.Popen(
        [sys.executable, "-m", "scara_pin.cli", "view", str(saved_run)],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    line = ""
    deadline = time.monotonic() + 60
    while "meshcat: http" not in line and time.monotonic() < deadline:
        line = proc.stderr.readline()
    assert "meshcat: http://127.0.0.1:" in line, line
    port = int(line.split("127.0.0.1:")[1].split("/")[0])
    children = psutil.Process(proc.pid).children(recursive=True)
    assert children, "the meshcat server runs as a child process"
    proc.send_signal(signum)
    _, rest = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "Traceback" not in rest, rest
    assert "viewer stopped" in rest
    psutil.wait_procs(children, timeout=10)
    assert not any(child.is_running() and child.status() != psutil.STATUS_ZOMBIE for child in children)
    listening = [c for c in psutil.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    assert port not in {c.laddr.port for c in listening}


def test_plant_options_reach_the_plant(capsys):
    argv = [
        "simulate",
        "--duration",
        "0.3",
        "--json",
        "--friction-coulomb",
        "20,5",
        "--delay",
        "1",
        "--encoder-counts",
        "65536",
        "--velocity-cutoff",
        "200",
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--duration", "0.3", "--json"]) == 0
    ideal = json.loads(capsys.readouterr().out)
    assert max(out["max_abs_position_error"]) > 1.5 * max(ideal["max_abs_position_error"])


def test_parquet_without_pyarrow_says_how_to_get_it(tmp_path, capsys, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.startswith("pyarrow"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    argv = [
        "montecarlo",
        "--runs",
        "1",
        "--controllers",
        "vs",
        "--workers",
        "1",
        "--hold",
        "0.0",
        "--out",
        str(tmp_path / "rows.parquet"),
    ]
    assert main(argv) == 2
    assert "pip install pyarrow" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--sensor-seed", "-1", "--encoder-counts", "4096"], "[plant] seed must be a whole number >= 0, got -1"),
        (["--delay", "1e12"], "argument --delay: invalid int value: '1e12'"),
        (["--friction-coulomb", "nan"], "[plant] friction.coulomb must be a number or a list of numbers >= 0"),
        (["--actuator-lag=-1e-3"], "[plant] actuator_lag must be a number or a list of numbers >= 0 [s]"),
        (["--armature", "1,2,3"], "plant armature must be a number or 2 numbers, got [1.0, 2.0, 3.0]"),
        (["--payload-mass=-2"], "[plant] payload.mass must be a finite number >= 0 [kg]"),
        (["--velocity-cutoff", "50"], "velocity_cutoff needs encoder_counts"),
        (["--encoder-counts", "0"], "[plant] encoder_counts must be a number or a list of numbers >= 1"),
        # A RuntimeWarning (2 pi / 1e-320 is inf) and "an estimator's starting position must be finite" before.
        (["--plant", "realistic", "--encoder-counts", "1e-320"], "list of numbers >= 1 [counts per rev], each finite"),
        (["--plant", "realistic", "--encoder-counts", "0.5"], "encoder_counts must be a number or a list of numbers"),
        (["--plant", "realistic", "--friction-coulomb", "20"], "must be >= coulomb"),
    ],
)
def test_bad_plant_flags_are_one_line_before_the_run(argv, match, capsys):
    assert main(["simulate", "--duration", "0.05", *argv]) == 2
    one_error_line(capsys, match)


@pytest.mark.parametrize(
    "argv",
    [
        ["--plant", "realistic", "--sensor-noise", "2e-5"],  # issue 18: the preset has the encoder
        ["--plant", "realistic", "--velocity-cutoff", "50"],
        ["--plant", "realistic", "--friction-coulomb", "5,2"],  # the preset's breakaway and viscous stay
        ["--plant", "realistic", "--sensor-seed", "3", "--delay", "2", "--payload-mass", "1.5"],
    ],
)
def test_plant_flags_change_a_preset(argv, capsys):
    assert main(["simulate", "--duration", "0.05", "--json", *argv]) == 0
    assert json.loads(capsys.readouterr().out)["controller"] == "vs"


def test_simulate_warns_a_hardware_user_of_a_chattering_law(capsys):
    assert main(["simulate"]) == 0  # the paper's vs at 1 ms
    err = capsys.readouterr().err
    assert "warning: vs chatters at a control period of 1 ms: in this run its torque sweeps" in err
    assert "use vs-implicit, sta (chattering-free at this period)" in err
    assert main(["simulate", "--controller", "vs-implicit"]) == 0  # the same gains, implicit
    assert "chatters" not in capsys.readouterr().err

"""The command line: JSON keys, outputs, one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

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
    replay = tmp_path / "replay.html"
    assert main(["view", str(run), "--html", str(replay)]) == 0
    assert replay.stat().st_size == pytest.approx(page.stat().st_size, rel=0.05)
    assert main(["view", str(run), "--view-seconds", "0.2"]) == 0
    assert "meshcat: http://127.0.0.1:" in capsys.readouterr().err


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

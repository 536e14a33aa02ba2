"""The example scripts run (non-interactive flags), as CI runs them."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def run(*args):
    proc = subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_reproduce_paper_quick():
    out = run(SCRIPTS / "reproduce_paper.py", "--quick")
    assert "paper (23), T = 1 ms" in out and "predicted: chattering stops once q2 passes" in out


def test_benchmark_reports_ratios_and_accuracy():
    report = json.loads(
        run(
            SCRIPTS / "benchmark.py",
            "--repeat",
            "1",
            "--json",
            "--study-runs",
            "4",
            "--batch-size",
            "3",
            "--cli-runs",
            "2",
            "--no-ros",  # the ROS rows' script has its own test in test_ros.py
        )
    )
    assert report["study"]["pool_2_runs_per_s"] > 0
    assert report["simulation"]["tool_path_over_run"] > 0
    assert all(report["references"][k] > 0 for k in ("lspb_s", "time_optimal_s", "pick_place_tool_path_time_optimal_s"))
    assert report["batch"]["batch_size"] == 3
    assert all(report["batch"][p]["batch_per_member_s"] > 0 for p in ("ideal", "realistic"))
    assert report["montecarlo_cli"]["runs"] == 2 and report["montecarlo_cli"]["single_runs_s"] > 0
    mujoco = report["mujoco"]  # None without the bench extra (CI); else the same job agrees to round-off
    assert mujoco is None or mujoco["max_q_difference_rad"] < 1e-12
    assert set(report["scara"]) >= {"rnea_us", "vs_us", "ct_us"}
    assert report["simulation"]["max_q_difference_vs_10x_finer_rad"] < 5e-10
    assert {"plain_rk4_1ms_rtf", "plain_rk4_0p1ms_rtf", "scara_pin_rtf"} <= set(report["simulation"])


def test_control_loop_runs_at_a_real_rate_and_reports_it():
    out = run(SCRIPTS / "control_loop.py", "--duration", "0.2", "--rate", "500")
    # How many ticks the wall clock gives depends on the machine's load: the report's shape does not.
    shape = r"^\d+ ticks of vs on scara at 500 Hz in [\d.]+ s \(achieved [\d.]+ Hz\); overruns: \d+"
    assert re.search(shape, out, re.M)
    assert "compute per tick" in out and "99th percentile" in out and "max |e| per joint" in out
    assert "warning: vs chatters at a control period of 2 ms" in out  # what a hardware user must hear


def test_control_loop_refuses_a_bad_rate_in_one_line():
    proc = subprocess.run(
        [sys.executable, SCRIPTS / "control_loop.py", "--rate", "nan"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--rate" in proc.stderr


def test_arm_table_rows():
    out = run(SCRIPTS / "arm_table.py", "--arms", "ur5,xarm6_gripper")
    rows = [line for line in out.splitlines() if line.startswith("| ur5") or line.startswith("| xarm6_gripper")]
    assert len(rows) == 2 and "drive_joint" in rows[1]


def test_reproduce_experiment_quick():
    out = run(SCRIPTS / "reproduce_experiment.py", "--quick")
    assert "| ideal (the simulation's plant) |" in out and "| all: realistic preset |" in out


def test_estimation_study_quick():
    out = run(SCRIPTS / "estimation_study.py", "--quick")
    assert "acceleration bound (Levant's L, order 1):" in out
    assert "| difference, 100 Hz (the preset) | 1.65 / 1.65 |" in out  # T/2 + a T / (1 - a) = 1.64 ms
    assert "| vs | exact velocity (no encoder) |" in out and "| levant 1, L = arm's bound |" in out

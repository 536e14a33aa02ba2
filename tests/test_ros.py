"""``ros-controller`` and ``ros-sim`` as separate processes over DDS (skipped only where rclpy cannot be imported).

Each test picks its own random ROS_DOMAIN_ID, so tests (and other users of this host) do not hear
each other, and stops every process it started by PID.
"""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy cannot be imported: pip install 'scara_pin[ros]'")
psutil = pytest.importorskip("psutil")

from scara_pin.results import load_result  # noqa: E402
from scara_pin.scenario import Scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("t", "q", "v", "tau", "sigma")


class Processes:
    """Processes started by a test: each stopped by its PID at the end, none left behind."""

    def __init__(self, tmp_path: Path) -> None:
        self.domain = str(random.randrange(100, 230))
        self.started: list[subprocess.Popen] = []
        self.tmp = tmp_path

    def env(self, **extra) -> dict:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "FASTDDS_", "FASTRTPS_"))}
        env.update(PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=self.domain, PYTHONWARNINGS="ignore", **extra)
        return env

    def start(self, *args, name: str, prefix=(), **extra) -> subprocess.Popen:
        out = open(self.tmp / f"{name}.log", "w")
        process = subprocess.Popen(
            [*prefix, sys.executable, "-m", "scara_pin.cli", *args],
            cwd=self.tmp,
            env=self.env(**extra),
            stdout=out,
            stderr=subprocess.STDOUT,
        )
        process.name = name  # type: ignore[attr-defined]
        self.started.append(process)
        return process

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def wait_for(self, name: str, text: str, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while text not in self.log(name):
            if time.monotonic() > end:
                raise AssertionError(f"{name} never printed {text!r}:\n{self.log(name)}")
            time.sleep(0.05)

    def watch_clock(self, until: float) -> subprocess.Popen:
        """A client that exits once the arm's clock reaches ``until`` [s]; returned once it hears the arm.

        Start it after the lockstep arm and before the controller: the arm's clock moves only with the
        controller's commands, so the watcher sees every stamp, however fast the pair runs.
        """
        from scara_pin.ros.dds import LOOPBACK_PROFILE

        script = self.tmp / "clock_watch.py"
        script.write_text(CLOCK_WATCH)
        out = open(self.tmp / "watch.log", "w")
        watcher = subprocess.Popen(
            [sys.executable, str(script), str(until)],
            env=self.env(FASTDDS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE),
            stdout=out,
            stderr=subprocess.STDOUT,
        )
        watcher.name = "watch"  # type: ignore[attr-defined]
        self.started.append(watcher)
        self.wait_for("watch", "matched", timeout=60)
        return watcher

    def finish(self, process: subprocess.Popen, timeout: float = 60.0) -> int:
        try:
            return process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            raise AssertionError(f"{process.name} did not end:\n{self.log(process.name)}") from None

    def stop_all(self) -> None:
        for process in self.started:
            if process.poll() is None:
                process.kill()
                process.wait()


CLOCK_WATCH = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node("clock_watch")
    until = float(sys.argv[1])
    first, seen = [], [-1.0]  # the stamps start at the arm's epoch: its clock is the time since the first
    def stamp(message):
        ns = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        first[:] = first or [ns]
        seen[0] = max(seen[0], 1e-9 * (ns - first[0]))
    subscription = node.create_subscription(JointState, "/joint_states", stamp, 100)
    end = time.monotonic() + 60
    while subscription.get_publisher_count() == 0 and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("matched", flush=True)
    while seen[0] < until and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    print(f"clock at {seen[0]:.3f}", flush=True)
    sys.exit(0 if seen[0] >= until else 1)
    """
)
"""Exits once the arm's /joint_states stamps are ``argv[1]`` seconds past its first (its clock, not the wall's)."""


@pytest.fixture
def procs(tmp_path):
    processes = Processes(tmp_path)
    yield processes
    processes.stop_all()
    for process in processes.started:
        assert not psutil.pid_exists(process.pid) or psutil.Process(process.pid).status() == psutil.STATUS_ZOMBIE


def bound_ips(process: subprocess.Popen) -> set[str]:
    return {c.laddr.ip for c in psutil.Process(process.pid).net_connections(kind="inet") if c.laddr}


def assert_bit_for_bit(log, result, rows=None):
    for name in FIELDS:
        ours, theirs = getattr(log, name), getattr(result, name)
        assert ours.shape == theirs.shape, name
        assert np.array_equal(ours, theirs), f"{name} differs by {np.nanmax(np.abs(ours - theirs))}"


def test_lockstep_pair_gives_simulate_bit_for_bit_on_loopback_only(procs, tmp_path):
    """Lockstep is the loop ``simulate`` runs without delay: the torque answering state k acts over [kT, (k+1)T]."""
    sim = procs.start("ros-sim", "--lockstep", "--out", "sim.npz", name="sim")
    controller = procs.start("ros-controller", "--out", "ctl.npz", "--stale-periods", "2000", name="ctl")
    procs.wait_for("ctl", "vs on scara")
    procs.wait_for("sim", "lockstep")
    addresses = bound_ips(sim) | bound_ips(controller)
    assert addresses and all(ip.startswith("127.") for ip in addresses), addresses
    assert procs.finish(controller) == 0, procs.log("ctl")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0, procs.log("sim")
    expected = Scenario().build().run()
    log = load_result(tmp_path / "ctl.npz")
    assert_bit_for_bit(log, expected)
    assert log.metadata["ros"]["ticks_lost"] == 0 and log.metadata["ros"]["last_command"] == [0.0, 0.0]
    assert log.metadata["loop"]["trips"] == []
    truth = load_result(tmp_path / "sim.npz")  # the arm's own log of its true state
    n = expected.t.size
    assert np.array_equal(truth.q[:n], expected.q) and np.array_equal(truth.tau[:n], expected.tau)
    assert truth.tau.shape[0] == n + 1 and np.array_equal(truth.tau[n], [0.0, 0.0])  # the last command, applied
    assert "bound 127.0.0.1:" in procs.log("ctl") and "bound 127.0.0.1:" in procs.log("sim")


def test_a_ur5_through_the_same_pair(procs, tmp_path):
    sim = procs.start("ros-sim", "--robot", "ur5", "--lockstep", name="sim")
    controller = procs.start(
        "ros-controller", "--robot", "ur5", "--duration", "0.25", "--out", "ctl.npz", "--stale-periods", "2000",
        name="ctl",
    )  # fmt: skip
    assert procs.finish(controller) == 0, procs.log("ctl")
    sim.send_signal(signal.SIGTERM)
    assert procs.finish(sim) == 0, procs.log("sim")
    log = load_result(tmp_path / "ctl.npz")
    assert log.joint_names == Scenario(robot="ur5").load_robot().joint_names and log.q.shape == (251, 6)
    assert_bit_for_bit(log, Scenario(robot="ur5", duration=0.25).build().run())


RESET_CLIENT = textwrap.dedent(
    """
    import time
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Empty
    rclpy.init()
    node = rclpy.create_node("reset_client")
    # The lockstep arm's clock moves only when a command comes: once it has moved 20 ticks, the controller
    # is reading the new arm's states (and writing its safe torque). A reset before that would meet a loop
    # still waiting for states, which trips stale again (DDS may take seconds to match a restarted node).
    stamps = set()
    node.create_subscription(
        JointState, "/joint_states", lambda m: stamps.add((m.header.stamp.sec, m.header.stamp.nanosec)), 100
    )
    pub = node.create_publisher(Empty, "/scara_pin_controller/reset", 10)
    end = time.monotonic() + 30
    while (pub.get_subscription_count() == 0 or len(stamps) < 20) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # the subscriber's side of the match
    pub.publish(Empty())
    pub.wait_for_all_acked()
    """
)


def test_the_watchdog_trips_when_the_arm_dies_mid_move_and_only_a_reset_resumes(procs, tmp_path):
    from scara_pin.ros.dds import LOOPBACK_PROFILE

    stale = 25
    procs.start("ros-sim", "--lockstep", name="sim")
    # Lockstep runs as fast as the two processes can (3.5x real time on an idle CI machine, slower under
    # load): the kill waits for the arm's clock to pass 0.6 s, whatever the speed.
    watcher = procs.watch_clock(0.6)
    controller = procs.start(
        "ros-controller", "--out", "ctl.npz", "--stale-periods", str(stale), "--timing", "times.npz",
        "--duration", "600", name="ctl",  # the move, then its goal held: it runs until stopped
    )  # fmt: skip
    assert procs.finish(watcher) == 0, procs.log("watch")
    procs.started[0].kill()  # SIGKILL: no goodbye from the arm
    procs.started[0].wait()
    procs.wait_for("ctl", "stale guard tripped")
    time.sleep(0.3)
    assert controller.poll() is None  # it waits for states to come back and a reset
    # The arm comes back (a new process, at the move's start): the safe state, not the law, until a reset.
    procs.start("ros-sim", "--lockstep", name="sim2")
    procs.wait_for("sim2", "lockstep")
    time.sleep(0.5)
    script = tmp_path / "reset.py"
    script.write_text(RESET_CLIENT)
    client = subprocess.Popen(
        [sys.executable, str(script)], env=procs.env(FASTDDS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE)
    )
    procs.started.append(client)
    assert client.wait(40) == 0
    time.sleep(0.5)
    controller.send_signal(signal.SIGINT)
    assert procs.finish(controller) == 0, procs.log("ctl")
    log = load_result(tmp_path / "ctl.npz")
    trips = log.metadata["loop"]["trips"]
    assert [trip["guard"] for trip in trips][:1] == ["stale"], trips
    assert trips[0]["value"] == stale  # tripped after exactly `stale` periods without a state
    assert 0.05 < trips[0]["t"] < 1.9  # mid-move
    # After the reset the law ran again, far from its reference (the new arm is at the start): tracking trips.
    assert [trip["guard"] for trip in trips] == ["stale", "tracking"], trips
    law_ran = np.isfinite(log.sigma).all(axis=1)
    before = log.t <= trips[0]["t"]
    assert law_ran[before].all()
    back = ~before & (log.t < trips[1]["t"])
    assert back.any() and not law_ran[back][:-1].any()  # states back, tripped: safe torques only
    ros = log.metadata["ros"]
    # One command per state, one safe command at the stale trip, then silence until the arm came back.
    assert ros["commands_written"] == ros["states_received"] + 2  # + the zero at SIGINT
    assert ros["last_command"] == [0.0] * 2 and ros["stopped_by"] == "SIGINT"
    times = np.load(tmp_path / "times.npz")
    assert times["written"].size == ros["commands_written"]
    assert "stale guard tripped" in procs.log("ctl") and "reset requested" in procs.log("ctl")


def test_a_signal_before_the_first_state_shows_in_the_exit_code_and_writes_nothing(procs, tmp_path):
    controller = procs.start("ros-controller", "--out", "ctl.npz", name="ctl")
    procs.wait_for("ctl", "bound")
    time.sleep(0.3)
    controller.send_signal(signal.SIGTERM)
    assert procs.finish(controller) == 128 + signal.SIGTERM
    assert not (tmp_path / "ctl.npz").exists() and not list(tmp_path.glob(".*ctl*"))


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_end_both_nodes_cleanly(procs, tmp_path, stop):
    sim = procs.start("ros-sim", "--lockstep", "--out", "sim.npz", name="sim")
    watcher = procs.watch_clock(0.5)  # the signal comes mid-move, however fast lockstep runs
    controller = procs.start("ros-controller", "--out", "ctl.npz", "--stale-periods", "2000", name="ctl")
    assert procs.finish(watcher) == 0, procs.log("watch")
    controller.send_signal(stop)
    assert procs.finish(controller) == 0, procs.log("ctl")
    time.sleep(0.3)
    sim.send_signal(signal.SIGTERM if stop == signal.SIGINT else signal.SIGINT)
    assert procs.finish(sim) == 0, procs.log("sim")
    log = load_result(tmp_path / "ctl.npz")
    ros = log.metadata["ros"]
    assert ros["stopped_by"] == stop.name and ros["last_command"] == [0.0, 0.0]
    assert log.t.size == ros["states_received"] and 0 < log.t[-1] < 1.9  # every tick that ran, logged
    expected = Scenario().build().run()
    n = log.t.size
    for name in ("q", "tau"):  # lockstep: the ticks that ran are the simulation's
        assert np.array_equal(getattr(log, name), getattr(expected, name)[:n])
    truth = load_result(tmp_path / "sim.npz")
    assert np.array_equal(truth.tau[-1], [0.0, 0.0])  # the arm got the zero command last
    assert truth.metadata["ros_sim"]["commands_received"] == ros["commands_written"]
    children = psutil.Process().children(recursive=True)
    assert not [c for c in children if c.pid in (sim.pid, controller.pid) and c.status() != psutil.STATUS_ZOMBIE]


FAKE_ARM = textwrap.dedent(
    """
    import os, sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    count_file, seconds, q0, q1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node("fake_arm")
    pub = node.create_publisher(JointState, "/joint_states", 10)
    got = []
    node.create_subscription(Float64MultiArray, "/effort_controller/commands", lambda m: got.append(1),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
    message = JointState(name=["joint1", "joint2"], position=[q0, q1], velocity=[0.0, 0.0])
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        message.header.stamp = node.get_clock().now().to_msg()
        pub.publish(message)
        rclpy.spin_once(node, timeout_sec=0.001)
        with open(count_file + ".tmp", "w") as f:
            f.write(str(len(got)))
        os.replace(count_file + ".tmp", count_file)
    """
)


def netns_available() -> bool:
    if shutil.which("ip") is None or os.geteuid() != 0:
        return False
    name = f"scara_pin_probe_{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", name], capture_output=True).returncode == 0
    if made:
        subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return made


@pytest.fixture
def namespace():
    if not netns_available():
        pytest.skip("network namespaces are not available here (needs root and `ip netns`)")
    tag = random.randrange(10, 250)
    name, host, peer = f"scara_pin_{os.getpid()}_{tag}", f"spH{tag}", f"spN{tag}"
    host_ip, peer_ip = f"10.231.{tag}.1", f"10.231.{tag}.2"

    def ip(*args, ns=None):
        prefix = ["ip", "netns", "exec", ns] if ns else []
        subprocess.run([*prefix, "ip", *args], check=True, capture_output=True)

    ip("netns", "add", name)
    try:
        ip("link", "add", host, "type", "veth", "peer", "name", peer)
        ip("link", "set", peer, "netns", name)
        ip("addr", "add", f"{host_ip}/24", "dev", host)
        ip("link", "set", host, "up")
        ip("addr", "add", f"{peer_ip}/24", "dev", peer, ns=name)
        ip("link", "set", peer, "up", ns=name)
        ip("link", "set", "lo", "up", ns=name)
        ip("route", "add", "default", "dev", peer, ns=name)
        yield name, host_ip, peer_ip
    finally:
        subprocess.run(["ip", "link", "del", host], capture_output=True)
        subprocess.run(["ip", "netns", "del", name], capture_output=True)


def test_joint_states_from_another_network_namespace_get_no_command(procs, tmp_path, namespace):
    name, host_ip, peer_ip = namespace
    script = tmp_path / "fake_arm.py"
    script.write_text(FAKE_ARM)
    counts = tmp_path / "commands.txt"
    start = Scenario().build().reference.start
    fake = subprocess.Popen(
        ["ip", "netns", "exec", name, sys.executable, str(script), str(counts), "30", *map(str, start)],
        env=procs.env(ROS_STATIC_PEERS=host_ip),
        stdout=open(tmp_path / "fake.log", "w"),
        stderr=subprocess.STDOUT,
    )
    procs.started.append(fake)
    fake.name = "fake"  # type: ignore[attr-defined]
    # Both told the fake arm's address (ROS_STATIC_PEERS); only the one opened on purpose uses it. The closed one
    # commands a topic of its own: on the arm's, the opened one would see a second controller and refuse to start.
    closed = procs.start(
        "ros-controller", "--wait-for-states", "5", "--stale-periods", "200", "--command-topic", "/closed/commands",
        name="closed", ROS_STATIC_PEERS=peer_ip,
    )  # fmt: skip
    opened = procs.start(
        "ros-controller", "--allow-network", "--wait-for-states", "8", "--stale-periods", "200", "--duration", "0.2",
        "--out", "open.npz", name="opened", ROS_STATIC_PEERS=peer_ip,
    )  # fmt: skip
    assert procs.finish(closed) == 2, procs.log("closed")
    assert "no usable joint state" in procs.log("closed")  # so its loop never ran: it published no command
    assert "bound 127.0.0.1:" in procs.log("closed") and "0.0.0.0" not in procs.log("closed")
    # The control: the same fake arm does reach the opened controller, and gets its commands.
    assert procs.finish(opened) == 0, procs.log("opened")
    time.sleep(0.3)
    assert int(counts.read_text()) > 0
    assert json.loads(json.dumps(load_result(tmp_path / "open.npz").metadata["ros"]))["states_received"] > 0


def test_the_real_time_benchmark_measures_the_pair():
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "ros_benchmark.py"),
            "--rates",
            "500",
            "--executors",
            "events",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert out.returncode == 0, out.stderr
    (row,) = json.loads(out.stdout)
    assert row["ticks"] > 100 and row["rate_hz"] == 500 and row["executor"] == "events"
    latency = row["latency_ms"]
    assert 0 < latency["median"] <= latency["p99"] <= latency["max"]
    assert 0 < row["controller_share_ms"] < latency["median"]  # a share of the round trip
    assert row["states_lost"] >= 0 and 0 <= row["deadline_misses"] <= row["ticks"]
    assert set(row["cpu_share"]) == {"controller", "sim"} and len(row["tracking_ratio_vs_delay_1"]) == 2


TRAJECTORY_CLIENT = textwrap.dedent(
    """
    import json, sys, time
    import rclpy
    from builtin_interfaces.msg import Duration
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    out = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("trajectory_client")
    pub = node.create_publisher(JointTrajectory, "/scara_pin_controller/joint_trajectory", 10)
    seen = []
    node.create_subscription(String, "/scara_pin_controller/diagnostics", lambda m: seen.append(json.loads(m.data)), 10)
    end = time.monotonic() + 50
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    message = JointTrajectory(joint_names=["joint2", "joint1"])  # not the model's order
    for t, (q2, q1) in ((0.2, (0.1, 0.2)), (0.6, (0.3, 0.5))):
        message.points.append(JointTrajectoryPoint(
            positions=[q2, q1], velocities=[0.0, 0.0], time_from_start=Duration(sec=0, nanosec=int(t * 1e9))))
    # A publisher can match before the subscriber has: publish again until the diagnostics say it came.
    while time.monotonic() < end and not (seen and seen[-1]["trajectories"]["accepted"]):
        pub.publish(message)
        resend = time.monotonic() + 0.5
        while time.monotonic() < resend and not (seen and seen[-1]["trajectories"]["accepted"]):
            rclpy.spin_once(node, timeout_sec=0.05)
    accepted_at = seen[-1]["t"] if seen else 0.0
    while time.monotonic() < end and not (seen and seen[-1]["t"] > accepted_at + 0.9):
        rclpy.spin_once(node, timeout_sec=0.05)
    with open(out, "w") as f:
        json.dump(seen, f)
    """
)


def test_a_joint_trajectory_topic_drives_the_arm_and_diagnostics_report(procs, tmp_path):
    from scara_pin.ros.dds import LOOPBACK_PROFILE

    script = tmp_path / "client.py"
    script.write_text(TRAJECTORY_CLIENT)
    sim = procs.start("ros-sim", "--lockstep", name="sim")
    controller = procs.start(
        "ros-controller", "--trajectory-topic", "~/joint_trajectory", "--out", "ctl.npz",
        "--stale-periods", "2000", "--diagnostics-rate", "20", name="ctl",
    )  # fmt: skip
    client = subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "seen.json")],
        env=procs.env(FASTDDS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE),
    )
    procs.started.append(client)
    assert client.wait(60) == 0  # it saw the arm follow for 0.9 s after its trajectory came
    controller.send_signal(signal.SIGINT)  # with a trajectory topic the node runs until stopped
    assert procs.finish(controller) == 0, procs.log("ctl")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0
    log = load_result(tmp_path / "ctl.npz")
    assert log.metadata["ros"]["trajectories"] == {"accepted": 1, "rejected": 0}
    assert log.metadata["loop"]["trips"] == []
    np.testing.assert_allclose(log.reference.q[-1], [0.5, 0.3])  # the last point, in the model's order
    assert np.abs(log.position[-1] - [0.5, 0.3]).max() < 5e-3  # and the arm got there
    moving = np.flatnonzero(np.abs(log.reference.v).max(axis=1) > 0)
    assert moving.size and log.t[moving[0]] > 0  # it started when the trajectory came, not at once
    seen = json.loads((tmp_path / "seen.json").read_text())
    assert len(seen) >= 5 and all(d["safety"] == "ok" for d in seen)
    assert {"sigma", "saturated", "overruns", "states_lost", "dropped", "trip", "trajectories"} <= set(seen[-1])
    assert len(seen[-1]["sigma"]) == 2


def test_identify_over_ros_against_ros_sim(procs, tmp_path):
    """``identify --ros`` runs both moves through the ROS driver on ``ros-sim``'s arm and finds its load and rotors."""
    from scara_pin.identification import load_model
    from scara_pin.identification.excitation import default_center

    robot = Scenario().load_robot()
    start = ", ".join(f"{x:.17g}" for x in default_center(robot))
    (tmp_path / "arm.toml").write_text(f"[reference]\nstart = [{start}]\n")
    sim = procs.start(
        "ros-sim", "--config", "arm.toml", "--lockstep", "--payload-mass", "1.5", "--armature", "0.07,0.045",
        name="sim",
    )  # fmt: skip
    identify = procs.start(
        "identify", "--ros", "--base-frequency", "0.25", "--evaluations", "30", "--out", "model.toml",
        "--wait-for-states", "30", "--stale-periods", "2000", name="identify",
    )  # fmt: skip
    assert procs.finish(identify, timeout=120) == 0, procs.log("identify")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0, procs.log("sim")
    text = procs.log("identify")
    assert "torque: commanded" in text and "move 2 of 2" in text, text
    model = load_model(tmp_path / "model.toml", robot)
    nominal, identified = (np.array(model.validation[key]) for key in ("nominal_error", "identified_error"))
    # The URDF misses the 1.5 kg load and the rotors; the model identified over ROS does not.
    assert np.all(nominal > 0.05) and np.all(identified < 0.02) and np.all(identified < nominal / 5), (
        nominal,
        identified,
    )


INTRUDER = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from std_msgs.msg import Float64MultiArray
    rclpy.init()
    node = rclpy.create_node("intruder")
    pub = node.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)  # it publishes nothing
    end = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    """
)


def test_another_publisher_on_the_command_topic_is_reported_and_a_second_controller_refused(procs, tmp_path):
    """Two controllers on one arm ran side by side without a word."""
    from scara_pin.ros.dds import LOOPBACK_PROFILE

    sim = procs.start("ros-sim", "--lockstep", name="sim")
    first = procs.start("ros-controller", "--duration", "60", "--out", "a.npz", "--stale-periods", "5000", name="a")
    procs.wait_for("a", "first joint state received")
    script = tmp_path / "intruder.py"
    script.write_text(INTRUDER)
    intruder = subprocess.Popen(
        [sys.executable, str(script), "20"], env=procs.env(FASTDDS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE)
    )
    procs.started.append(intruder)
    # The running controller and the arm both say so, within the second their graph is looked at.
    procs.wait_for("a", "other publisher(s) appeared on /effort_controller/commands")
    procs.wait_for("sim", "publishers command this arm")
    intruder.kill()
    intruder.wait()
    # A second controller sees the first at start (after its first state and SETTLE) and refuses: one line,
    # exit 2, nothing written. Discovery on a loaded host can take longer than SETTLE (and, once in a CI run,
    # longer than the paper's 1.9 s move); then the second one runs and says so within a second of seeing it
    # (its graph watch), which is what this accepts too: it runs 10 s, room for a slow discovery.
    second = procs.start(
        "ros-controller", "--out", "b.npz", "--wait-for-states", "20", "--start-tolerance", "10",
        "--duration", "10", name="b",
    )  # fmt: skip
    code = procs.finish(second)
    said = procs.log("b")
    assert "Traceback" not in said
    if code == 2:
        lines = [line for line in said.splitlines() if line.startswith("scara-pin: error:")]
        assert len(lines) == 1 and "other publisher(s) already command /effort_controller/commands" in lines[0]
        assert not (tmp_path / "b.npz").exists()
    else:
        assert code == 0 and "other publisher(s) appeared on /effort_controller/commands" in said, said
    first.send_signal(signal.SIGINT)
    assert procs.finish(first) == 0, procs.log("a")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0
    assert load_result(tmp_path / "a.npz").metadata["ros"]["other_command_publishers"]


def test_states_at_half_the_control_rate_are_not_counted_as_lost(procs, tmp_path):
    """A 1 kHz controller fed 500 Hz states reported one state lost per state; it is told the rate instead."""
    sim = procs.start("ros-sim", "--rate", "500", name="sim")
    controller = procs.start("ros-controller", "--out", "ctl.npz", "--stale-periods", "50", name="ctl")
    assert procs.finish(controller) == 0, procs.log("ctl")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0
    assert "joint states come every 2 control periods (500 Hz) while the controller runs at 1000 Hz" in procs.log("ctl")
    ros = load_result(tmp_path / "ctl.npz").metadata["ros"]
    assert ros["state_rate_hz"] == 500.0
    # Before: one "lost" per state read. Real losses stay possible on a busy host (a state superseded before the
    # loop read it: 64 of 1044 measured at a load of 5 on 2 cores); the exact count is test_ros_messages'.
    assert ros["ticks_lost"] <= 0.25 * ros["states_received"], ros


def test_a_sim_without_a_controller_ends_at_its_duration(procs, tmp_path):
    """It ran until a signal; with --out it wrote an empty log `view` refused. Now: the end, and nothing to log."""
    logged = procs.start("ros-sim", "--duration", "0.5", "--out", "sim.npz", name="logged")
    assert procs.finish(logged, timeout=60) == 2, procs.log("logged")
    lines = [line for line in procs.log("logged").splitlines() if line.startswith("scara-pin: error:")]
    assert len(lines) == 1 and "no command came on /effort_controller/commands in the 0.5 s run" in lines[0]
    assert "sim.npz not written" in lines[0] and "Traceback" not in procs.log("logged")
    assert not (tmp_path / "sim.npz").exists() and not list(tmp_path.glob(".*sim*"))
    quiet = procs.start("ros-sim", "--duration", "0.5", name="quiet")
    assert procs.finish(quiet, timeout=60) == 0, procs.log("quiet")
    assert "scara_pin_sim: 0 periods, 0 commands" in procs.log("quiet")


BAD_TRAJECTORIES = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    rclpy.init()
    node = rclpy.create_node("bad_trajectories")
    pub = node.create_publisher(JointTrajectory, "/scara_pin_controller/joint_trajectory", 10)
    end = time.monotonic() + 50
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # the subscription's side of the match
    def point(positions, t):
        return JointTrajectoryPoint(positions=positions, time_from_start=Duration(sec=t))
    for names, points in (
        (["joint1"], [point([0.1], 1)]),                                  # a joint missing
        (["joint1", "joint2"], []),                                       # no points
        (["joint1", "joint2"], [point([0.1], 1)]),                        # one position for two joints
        (["joint1", "joint2"], [point([0.0, 9.0], 1)]),                   # outside the limits
    ):
        pub.publish(JointTrajectory(joint_names=names, points=points))
        time.sleep(0.2)
    """
)


def test_each_bad_trajectory_is_logged_with_its_own_reason_and_kalman_estimates(procs, tmp_path):
    """Four bad trajectories gave one log line with a wrong reason; and `--estimator kalman` could not be given."""
    from scara_pin.ros.dds import LOOPBACK_PROFILE

    sim = procs.start("ros-sim", "--lockstep", name="sim")
    controller = procs.start(
        "ros-controller", "--trajectory-topic", "~/joint_trajectory", "--out", "ctl.npz", "--stale-periods", "5000",
        "--estimator", "kalman:jerk_density=1e4:position_noise=5e-6", name="ctl",
    )  # fmt: skip
    script = tmp_path / "bad.py"
    script.write_text(BAD_TRAJECTORIES)
    client = subprocess.run(
        [sys.executable, str(script)], env=procs.env(FASTDDS_DEFAULT_PROFILES_FILE=LOOPBACK_PROFILE), timeout=60
    )
    assert client.returncode == 0
    controller.send_signal(signal.SIGINT)
    assert procs.finish(controller) == 0, procs.log("ctl")
    sim.send_signal(signal.SIGINT)
    assert procs.finish(sim) == 0
    said = [line for line in procs.log("ctl").splitlines() if "rejecting a trajectory:" in line]
    reasons = ("missing ['joint2']", "a trajectory with no points", "1 positions for 2 joints", "joint2=9 not in")
    assert len(said) == 4 and all(any(reason in line for line in said) for reason in reasons), said
    log = load_result(tmp_path / "ctl.npz")
    ros = log.metadata["ros"]
    assert ros["trajectories"] == {"accepted": 0, "rejected": 4}
    assert sorted(ros["trajectory_rejections"].values()) == [1, 1, 1, 1]
    assert np.abs(log.position - log.position[0]).max() < 1e-3  # held where it was, on Kalman's velocities

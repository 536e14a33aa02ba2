"""Figures and meshcat: the plotted data is the run's, the page draws the arm in a real browser."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from scara_pin import InvalidArgument
from scara_pin.metrics import tool_metrics, with_tool_path
from scara_pin.scenario import Scenario

matplotlib = pytest.importorskip("matplotlib")
pytest.importorskip("meshcat")

from scara_pin.viz import LocalServer, TrackingScene, export_html, plot_result, result_figure  # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def paper():
    simulation = Scenario().build()
    return simulation, simulation.run()


def test_figure_rows_and_data_are_the_runs(paper):
    _, result = paper
    figure = result_figure(result)
    axes = np.array(figure.axes).reshape(-1, 2)
    labels = [ax.get_ylabel() for ax in axes[:, 0]]
    assert labels == [
        "position [rad]",
        "velocity [rad/s]",
        "position error [rad]",
        "velocity error [rad/s]",
        "sigma [-]",
        "torque [N m]",
    ]
    actual, desired = axes[0, 1].get_lines()[:2]
    np.testing.assert_array_equal(actual.get_ydata(), result.position[:, 1])
    np.testing.assert_array_equal(desired.get_ydata(), result.reference.q[:, 1])
    assert desired.get_linestyle() == ":"
    np.testing.assert_array_equal(axes[4, 0].get_lines()[0].get_ydata(), result.sigma[:, 0])
    band = sorted(line.get_ydata()[0] for line in axes[4, 0].get_lines()[1:])
    assert band == pytest.approx([-0.05, 0.05])
    torque_lines = axes[5, 0].get_lines()
    np.testing.assert_array_equal(torque_lines[0].get_ydata(), result.tau[:, 0])
    # The planar SCARA has no gravity: the law's model term is zero and the band is +-u0 = +-70.
    assert torque_lines[1].get_label() == "model term"
    np.testing.assert_allclose(torque_lines[1].get_ydata(), 0.0, atol=1e-12)
    (band,) = axes[5, 0].collections
    assert band.get_paths()[0].vertices[:, 1].min() == pytest.approx(-70.0)
    assert band.get_paths()[0].vertices[:, 1].max() == pytest.approx(70.0)
    matplotlib.pyplot.close(figure)


@pytest.fixture(scope="module")
def ur5_runs():
    """Short sliding-mode runs on an arm whose torque carries gravity (ideal plant: measured = true state)."""
    runs = {}
    for controller in ("vs", "vs-eq", "vs-implicit"):
        simulation = Scenario(robot="ur5", controller=controller, duration=0.4).build()
        runs[controller] = (simulation.controller.robot, simulation.run())
    relay = Scenario(robot="ur5", duration=0.4, gains={"boundary_layer": 0.0}).build()  # eps = 0: sgn(sigma)
    runs["vs-relay"] = (relay.controller.robot, relay.run())
    return runs


def law_model_term(controller, robot, result):
    """The non-switching torque each law adds, recomputed by Pinocchio from the logged state and gains."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    if controller in ("vs", "vs-relay", "vs-implicit"):
        return np.array([pin.computeGeneralizedGravity(model, data, q) for q in result.q])
    lam = np.asarray(result.parameters["k1"]) / np.asarray(result.parameters["k2"])
    ref = result.reference
    rows = zip(result.q, result.v, ref.v, ref.a, strict=True)
    return np.array([pin.rnea(model, data, q, v, a - lam * (v - vd)) for q, v, vd, a in rows])


@pytest.mark.parametrize("controller", ["vs", "vs-relay", "vs-eq", "vs-implicit"])
def test_the_u0_band_is_centred_on_the_laws_model_term(ur5_runs, controller):
    from scara_pin.viz import switching_band_center

    robot, result = ur5_runs[controller]
    center = switching_band_center(result, robot)
    expected = law_model_term(controller, robot, result)
    kept = ~np.isnan(center)
    assert kept.mean() > 0.9
    assert np.abs(expected).max() > 10.0  # gravity of the shoulder: the band is far from zero
    np.testing.assert_allclose(center[kept], expected[kept], atol=1e-9 * np.abs(expected).max())
    if controller == "vs-implicit":
        assert switching_band_center(result) is None  # G(q) needs the model


def test_task_space_row_shows_the_tool_error(ur5_runs):
    from scara_pin.metrics import with_tool_path

    robot, result = ur5_runs["vs"]
    for figure in (result_figure(result, robot=robot), result_figure(with_tool_path(result, robot))):
        position_ax, angle_ax = figure.axes[-2:]
        assert position_ax.get_ylabel() == "tool position error [mm]"
        assert angle_ax.get_ylabel() == "tool orientation error [mrad]"
        assert "tool frame tool0" in position_ax.get_title()
        tool = with_tool_path(result, robot).tool
        np.testing.assert_allclose(position_ax.get_lines()[3].get_ydata(), 1e3 * tool.position_error_norm)
        np.testing.assert_allclose(position_ax.get_lines()[1].get_ydata(), 1e3 * tool.position_error[:, 1])
        np.testing.assert_allclose(angle_ax.get_lines()[0].get_ydata(), 1e3 * tool.orientation_error)
        assert len(figure.axes) == 6 * 6 + 2
        matplotlib.pyplot.close(figure)


def test_titles_name_robot_controller_and_plant():
    result = Scenario(controller="pd", mass_scale=1.3, plant={"preset": "realistic"}, duration=0.05).build().run()
    figure = result_figure(result)
    assert figure.get_suptitle() == "scara, controller pd, plant realistic, masses x1.43, control period 1 ms"
    matplotlib.pyplot.close(figure)


def test_compare_labels_do_not_run_together():
    from scara_pin.studies import compare
    from scara_pin.viz import comparison_figure

    rows = compare(Scenario(duration=0.05), ["vs", "vs-implicit", "vs-eq", "sta", "pd", "pid", "pdg", "ct"], [1.0])
    figure = comparison_figure(rows)
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    assert [ax.get_ylabel() for ax in figure.axes][1] == "tool link4: max position error [mm]"
    for ax in figure.axes:
        labels = ax.get_xticklabels()
        assert [label.get_text() for label in labels] == [row["controller"] for row in rows]
        # Slanted by theta, parallel labels of line height h anchored d apart are d sin(theta)
        # apart across their lines: they do not touch while that exceeds h.
        theta = np.radians(labels[0].get_rotation())
        assert 0 < theta < np.pi / 2
        anchors = ax.transData.transform([(x, 0) for x in ax.get_xticks()])[:, 0]
        height = renderer.points_to_pixels(labels[0].get_fontsize())
        assert np.diff(anchors).min() * np.sin(theta) > 1.1 * height
        # The longest name at that slant still fits above the figure's bottom edge.
        assert min(label.get_window_extent(renderer).y0 for label in labels) >= 0
    matplotlib.pyplot.close(figure)


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_figure_format_follows_extension(paper, tmp_path, suffix, magic):
    path = plot_result(paper[1], tmp_path / f"fig{suffix}")
    assert path.read_bytes()[:4] == magic[:4]


def test_figure_rejects_unknown_format(paper, tmp_path):
    with pytest.raises(InvalidArgument, match=r"figure must end in \.png, \.svg, \.pdf"):
        plot_result(paper[1], tmp_path / "fig.jpg")
    assert list(tmp_path.iterdir()) == []


def test_server_listens_on_loopback_only_and_frees_its_ports():
    psutil = pytest.importorskip("psutil")
    with LocalServer() as server:
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        assert server.web_url.startswith("http://127.0.0.1:")
        listening = [
            c for c in psutil.Process(server.pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN
        ]
        ports = {int(server.zmq_url.rsplit(":", 1)[1]), int(server.web_url.split(":")[2].split("/")[0])}
        assert ports <= {c.laddr.port for c in listening}, listening
        for connection in listening:  # every listening socket, not only the two in the URLs
            assert connection.laddr.ip in ("127.0.0.1", "::1"), connection
    assert not server.running
    still = [c for c in psutil.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN and c.laddr.port in ports]
    assert still == []


@pytest.fixture(scope="module")
def pages(paper, tmp_path_factory):
    import dataclasses

    from scara_pin.trajectories import Reference

    simulation, result = paper
    folder = tmp_path_factory.mktemp("pages")
    page = export_html(result, simulation.plant, folder / "scara.html")
    # A reference 2 mrad off the arm (a millimetre at the tool): surfaces nearly in one another.
    near = result.reference.q + np.array([2e-3, -2e-3])
    off = dataclasses.replace(result, reference=Reference(near, result.reference.v, result.reference.a))
    export_html(off, simulation.plant, folder / "near.html")
    scene = TrackingScene(simulation.plant)  # same server machinery, nothing drawn
    try:
        scene.viewer["actual"].delete()
        empty = folder / "empty.html"
        empty.write_text(scene.static_html())
    finally:
        scene.close()
    return page, empty


def test_page_is_self_contained(pages):
    text = pages[0].read_text()
    assert "MeshCat.Viewer" in text
    # Nothing is fetched from elsewhere: no external scripts, styles or frames.
    for pattern in ('src="http', "src='http", "<link", "<iframe", "import("):
        assert pattern not in text
    assert pages[0].stat().st_size > pages[1].stat().st_size


READY = """() => typeof viewer !== 'undefined' && document.readyState === 'complete'
    && (%s).every(name => name in viewer.scene_tree.children.meshcat.children)"""
RENDERED = "() => new Promise(done => requestAnimationFrame(() => requestAnimationFrame(() => done(true))))"


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have Debian's chromium (.ci/run installs it)")
        pytest.skip("needs Debian's chromium: apt-get install chromium")
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as driver:
        launched = driver.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",
                "--use-gl=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
            ],
            timeout=60_000,
        )
        yield launched
        launched.close()


HIDE_GHOST = """() => { viewer.scene_tree.find(["meshcat", "reference"]).object.visible = false;
    viewer.set_dirty(); }"""
HIDE_LEGEND = "() => { document.getElementById('scara-pin-legend').style.display = 'none'; }"


def screenshot(browser, page_file: Path, out: Path, nodes: list[str], before: tuple[str, ...] = ()) -> np.ndarray:
    """The page rendered at 800 x 600, once the scene holds ``nodes`` and two frames were drawn.

    ``before``: scripts run on the page before the frames are drawn (to hide a part).
    Each wait is bounded (30 s); a page that does not get ready is tried once more before failing.
    """
    from matplotlib import image
    from playwright.sync_api import Error as PlaywrightError

    failures = []
    for _ in range(2):
        page = browser.new_page(viewport={"width": 800, "height": 600})
        try:
            page.goto(page_file.as_uri(), timeout=30_000)
            page.wait_for_function(READY % nodes, timeout=30_000)
            for script in before:
                page.evaluate(script)
            page.evaluate(RENDERED)
            page.screenshot(path=str(out), timeout=30_000)
            return image.imread(out)[:, :, :3]
        except PlaywrightError as exc:
            failures.append(str(exc).splitlines()[0])
        finally:
            page.close()
    pytest.fail(f"the page did not render twice in a row: {failures}")


def test_browser_draws_the_arm_and_its_reference_over_it(browser, pages, tmp_path):
    nodes = ["actual", "reference", "tool_path"]
    near = pages[0].with_name("near.html")
    drawn = screenshot(browser, near, tmp_path / "drawn.png", nodes, (HIDE_LEGEND,))
    arm_only = screenshot(browser, pages[0], tmp_path / "arm.png", nodes, (HIDE_LEGEND, HIDE_GHOST))
    empty = screenshot(browser, pages[1], tmp_path / "empty.png", [])
    changed = np.abs(arm_only - empty).max(axis=2) > 0.1
    assert changed.mean() > 0.02, f"only {changed.mean():.2%} of the pixels differ from an empty scene"
    # Link 1 is orange (0.95, 0.55, 0.10) in the URDF: shaded, it is still red > green > blue.
    orange = (
        (arm_only[:, :, 0] > 0.6)
        & (arm_only[:, :, 1] > 0.3)
        & (arm_only[:, :, 2] < 0.35)
        & (arm_only[:, :, 0] > arm_only[:, :, 1] + 0.15)
    )
    assert orange.sum() > 200
    # The reference arm 2 mrad off the arm must still be seen, not fight the arm's surfaces in
    # stripes nor hide in it: drawn over the orange link it turns it towards its teal (less red,
    # more green and blue), on most of the link.
    shift = drawn[orange] - arm_only[orange]
    teal = (shift[:, 0] < -0.05) & (shift[:, 1] > 0.0) & (shift[:, 2] > 0.05)
    assert teal.mean() > 0.8, f"the reference arm tints only {teal.mean():.0%} of link 1"


VISUAL_MATRICES = """() => Object.fromEntries(
    Object.entries(viewer.scene_tree.find(["meshcat", "%s", "visuals"]).children)
        .map(([name, node]) => [name, Array.from(node.object.matrix.elements)]))"""


def test_page_opens_at_the_start_pose_with_a_legend(browser, pages, paper):
    import pinocchio as pin
    from playwright.sync_api import Error as PlaywrightError

    simulation, result = paper
    robot = simulation.plant
    page = browser.new_page(viewport={"width": 800, "height": 600})
    try:
        page.goto(pages[0].as_uri(), timeout=30_000)
        page.wait_for_function(READY % ["actual", "reference", "tool_path"], timeout=30_000)
        page.evaluate(RENDERED)
        shown = page.evaluate(VISUAL_MATRICES % "actual")
        legend = page.inner_text("#scara-pin-legend")
    except PlaywrightError as exc:
        pytest.fail(f"the page did not load: {str(exc).splitlines()[0]}")
    finally:
        page.close()
    model, data = robot.model, robot.model.createData()
    visuals = robot.visual_model
    geometry_data = visuals.createData()

    def placements(q):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, visuals, geometry_data)
        return {
            visual.name: geometry_data.oMg[i].homogeneous @ np.diag([*visual.meshScale, 1.0])
            for i, visual in enumerate(visuals.geometryObjects)
        }

    start, final = placements(result.q[0]), placements(result.q[-1])
    assert set(shown) == set(start)
    moving = [name for name in start if not np.allclose(start[name], final[name], atol=1e-3)]
    assert len(moving) >= 4  # links 1 and 2 and what they carry
    for name, elements in shown.items():
        matrix = np.array(elements).reshape(4, 4).T  # three.js stores columns
        np.testing.assert_allclose(matrix, start[name], atol=1e-6, err_msg=name)
    metrics = tool_metrics(with_tool_path(result, robot))
    assert "scara, controller vs, plant ideal, control period 1 ms" in legend
    assert "reference arm" in legend and "tool path (link4), actual" in legend and "desired" in legend
    assert f"max {metrics.max_position_error_mm:.3g} mm, {metrics.max_orientation_error_mrad:.3g} mrad" in legend

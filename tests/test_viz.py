"""Figures and meshcat: the plotted data is the run's, the page draws the arm in a real browser."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from scara_pin import InvalidArgument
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
    assert sorted(line.get_ydata()[0] for line in torque_lines[1:3]) == pytest.approx([-70.0, 70.0])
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
    simulation, result = paper
    folder = tmp_path_factory.mktemp("pages")
    page = export_html(result, simulation.plant, folder / "scara.html")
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


def screenshot(browser, page_file: Path, out: Path, nodes: list[str]) -> np.ndarray:
    """The page rendered at 800 x 600, once the scene holds ``nodes`` and two frames were drawn.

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
            page.evaluate(RENDERED)
            page.screenshot(path=str(out), timeout=30_000)
            return image.imread(out)[:, :, :3]
        except PlaywrightError as exc:
            failures.append(str(exc).splitlines()[0])
        finally:
            page.close()
    pytest.fail(f"the page did not render twice in a row: {failures}")


def test_browser_draws_the_arm(browser, pages, tmp_path):
    drawn = screenshot(browser, pages[0], tmp_path / "drawn.png", ["actual", "reference", "tool_path"])
    empty = screenshot(browser, pages[1], tmp_path / "empty.png", [])
    changed = np.abs(drawn - empty).max(axis=2) > 0.1
    assert changed.mean() > 0.02, f"only {changed.mean():.2%} of the pixels differ from an empty scene"
    # Link 1 is orange (0.95, 0.55, 0.10) in the URDF: shaded, it is still red > green > blue.
    orange = (
        (drawn[:, :, 0] > 0.6)
        & (drawn[:, :, 1] > 0.3)
        & (drawn[:, :, 2] < 0.35)
        & (drawn[:, :, 0] > drawn[:, :, 1] + 0.15)
    )
    assert orange.sum() > 200

"""The documentation site: its examples run, it builds strictly offline, and it shows every public name.

Each page's ```python blocks run in order as one script (as the README's do, with the same block
reader). ``mkdocs build --strict`` fails on any warning: a cross-reference to nothing (the
docstrings' Sphinx roles are checked by ``docs/sphinx_roles.py``), a docstring section griffe
cannot parse, an Args entry the signature lacks, a broken link between pages.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from .test_readme import python_blocks

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
EXAMPLES = [page for page in PAGES if python_blocks(page.read_text(encoding="utf-8"))]
ANCHOR = re.compile(r'id="(scara_pin[\w.]*)"')
BUILD_TOOLS = ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "NO_MKDOCS_2_WARNING": "1"}


def _missing_build_tools() -> list[str]:
    missing = []
    for name in BUILD_TOOLS:
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:  # a dotted name whose parent is absent
            found = False
        if not found:
            missing.append(name)
    return missing


def _exports(path: Path) -> list[str]:
    """A module's ``__all__``, read from its source (no import: rclpy need not be there)."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign):
            target, value = node.targets[0], node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            target, value = node.target, node.value
        else:
            continue
        if isinstance(target, ast.Name) and target.id == "__all__":
            return list(ast.literal_eval(value))
    return []


def _public_modules() -> list[tuple[str, Path]]:
    modules = []
    for path in sorted((ROOT / "scara_pin").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if any(part.startswith("_") and part != "__init__" for part in parts):
            continue
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules.append((name, path))
    return modules


def test_the_docs_have_pages_and_examples():
    assert DOCS / "index.md" in EXAMPLES
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("page", EXAMPLES, ids=[str(page.relative_to(DOCS)) for page in EXAMPLES])
def test_each_pages_examples_run_in_order_as_one_script(page, tmp_path):
    """A block that stops at a placeholder (a name it never defines) or an error fails here."""
    blocks = python_blocks(page.read_text(encoding="utf-8"))
    script = tmp_path / f"{page.stem}.py"
    script.write_text("\n".join(f"# --- block {i + 1}\n{block}" for i, block in enumerate(blocks)), encoding="utf-8")
    done = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"docs/{page.relative_to(DOCS)}: its python blocks fail as one script:\n{done.stderr}"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built with ``mkdocs build --strict`` (offline: Material with no font service)."""
    missing = _missing_build_tools()
    if missing:
        pytest.skip(f"the docs build needs {missing}: pip install -e '.[docs]'")
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    log = done.stdout + done.stderr
    warnings = [line for line in log.splitlines() if re.search(r"\b(WARNING|ERROR)\b", line)]
    assert done.returncode == 0 and not warnings, "mkdocs build --strict failed:\n" + "\n".join(warnings or [log])
    return out


def test_the_site_builds_strictly_with_no_warning(site):
    assert (site / "index.html").is_file()
    assert (site / "reference" / "robot" / "index.html").is_file()


def test_the_site_loads_nothing_from_the_network(site):
    """No font service, no CDN: every stylesheet, script and image is the site's own."""
    remote = re.compile(r'<(?:link|script|img)\b[^>]*\b(?:href|src)="(?:https?:)?//', re.IGNORECASE)
    offenders = [str(page.relative_to(site)) for page in site.rglob("*.html") if remote.search(page.read_text("utf-8"))]
    assert not offenders, f"pages that load from the network: {offenders}"


def test_the_reference_shows_every_public_name(site):
    """Each name in a module's ``__all__`` has an entry, under its module or a package that exports it."""
    anchors = {anchor for page in site.rglob("*.html") for anchor in ANCHOR.findall(page.read_text("utf-8"))}
    missing = []
    for module, path in _public_modules():
        scopes = [".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 2)]
        for name in _exports(path):
            if not any(f"{scope}.{name}" in anchors for scope in scopes):
                missing.append(f"{module}.{name}")
    assert not missing, f"public names with no entry in the API reference (add them to docs/reference/): {missing}"


def test_the_role_extension_links_names_of_the_package_and_sets_the_rest_as_code():
    """The extension behind the strict build: a role naming nothing must stay a (broken) link."""
    griffe = pytest.importorskip("griffe")
    spec = importlib.util.spec_from_file_location("sphinx_roles", DOCS / "sphinx_roles.py")
    assert spec is not None and spec.loader is not None
    roles = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(roles)
    package = griffe.load("scara_pin", search_paths=[str(ROOT)], resolve_aliases=False)
    scope = package["simulation.BatchSimulation"]

    def rewrite(text: str) -> str:
        return roles.rewrite(package, scope, text)

    assert rewrite(":class:`Simulation`") == "[`Simulation`][scara_pin.simulation.Simulation]"  # the module's scope
    assert rewrite(":class:`~scara_pin.plant.Plant`") == "[`Plant`][scara_pin.plant.Plant]"
    assert rewrite(":meth:`run`") == "[`run`][scara_pin.simulation.BatchSimulation.run]"  # the class's scope
    assert rewrite(":func:`~scara_pin.studies.compare`") == "[`compare`][scara_pin.studies.compare.compare]"
    assert rewrite(":mod:`~scara_pin.studies.compare`") == "[`compare`][scara_pin.studies.compare]"
    assert rewrite(":class:`numpy.ndarray` :exc:`ValueError`") == "`numpy.ndarray` `ValueError`"  # not ours: code
    private = "scara_pin.feasibility._SAMPLE_PERIOD"
    assert rewrite(f":data:`{private}`") == f"`{private}`"  # not public: nothing to link
    # Names that are nowhere stay links, to nothing, so that the strict build reports them.
    assert rewrite(":class:`Simulaton`") == "[`Simulaton`][Simulaton]"
    assert rewrite(":func:`scara_pin.robot.load_robt`") == "[`scara_pin.robot.load_robt`][scara_pin.robot.load_robt]"

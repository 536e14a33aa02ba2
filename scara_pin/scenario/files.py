"""Scenario files: plain data (a parsed TOML table) to a :class:`Scenario`, the shipped examples, and the reader."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InvalidScenario
from .model import Scenario
from .reference import ReferenceSpec

__all__ = ["SHIPPED_SCENARIOS", "load_scenario", "scenario_from_dict", "shipped_scenarios"]


def scenario_from_dict(data: Mapping[str, Any], *, origin: str = "scenario") -> Scenario:
    """A :class:`Scenario` from plain data (a parsed TOML file); :class:`Scenario` checks the values.

    Raises:
        InvalidScenario: unknown keys, a value of the wrong type or range; the message names
            ``origin`` and the key.
    """
    if not isinstance(data, Mapping):
        raise InvalidScenario(f"{origin}: a scenario must be a table, got {type(data).__name__}")
    fields = {f.name for f in dataclasses.fields(Scenario)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown}; allowed: {sorted(fields)}")
    values = dict(data)
    reference = values.pop("reference", {})
    if not isinstance(reference, Mapping):
        raise InvalidScenario(f"{origin}: [reference] must be a table, got {reference!r}")
    ref_fields = {f.name for f in dataclasses.fields(ReferenceSpec)}
    unknown = sorted(set(reference) - ref_fields)
    if unknown:
        raise InvalidScenario(f"{origin}: unknown keys {unknown} in [reference]; allowed: {sorted(ref_fields)}")
    try:
        return Scenario(reference=ReferenceSpec(**reference), **values)
    except InvalidScenario as exc:
        raise InvalidScenario(f"{origin}: {exc}") from None


SHIPPED_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
"""Example scenario files shipped with the package (``--config NAME`` finds them)."""


def shipped_scenarios() -> list[str]:
    """Names of the shipped example scenarios."""
    return sorted(p.stem for p in SHIPPED_SCENARIOS.glob("*.toml"))


def load_scenario(path: str | Path) -> Scenario:
    """Read a TOML scenario file (format: ``scara_pin/scenarios/README.md``).

    Args:
        path: a ``.toml`` file, or the name of a shipped scenario (see :func:`shipped_scenarios`).
            A relative URDF path (``robot``) or model path (``model``) in the file is taken
            relative to the file's folder.

    Raises:
        InvalidScenario: missing file, TOML syntax error, unknown keys or bad values.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]

    path = Path(path)
    if not path.exists() and path.suffix == "" and (SHIPPED_SCENARIOS / f"{path}.toml").is_file():
        path = SHIPPED_SCENARIOS / f"{path}.toml"
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise InvalidScenario(
            f"no scenario file '{path}'; shipped scenarios: {', '.join(shipped_scenarios())}"
        ) from None
    except IsADirectoryError:
        raise InvalidScenario(f"scenario '{path}' is a folder, not a TOML file") from None
    except UnicodeDecodeError as exc:
        raise InvalidScenario(f"{path}: not UTF-8 text (TOML files are UTF-8): byte {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InvalidScenario(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise InvalidScenario(f"cannot read scenario '{path}': {exc.strerror}") from None
    robot = data.get("robot")
    if isinstance(robot, str) and robot.endswith(".urdf") and not Path(robot).is_absolute():
        data["robot"] = str((path.parent / robot).resolve())
    model = data.get("model")
    if isinstance(model, str) and not Path(model).is_absolute():
        data["model"] = str((path.parent / model).resolve())
    return scenario_from_dict(data, origin=str(path))
